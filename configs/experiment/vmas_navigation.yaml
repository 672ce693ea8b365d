# MERL against the field's peers on VMAS navigation (BenchMARL 1.5.2's task config: 3 agents, 100
# steps; references: random walk -0.71, hold position 0.00), at equal wall time: 300 s of one core a
# cell (threads: 1), every cell's eval return on 200 episodes of its own after each generation or
# iteration (not counted in its wall time or env steps). `best` was chosen on pilots on seed 100,
# which this experiment does not use (docs/results_pages/vmas.md). The peers are BenchMARL's
# MAPPO, QMIX and IQL with BenchMARL's own configs (erl_sb3.peers.benchmarl lists the changes).
# The tests below were declared in docs/results.md before any of these cells ran.
name: vmas_navigation
seeds: [0, 1, 2, 3, 4]
generations: 1000000      # wall time is the budget: max_seconds stops every cell
workers: null
executor: local
runs_dir: runs
progress: true
baseline: mappo
train: {domain: vmas, scenario: navigation, max_seconds: 300, threads: 1, checkpoint_every: 5}
methods:
  ea_only: {reward: none, checkpoint_every: 50}
  best: {reward: env, merl.rl_learner: persistent, dqn.train_trunk: true, dqn.gradient_steps: 1000, dqn.learning_rate: 0.0005, checkpoint_every: 50}   # a persistent DQN learner, trunk trained too, 1000 TD steps a generation
  rl_only: {algorithm: dqn, reward: env, generations: 300}   # MultiHeadDQN.learn alone on the Gymnasium env: 300 x 1000 env steps, the exploration schedule's length
  mappo: {algorithm: mappo}
  qmix: {algorithm: qmix}
  iql: {algorithm: iql}
primary:                  # the pre-registered test: best against MAPPO
  metric: eval_at_seconds # the eval return of the last evaluation within `seconds` of wall time
  seconds: 300
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [best]
secondary:
  - {metric: eval_at_seconds, seconds: 300, baseline: ea_only, methods: [best]}   # the RL half
  - {metric: eval_at_steps, steps: final, baseline: mappo, methods: [best]}       # equal frames: at MAPPO's final frames (median)
  - {metric: eval_at_steps, steps: final, baseline: qmix, methods: [best]}
  - {metric: eval_at_steps, steps: final, baseline: iql, methods: [best]}
evaluate: null
