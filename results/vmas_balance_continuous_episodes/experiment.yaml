name: vmas_balance_continuous_episodes
seeds:
- 5
- 6
- 7
- 8
- 9
generations: 1000000
workers: null
executor: local
runs_dir: runs
progress: true
baseline: mappo
train:
  domain: vmas
  scenario: balance
  scenario.actions: continuous
  max_seconds: 300
  threads: 1
  checkpoint_every: 5
methods:
  best:
    reward: env
    merl.rl_learner: persistent
    td3.train_trunk: true
    td3.gradient_steps: 500
    td3.learning_rate: 0.0005
    ea.population_size: 25
    ea.episodes: 8
    checkpoint_every: 50
  mappo:
    algorithm: mappo
primary:
  metric: eval_at_seconds
  seconds: 300
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods:
  - best
secondary:
- metric: eval_at_steps
  steps: final
  baseline: mappo
  methods:
  - best
evaluate: null
retrain: false
