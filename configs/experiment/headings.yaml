# Continuous headings on MOP-BS: `scenario=headings` (the paper's 4 tasks, 8 AUVs, horizon 30;
# references: the straight-heading relay chain and the chains for any N 12, the nearest-task
# chain 9, the random walk and the hold control 8) at 300 s of one core a cell (threads: 1),
# stopping at the maximum, 12. `plan` is learner=plan (random plans, EA-only) acting on the angle
# of each heading head; `td3` is the same EA with MultiHeadTD3 as its learner (a persistent
# learner, ERL's and MERL's, 20 TD3 steps a generation on the l1 reward; chosen on pilot seed
# 300, in docs/results.md); `ea_only` is the EA from random networks (PyTorch's init). `plan_moves` is
# learner=plan on `headings_moves`, the same benchmark with the 8 moves, where no plan completes
# a task (G = 8 at most, the octile bound: tests/test_headings.py); it stops at that maximum.
# Seeds 900-904 were never used for a choice. The tests below were declared in docs/results.md
# before any of these cells ran.
name: headings
seeds: [900, 901, 902, 903, 904]
generations: 1000000      # wall time is the budget: max_seconds stops every cell
workers: null
executor: local
runs_dir: runs
progress: true
baseline: plan_moves
train: {scenario: headings, learner: plan, reward: none, max_seconds: 300, stop_at_fitness: 12, threads: 1, checkpoint_every: 200}
methods:
  plan_moves: {scenario: headings_moves, stop_at_fitness: 8}
  plan: {}
  td3: {reward: l1, merl.rl_learner: persistent, td3.gradient_steps: 20}
  ea_only: {ea.init: default}
primary:                  # the pre-registered test against the baseline
  metric: fitness_at_seconds    # best G reached within `seconds` of wall time
  seconds: 300
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [plan, td3]
secondary:
  - {metric: fitness_at_seconds, seconds: 300, baseline: plan, alternative: two-sided, methods: [td3]}   # the RL half at equal wall time
  - {metric: seconds_to_fitness, fitness: 12, baseline: plan, alternative: two-sided, methods: [td3]}
  - {metric: fitness_at_steps, steps: 500000, baseline: plan, alternative: two-sided, methods: [td3]}   # the RL half at equal env steps
evaluate: null
