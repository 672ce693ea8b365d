name: vmas_balance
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
progress: false
baseline: mappo
train:
  domain: vmas
  scenario: balance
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
    dqn.train_trunk: true
    dqn.gradient_steps: 1000
    dqn.learning_rate: 0.0005
    checkpoint_every: 50
  rl_only:
    algorithm: dqn
    reward: env
    generations: 300
  mappo:
    algorithm: mappo
  qmix:
    algorithm: qmix
  iql:
    algorithm: iql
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
- metric: eval_at_steps
  steps: final
  baseline: mappo
  methods:
  - best
- metric: eval_at_steps
  steps: final
  baseline: qmix
  methods:
  - best
- metric: eval_at_steps
  steps: final
  baseline: iql
  methods:
  - best
evaluate: null
retrain: false
