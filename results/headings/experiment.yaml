name: headings
seeds:
- 900
- 901
- 902
- 903
- 904
generations: 1000000
workers: 1
executor: local
runs_dir: runs
progress: false
baseline: plan_moves
train:
  scenario: headings
  learner: plan
  reward: none
  max_seconds: 300
  stop_at_fitness: 12
  threads: 1
  checkpoint_every: 200
methods:
  plan_moves:
    scenario: headings_moves
    stop_at_fitness: 8
  plan: {}
  td3:
    reward: l1
    merl.rl_learner: persistent
    td3.gradient_steps: 20
  ea_only:
    ea.init: default
primary:
  metric: fitness_at_seconds
  seconds: 300
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods:
  - plan
  - td3
secondary:
- metric: fitness_at_seconds
  seconds: 300
  baseline: plan
  alternative: two-sided
  methods:
  - td3
- metric: seconds_to_fitness
  fitness: 12
  baseline: plan
  alternative: two-sided
  methods:
  - td3
- metric: fitness_at_steps
  steps: 500000
  baseline: plan
  alternative: two-sided
  methods:
  - td3
evaluate: null
retrain: false
