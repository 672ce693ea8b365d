# The hybrid on the default configuration at equal wall time: every cell gets 30 s of one core
# (threads: 1; about the wall time of the default's 100 EA-only generations). The setting and the
# first three arms are experiment=default_critic's (paper_flags, population 2000, 100 elites,
# PyTorch's layer init, plain heads), with one new arm, `merl_critic_fast`: the full hybrid with
# scale_critic_wall's cuts to its learner work (a tenth of the TD steps, qfilter on a tenth of its
# children with a fifth of the distillation steps): replay ratio 0.0005 (about 85 TD steps a
# generation) and qfilter on 10 children (merl.variation_share 0.005 of 1900) with 10 steps each.
# Sized by cost before any cell ran: 1.53-1.74x an EA-only generation in three runs (docs/results.md).
# References on the same scenario: random walk 3.95, nearest-task chain 7.00, relay chain 8.00 (the
# maximum), hold position 4. The primary test below was declared in docs/results.md before any of
# these cells ran.
name: default_critic_wall
seeds: 10
generations: 1000000      # wall time is the budget: max_seconds stops every cell
workers: null
executor: local
runs_dir: runs
progress: true
baseline: ea_only
train: {ea.init: default, dqn.heading: false, max_seconds: 30, threads: 1, checkpoint_every: 500}
methods:
  ea_only: {reward: none}
  ea_only_hold: {reward: none, ea.hold_position: 1}  # control (exploratory): one initial member holds position at the base
  merl_critic_qfilter: {reward: events, merl.rl_learner: persistent, merl.rl_slot: worst, merl.rl_explore: 5, dqn.replay_ratio: 0.005, dqn.dueling: true, dqn.double_q: true, dqn.tau: 0.005, dqn.target_update_interval: 1, merl.variation: qfilter, merl.variation_share: 0.05}
  merl_critic_fast: {reward: events, merl.rl_learner: persistent, merl.rl_slot: worst, merl.rl_explore: 5, dqn.replay_ratio: 0.0005, dqn.dueling: true, dqn.double_q: true, dqn.tau: 0.005, dqn.target_update_interval: 1, merl.variation: qfilter, merl.variation_share: 0.005, merl.distill_steps: 10}
primary:                  # the pre-registered test against the baseline
  metric: fitness_at_seconds    # best G reached within `seconds` of wall time
  seconds: 30
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [merl_critic_fast]
evaluate: null
