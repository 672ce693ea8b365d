# MOP-BS at swarm scale under the ocean current: `swarm16_current` (`swarm16`, 16 AUVs and 16
# tasks on a half ring at radius 30000, under `current`'s northward drift of 150 a step and its
# shear; max G 32; references: the chains for any N 32, which the current does not break, the
# hold control 16) at 600 s of one core a cell (threads: 1), stopping at the maximum. The arms are
# swarm16_fixed's, unchanged (population 400 with 20 elites; `ea_only` from random networks,
# `plan` = learner=plan_restarts, `hybrid` = `plan` with the persistent DQN critic chosen on
# swarm16's pilot seed 300). Seeds 810-814 were never used for a choice. The tests below were
# declared in docs/results.md before any of these cells ran.
name: swarm_current
seeds: [810, 811, 812, 813, 814]
generations: 1000000      # wall time is the budget: max_seconds stops every cell
workers: null
executor: local
runs_dir: runs
progress: true
baseline: ea_only
train: {scenario: swarm16_current, learner: plan_restarts, reward: none, max_seconds: 600, stop_at_fitness: 32, threads: 1, checkpoint_every: 200}
methods:
  ea_only: {ea.init: default, dqn.heading: false, ea.restart_after: 0}
  plan: {}
  hybrid: {reward: events, merl.rl_learner: persistent, merl.rl_slot: worst, merl.rl_explore: 5, merl.variation: qfilter, merl.variation_share: 0.02, dqn.replay_ratio: 0.001, dqn.dueling: true, dqn.double_q: true, dqn.tau: 0.005, dqn.target_update_interval: 1}
primary:                  # the pre-registered test against the baseline
  metric: fitness_at_seconds    # best G reached within `seconds` of wall time
  seconds: 600
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [plan, hybrid]
secondary:
  - {metric: fitness_at_seconds, seconds: 600, baseline: plan, alternative: two-sided, methods: [hybrid]}   # the RL half
  - {metric: seconds_to_fitness, fitness: 32, baseline: plan, alternative: two-sided, methods: [hybrid]}
  - {metric: fitness_at_steps, steps: 5000000, baseline: ea_only, alternative: greater, methods: [plan, hybrid]}   # equal env steps
evaluate: null
