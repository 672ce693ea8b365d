name: swarm_current
seeds:
- 810
- 811
- 812
- 813
- 814
generations: 1000000
workers: 1
executor: local
runs_dir: runs
progress: false
baseline: ea_only
train:
  scenario: swarm16_current
  learner: plan_restarts
  reward: none
  max_seconds: 600
  stop_at_fitness: 32
  threads: 1
  checkpoint_every: 200
methods:
  ea_only:
    ea.init: default
    dqn.heading: false
    ea.restart_after: 0
  plan: {}
  hybrid:
    reward: events
    merl.rl_learner: persistent
    merl.rl_slot: worst
    merl.rl_explore: 5
    merl.variation: qfilter
    merl.variation_share: 0.02
    dqn.replay_ratio: 0.001
    dqn.dueling: true
    dqn.double_q: true
    dqn.tau: 0.005
    dqn.target_update_interval: 1
primary:
  metric: fitness_at_seconds
  seconds: 600
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods:
  - plan
  - hybrid
secondary:
- metric: fitness_at_seconds
  seconds: 600
  baseline: plan
  alternative: two-sided
  methods:
  - hybrid
- metric: seconds_to_fitness
  fitness: 32
  baseline: plan
  alternative: two-sided
  methods:
  - hybrid
- metric: fitness_at_steps
  steps: 5000000
  baseline: ea_only
  alternative: greater
  methods:
  - plan
  - hybrid
evaluate: null
retrain: false
