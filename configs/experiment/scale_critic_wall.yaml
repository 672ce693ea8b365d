# The critic on `scale` at equal wall time: every cell gets 60 s of one core (threads: 1). The
# arms and the population are experiment=scale_critic's (100 members, 5 elites, PyTorch's layer
# init, plain heads: the setting where the EA alone does not keep its robots connected), with one
# new arm, `merl_critic_fast`: the same hybrid with its learner work cut to about a tenth, sized by
# cost before any cell ran (measured then, by mistake, on heading heads; as the arms run, a generation
# costs 2.5-2.8x EA-only's, and merl_critic_qfilter's 7.5-12x: python -m erl_sb3.bench learner,
# scale_fast_ratio and scale_critic_ratio): a replay ratio of 0.01 (about 105 TD steps a
# generation instead of 1050), and qfilter on a tenth of the children (9) with 10 distillation
# steps each (instead of half of them with 50). Scripted references on `scale`: random walk 7.98,
# nearest-task chain 14.0, relay chain 16.0, hold position 8. The primary test below was declared
# in docs/results.md before any of these cells ran. Result: it passed (10.4 against 8.1, p 0.0023);
# the full arm tied the fast one (10.5), both below the hold control (13.2).
name: scale_critic_wall
seeds: 10
generations: 1000000      # wall time is the budget: max_seconds stops every cell
workers: null
executor: local
runs_dir: runs
progress: true
baseline: ea_only
train: {scenario: scale, ea.population_size: 100, ea.elites: 5, ea.init: default, dqn.heading: false, max_seconds: 60, threads: 1, checkpoint_every: 500}
methods:
  ea_only: {reward: none}
  ea_only_hold: {reward: none, ea.hold_position: 1}  # control (exploratory): one initial member holds position at the base
  merl_critic_qfilter: {reward: events, merl.rl_learner: persistent, merl.rl_slot: worst, merl.rl_explore: 5, dqn.replay_ratio: 0.1, dqn.dueling: true, dqn.double_q: true, dqn.tau: 0.005, dqn.target_update_interval: 1, merl.variation: qfilter}
  merl_critic_fast: {reward: events, merl.rl_learner: persistent, merl.rl_slot: worst, merl.rl_explore: 5, dqn.replay_ratio: 0.01, dqn.dueling: true, dqn.double_q: true, dqn.tau: 0.005, dqn.target_update_interval: 1, merl.variation: qfilter, merl.variation_share: 0.1, merl.distill_steps: 10}
primary:                  # the pre-registered test against the baseline
  metric: fitness_at_seconds    # best G reached within `seconds` of wall time
  seconds: 60
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [merl_critic_fast]
evaluate: null
