# The critic on the default configuration (configs/train.yaml: paper_flags, population 2000,
# 100 elites, 100 generations) with experiment=critic's best variant, its cost scaled to a
# generation of about 1-2e5 env steps: a replay ratio of 0.005 (about 500-900 TD steps a
# generation estimated beforehand, as on critic; measured about 850) and qfilter on a twentieth of the children (95, as on critic). Against
# EA-only at the same defaults. The test and the rule for the defaults were declared before any cell
# ran (docs/results.md, the defaults-hybrid entry). Result: the test failed (6.60 against 7.00), so the defaults stay.
name: default_critic
seeds: 10
generations: 100
workers: null
executor: local
runs_dir: runs
progress: true
baseline: ea_only
train: {ea.init: default, dqn.heading: false}
methods:
  ea_only: {reward: none}
  merl_critic_qfilter: {reward: events, merl.rl_learner: persistent, merl.rl_slot: worst, merl.rl_explore: 5, dqn.replay_ratio: 0.005, dqn.dueling: true, dqn.double_q: true, dqn.tau: 0.005, dqn.target_update_interval: 1, merl.variation: qfilter, merl.variation_share: 0.05}
primary:                  # the pre-registered test against the baseline
  metric: fitness_at_steps      # best G reached within `steps` env steps
  steps: 15000000         # below both arms' 100-generation totals (EA-only: about 1.7e7)
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [merl_critic_qfilter]
evaluate: null
