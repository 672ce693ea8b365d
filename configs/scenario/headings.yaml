# Where headings matter: the paper's 4 tasks (radius 30000, bearings +-22.5 and +-67.5 degrees)
# with 8 AUVs, one relay pair a task, each robot steering a heading angle (actions: heading), and
# a horizon of 30 steps. A straight line from the base comes within task_radius of a task after
# 29 steps; any path of the 8 compass moves needs at least 32 (each move's octile length is
# speed, and every task lies 22.5 degrees off the moves' directions, where a zig-zag is 8.2%
# longer: docs/guide/simulator.md). So the straight-heading relay chain scores the maximum,
# G = 12, and no plan of moves completes a task: `headings_moves`, the same with moves, has G = 8 at most.
extends: paper
n_agents: 8
horizon: 30
obs_task_flags: true
actions: heading
