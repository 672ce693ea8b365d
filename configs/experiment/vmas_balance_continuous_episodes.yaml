# VMAS balance with continuous actions: navigation's 8-episode `best` (vmas_navigation_continuous_episodes:
# each member scored on 8 episodes, 25 members, the same frames a generation), so that one `best`
# runs on both tasks. Chosen on navigation seeds 100 and 101 (docs/results.md, 2026-12-25, pilots),
# no choice on balance; tested on balance seeds 5-9, which no experiment used. `mappo` is BenchMARL's,
# as in vmas_balance_continuous. The tests below were declared in docs/results.md before any cell ran.
name: vmas_balance_continuous_episodes
seeds: [5, 6, 7, 8, 9]
generations: 1000000      # wall time is the budget: max_seconds stops every cell
workers: null
executor: local
runs_dir: runs
progress: true
baseline: mappo
train: {domain: vmas, scenario: balance, scenario.actions: continuous, max_seconds: 300, threads: 1, checkpoint_every: 5}
methods:
  best: {reward: env, merl.rl_learner: persistent, td3.train_trunk: true, td3.gradient_steps: 500, td3.learning_rate: 0.0005, ea.population_size: 25, ea.episodes: 8, checkpoint_every: 50}   # each member on 8 episodes, 25 members
  mappo: {algorithm: mappo}
primary:                  # the pre-registered test: best against MAPPO
  metric: eval_at_seconds # the eval return of the last evaluation within `seconds` of wall time
  seconds: 300
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [best]
secondary:
  - {metric: eval_at_steps, steps: final, baseline: mappo, methods: [best]}   # equal frames: at MAPPO's final frames (median)
evaluate: null
