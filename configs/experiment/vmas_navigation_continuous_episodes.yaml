# VMAS navigation with continuous actions: MERL's `best` with each member scored on 8 episodes
# (population 25, so a generation still collects 25 x 8 x 100 = 2*10^4 frames) instead of 4
# (population 50): a champion chosen on twice the episodes is less often a lucky one. Chosen on
# navigation seeds 100 and 101 (docs/results.md, 2026-12-25, pilots); tested on seeds 5-9, which
# no choice and no earlier experiment used. `best_four` is vmas_navigation_continuous_fast's `best`
# (4 episodes, population 50), so the change itself is measured; `mappo` is BenchMARL's, as there.
# The tests below were declared in docs/results.md before any cell of this experiment ran.
name: vmas_navigation_continuous_episodes
seeds: [5, 6, 7, 8, 9]
generations: 1000000      # wall time is the budget: max_seconds stops every cell
workers: null
executor: local
runs_dir: runs
progress: true
baseline: mappo
train: {domain: vmas, scenario: navigation, scenario.actions: continuous, max_seconds: 300, threads: 1, checkpoint_every: 5}
methods:
  best: {reward: env, merl.rl_learner: persistent, td3.train_trunk: true, td3.gradient_steps: 500, td3.learning_rate: 0.0005, ea.population_size: 25, ea.episodes: 8, checkpoint_every: 50}   # each member on 8 episodes, 25 members
  best_four: {reward: env, merl.rl_learner: persistent, td3.train_trunk: true, td3.gradient_steps: 500, td3.learning_rate: 0.0005, checkpoint_every: 50}   # vmas_navigation_continuous_fast's best: 4 episodes, 50 members
  mappo: {algorithm: mappo}
primary:                  # the pre-registered test: best against MAPPO
  metric: eval_at_seconds # the eval return of the last evaluation within `seconds` of wall time
  seconds: 300
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [best]
secondary:
  - {metric: eval_at_seconds, seconds: 300, baseline: best_four, methods: [best]}   # the change itself
  - {metric: eval_at_seconds, seconds: 300, baseline: mappo, methods: [best_four]}  # the old best on fresh seeds
  - {metric: eval_at_steps, steps: final, baseline: mappo, methods: [best]}          # equal frames: at MAPPO's final frames (median)
evaluate: null
