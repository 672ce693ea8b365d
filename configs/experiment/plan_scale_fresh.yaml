# A search that holds on fresh seeds: `learner=plan` on `scale` (8 robots, 8 tasks, max G 16;
# references: random walk 7.98, nearest-task chain 14.0, relay chain and chains for any N 16.0,
# hold control 8) at 300 s of one core a cell, on seeds 700-709, never used for a choice.
# `plan` is plan_scale's `best` as it was measured there (population 100, 5 elites). `restarts`
# is the fix chosen on the pilot seeds 300-309 (docs/results.md, 2026-12-22: a search that holds
# on fresh seeds): population 400 with 20 elites (a generation costs 1.5x population 100's and
# scores 4x the members) and a restart from fresh random plans once the best G has not risen in
# 300 generations (ea.restart_after). `plan_400` is the larger population alone (exploratory,
# to tell the two parts apart). Declared in docs/results.md before any of these cells ran.
name: plan_scale_fresh
seeds: [700, 701, 702, 703, 704, 705, 706, 707, 708, 709]
generations: 1000000      # wall time is the budget: max_seconds stops every cell
workers: null
executor: local
runs_dir: runs
progress: true
baseline: plan
train: {scenario: scale, learner: plan, reward: none, ea.population_size: 100, ea.elites: 5, max_seconds: 300, stop_at_fitness: 16, threads: 1, checkpoint_every: 500}
methods:
  plan: {}
  plan_400: {ea.population_size: 400, ea.elites: 20}
  restarts: {ea.population_size: 400, ea.elites: 20, ea.restart_after: 300}
primary:                  # the pre-registered test against the baseline
  metric: fitness_at_seconds    # best G reached within `seconds` of wall time
  seconds: 300
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [restarts]
secondary:
  - {metric: seconds_to_fitness, fitness: 16, test: mannwhitney, alternative: less, methods: [restarts, plan_400]}
  - {metric: fitness_at_steps, steps: 500000, test: mannwhitney, alternative: two-sided, methods: [restarts, plan_400]}   # equal env steps: the larger population's price
evaluate: null
