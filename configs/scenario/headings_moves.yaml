# `headings` with the 8 compass moves instead of heading angles: the same tasks, robots and
# horizon, where no plan completes a task (every path of moves to one is at least 32 steps long).
extends: headings
actions: moves
