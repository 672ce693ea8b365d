name: vmas_navigation_continuous_one_machine
seeds:
- 0
- 1
- 2
- 3
- 4
generations: 1000000
workers: 2
executor: local
runs_dir: runs
progress: true
baseline: mappo
train:
  domain: vmas
  scenario: navigation
  scenario.actions: continuous
  max_seconds: 300
  threads: 1
  checkpoint_every: 5
methods:
  ea_only:
    reward: none
    checkpoint_every: 50
  best:
    reward: env
    merl.rl_learner: persistent
    td3.train_trunk: true
    td3.gradient_steps: 500
    td3.learning_rate: 0.0005
    checkpoint_every: 50
  mappo:
    algorithm: mappo
  masac:
    algorithm: masac
primary:
  metric: eval_at_seconds
  seconds: 300
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods:
  - best
secondary:
- metric: eval_at_seconds
  seconds: 300
  baseline: ea_only
  methods:
  - best
- metric: eval_at_seconds
  seconds: 300
  baseline: masac
  methods:
  - best
- metric: eval_at_steps
  steps: final
  baseline: mappo
  methods:
  - best
- metric: eval_at_steps
  steps: 500000
  baseline: ea_only
  methods:
  - best
evaluate: null
retrain: false
