# The asymptotes on VMAS navigation: vmas_navigation's `best` and MAPPO at 1800 s of one core a
# cell, 3 seeds, with the same settings (configs/experiment/vmas_navigation.yaml says what each
# is). The test below was declared in docs/results.md before any of these cells ran.
name: vmas_navigation_long
seeds: [0, 1, 2]
generations: 1000000      # wall time is the budget: max_seconds stops every cell
workers: null
executor: local
runs_dir: runs
progress: true
baseline: mappo
train: {domain: vmas, scenario: navigation, max_seconds: 1800, threads: 1, checkpoint_every: 5}
methods:
  best: {reward: env, merl.rl_learner: persistent, dqn.train_trunk: true, dqn.gradient_steps: 1000, dqn.learning_rate: 0.0005, checkpoint_every: 50}
  mappo: {algorithm: mappo}
primary:
  metric: eval_at_seconds
  seconds: 1800
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [best]
evaluate: null
