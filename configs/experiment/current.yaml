# The paper scenario under an ocean current (configs/scenario/current.yaml), a benchmark with
# headroom at population 100 with 5 elites. EA-only's population is the one that did best
# at this budget on seeds 100-104 (G within 5.0e5 env steps: population 50: 4.0, 100: 4.6, 200: 5.2,
# 400: 4.0), with as many evaluations as the MERL arms. The primary test was declared before the
# measured cells ran.
name: current
seeds: 10
generations: 100
workers: null
executor: local
runs_dir: runs
progress: true
baseline: ea_only
train: {scenario: current, ea.population_size: 100, ea.elites: 5, ea.init: default, dqn.heading: false}
methods:
  ea_only: {reward: none, ea.population_size: 200, ea.elites: 10, generations: 50}
  ea_only_hold: {reward: none, ea.population_size: 200, ea.elites: 10, generations: 50, ea.hold_position: 1}  # control (G = 4 at once)
  ea_only_p100: {reward: none}                       # EA-only at the MERL arms' population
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
