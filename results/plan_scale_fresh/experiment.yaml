name: plan_scale_fresh
seeds:
- 700
- 701
- 702
- 703
- 704
- 705
- 706
- 707
- 708
- 709
generations: 1000000
workers: 2
executor: local
runs_dir: runs
progress: false
baseline: plan
train:
  scenario: scale
  learner: plan
  reward: none
  ea.population_size: 100
  ea.elites: 5
  max_seconds: 300
  stop_at_fitness: 16
  threads: 1
  checkpoint_every: 500
methods:
  plan: {}
  plan_400:
    ea.population_size: 400
    ea.elites: 20
  restarts:
    ea.population_size: 400
    ea.elites: 20
    ea.restart_after: 300
primary:
  metric: fitness_at_seconds
  seconds: 300
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods:
  - restarts
secondary:
- metric: seconds_to_fitness
  fitness: 16
  test: mannwhitney
  alternative: less
  methods:
  - restarts
  - plan_400
- metric: fitness_at_steps
  steps: 500000
  test: mannwhitney
  alternative: two-sided
  methods:
  - restarts
  - plan_400
evaluate: null
retrain: false
