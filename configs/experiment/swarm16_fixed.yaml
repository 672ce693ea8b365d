# MOP-BS at swarm scale, fixed layout: `swarm16` (16 AUVs, 16 tasks on a half ring at radius
# 30000, chains 2 deep; max G 32; references: the chains for any N 32, the hold control 16) at
# 600 s of one core a cell (threads: 1), stopping at the maximum. Every arm has population 400
# with 20 elites. `ea_only` is the EA from random networks with plain heads; `plan` is
# learner=plan_restarts (random plans, heading heads, restarts after 300 stalled generations:
# the search fix of plan_scale_fresh); `hybrid` is `plan` with a persistent DQN critic in the
# worst member's slot (5 epsilon-greedy rollouts of its own a generation, dueling heads,
# double-DQN targets, soft target updates, replay ratio 0.001) and Q-filtered distillation
# making a fiftieth of the children, on the `events` reward. `hybrid` was chosen on one pilot,
# seed 300 (docs/results.md); seeds 800-804 were never used for a choice. The tests below were
# declared in docs/results.md before any of these cells ran.
name: swarm16_fixed
seeds: [800, 801, 802, 803, 804]
generations: 1000000      # wall time is the budget: max_seconds stops every cell
workers: null
executor: local
runs_dir: runs
progress: true
baseline: ea_only
train: {scenario: swarm16, learner: plan_restarts, reward: none, max_seconds: 600, stop_at_fitness: 32, threads: 1, checkpoint_every: 200}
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
