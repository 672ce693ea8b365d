# 8 agents and 8 tasks (configs/scenario/scale.yaml; max G 16, a random policy about 8), a benchmark
# with headroom at population 100 with 5 elites. EA-only's population is the one that did
# best at this budget on seeds 100-104 (G within 5.1e5 env steps: population 50: 4.6, 100: 5.0,
# 200: 4.6, 400: 4.8), the MERL arms' own. The primary test was declared before the measured cells ran.
name: scale
seeds: 10
generations: 100
workers: null
executor: local
runs_dir: runs
progress: true
baseline: ea_only
train: {scenario: scale, ea.population_size: 100, ea.elites: 5, ea.init: default, dqn.heading: false}
methods:
  ea_only: {reward: none}
  ea_only_hold: {reward: none, ea.hold_position: 1}   # control: one initial member holds position at the base (G = 8 at once)
  merl_l2: {reward: l2}
  merl_difference: {reward: difference}
  merl_l2_persistent: {reward: l2, merl.rl_learner: persistent, merl.rl_slot: worst}
  rl_only: {algorithm: dqn, reward: difference}      # 1e5 env steps
primary:
  metric: fitness_at_steps
  steps: 500000
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [merl_l2, merl_difference, merl_l2_persistent]
evaluate: null
