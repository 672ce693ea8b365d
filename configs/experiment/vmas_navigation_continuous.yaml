# MERL with MultiHeadTD3 against the field's continuous peers on VMAS navigation with continuous actions
# (scenario.actions=continuous: each agent's 2-D force; BenchMARL 1.5.2's task config, 3 agents, 100 steps; references: random walk and hold position, the report's), at equal wall time: 300 s of one core a cell (threads: 1), every
# cell's eval return on 200 episodes of its own after each generation or iteration (not counted
# in its wall time or env steps). `best` was chosen on pilots on seed 100 on navigation, which
# this experiment does not use (docs/results.md, 2026-12-24). The peers are BenchMARL's MAPPO and
# MASAC with BenchMARL's own configs and prefer_continuous_actions=true (erl_sb3.peers.benchmarl
# lists the changes). The tests below were declared in docs/results.md before any of these cells ran.
name: vmas_navigation_continuous
seeds: [0, 1, 2, 3, 4]
generations: 1000000      # wall time is the budget: max_seconds stops every cell
workers: null
executor: local
runs_dir: runs
progress: true
baseline: mappo
train: {domain: vmas, scenario: navigation, scenario.actions: continuous, max_seconds: 300, threads: 1, checkpoint_every: 5}
methods:
  ea_only: {reward: none, checkpoint_every: 50}
  best: {reward: env, merl.rl_learner: persistent, td3.train_trunk: true, td3.gradient_steps: 500, td3.learning_rate: 0.0005, checkpoint_every: 50}   # a persistent MultiHeadTD3 learner, trunk trained too, 500 TD3 steps a generation
  mappo: {algorithm: mappo}
  masac: {algorithm: masac}
primary:                  # the pre-registered test: best against MAPPO
  metric: eval_at_seconds # the eval return of the last evaluation within `seconds` of wall time
  seconds: 300
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [best]
secondary:
  - {metric: eval_at_seconds, seconds: 300, baseline: ea_only, methods: [best]}   # the RL half
  - {metric: eval_at_seconds, seconds: 300, baseline: masac, methods: [best]}
  - {metric: eval_at_steps, steps: final, baseline: mappo, methods: [best]}       # equal frames: at MAPPO's final frames (median)
  - {metric: eval_at_steps, steps: 500000, baseline: ea_only, methods: [best]}     # the RL half at equal env steps
evaluate: null
