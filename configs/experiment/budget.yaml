# A benchmark with headroom: the paper geometry with task flags observed, at population
# 100 with 5 elites; 100 generations are about 7e5 env steps. EA-only's population is the one that
# scored best at this budget on seeds 100-104 (docs/results.md, the fair-harness entry), not on the measured seeds 0-9.
# The primary test below was declared before any of these cells ran.
name: budget
seeds: 10
generations: 100
workers: null
executor: local
runs_dir: runs
progress: true
baseline: ea_only
train: {ea.population_size: 100, ea.elites: 5, ea.init: default, dqn.heading: false}
methods:
  # EA-only at the population that did best at this budget on seeds 100-104 (G within 5e5 env steps:
  # population 50: 4.4, 100: 4.4, 200: 5.6, 400: 4.8), with as many evaluations as the MERL arms.
  ea_only: {reward: none, ea.population_size: 200, ea.elites: 10, generations: 50}
  ea_only_hold: {reward: none, ea.population_size: 200, ea.elites: 10, generations: 50, ea.hold_position: 1}  # control: one initial member holds position at the base (G = 4 at once)
  ea_only_p100: {reward: none}                       # EA-only at the MERL arms' population
  merl_l2: {reward: l2}
  merl_difference: {reward: difference}
  merl_l2_persistent: {reward: l2, merl.rl_learner: persistent, merl.rl_slot: worst}
  rl_only: {algorithm: dqn, reward: difference}      # 100 x rl_only.steps_per_generation (1000) = 1e5 env steps
primary:                  # the pre-registered test: each listed method against the baseline, Holm-corrected
  metric: fitness_at_steps      # best G reached within `steps` env steps
  steps: 500000
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [merl_l2, merl_difference, merl_l2_persistent]
evaluate: null
