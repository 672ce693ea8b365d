name: vmas_navigation_long
seeds:
- 0
- 1
- 2
generations: 1000000
workers: 2
executor: local
runs_dir: runs
progress: false
baseline: mappo
train:
  domain: vmas
  scenario: navigation
  max_seconds: 1800
  threads: 1
  checkpoint_every: 5
methods:
  best:
    reward: env
    merl.rl_learner: persistent
    dqn.train_trunk: true
    dqn.gradient_steps: 1000
    dqn.learning_rate: 0.0005
    checkpoint_every: 50
  mappo:
    algorithm: mappo
primary:
  metric: eval_at_seconds
  seconds: 1800
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods:
  - best
evaluate: null
retrain: false
