# The critic on scale: the best MERL variant of experiment=critic (a persistent critic with every
# learner option and PDERL's Q-filtered distillation crossover; its settings unchanged) against
# EA-only on `scale` (8 agents, 8 tasks), both at EA-only's tuned population for this budget (100,
# 5 elites; docs/results.md, the fair-harness entry). 20 seeds. The primary test below was declared before any of
# these cells ran (docs/results.md, the critic-on-scale entry). The MERL arm stops at 70 generations: it passes
# 5e5 env steps by then (about 1e4 a generation), and a run that ends short keeps its final G,
# which only counts against it.
name: scale_critic
seeds: 20
generations: 100
workers: null
executor: local
runs_dir: runs
progress: true
baseline: ea_only
train: {scenario: scale, ea.population_size: 100, ea.elites: 5, ea.init: default, dqn.heading: false}
methods:
  ea_only: {reward: none}  # as in experiment=scale
  ea_only_hold: {reward: none, ea.hold_position: 1}  # control (exploratory): one initial member holds position at the base
  merl_critic_qfilter: {generations: 70, reward: events, merl.rl_learner: persistent, merl.rl_slot: worst, merl.rl_explore: 5, dqn.replay_ratio: 0.1, dqn.dueling: true, dqn.double_q: true, dqn.tau: 0.005, dqn.target_update_interval: 1, merl.variation: qfilter}
primary:                  # the pre-registered test against the baseline
  metric: fitness_at_steps      # best G reached within `steps` env steps
  steps: 500000
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [merl_critic_qfilter]
evaluate: null
