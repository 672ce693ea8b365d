# Learning the whole plan on the train defaults' scenario (`paper_flags`: the paper geometry, task
# flags observed; max G 8, reached by the relay chain; random walk 3.95, nearest-task chain 7.00)
# at equal wall time: 300 s of one core a cell, stopped once it reaches G = 8. The score is the
# wall time to reach G = 8 (inf for a cell that never does). EA-only runs at the train defaults
# (population 2000, 100 elites, tuned on this scenario; docs/results.md). `best` is learner=plan
# (docs/results_pages/plan.md); `plan_l1` adds the default MERL learner (reward l1) to it. The
# primary test below was declared in docs/results.md before any of these cells ran.
name: plan_default
seeds: 10
generations: 1000000      # wall time is the budget: max_seconds stops every cell
workers: null
executor: local
runs_dir: runs
progress: true
baseline: ea_only
train: {max_seconds: 300, stop_at_fitness: 8, threads: 1}
methods:
  ea_only: {reward: none, ea.init: default, dqn.heading: false}   # the first population and heads of the train defaults when this was declared
  best: {learner: plan, reward: none}
  plan_l1: {learner: plan, reward: l1}   # exploratory: the RL half on top of the plan start
primary:                  # the pre-registered test against the baseline
  metric: seconds_to_fitness    # wall seconds until the best G first reaches `g`
  fitness: 8
  test: mannwhitney
  alternative: less
  alpha: 0.05
  methods: [best]
evaluate: null
