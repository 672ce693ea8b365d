name: swarm_generalize
seeds:
- 820
- 821
- 822
- 823
- 824
generations: 1000000
workers: 1
executor: local
runs_dir: runs
progress: false
baseline: ea_only
train:
  scenario: swarm16_random
  learner: plan_restarts
  reward: none
  ea.episodes: 10
  ea.reevaluate: true
  max_seconds: 600
  threads: 1
  checkpoint_every: 100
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
  metric: heldout
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods:
  - plan
  - hybrid
secondary:
- metric: heldout_shifted
  baseline: ea_only
  alternative: greater
  methods:
  - plan
  - hybrid
- metric: heldout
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
evaluate:
  scenario: swarm16_random
  episodes: 30
  seed: 1000003
  bounds: results/bounds/swarm16_random
  shifted: swarm16_random_shifted
  shifted_bounds: results/bounds/swarm16_random_shifted
retrain: false
