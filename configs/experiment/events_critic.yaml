# A persistent critic with the events reward at the budget benchmark's settings
# (configs/experiment/budget.yaml): ERL's persistent learner with double-DQN targets and soft target
# updates (tau 0.005 after every gradient step), migrating into the worst slot, against the same
# tuned EA-only. 20 seeds. The primary test below was declared before any of these cells ran
# (docs/results.md, the speed entry).
name: events_critic
seeds: 20
generations: 100
workers: null
executor: local
runs_dir: runs
progress: true
baseline: ea_only
train: {ea.population_size: 100, ea.elites: 5, ea.init: default, dqn.heading: false}
methods:
  ea_only: {reward: none, ea.population_size: 200, ea.elites: 10, generations: 50}  # as in experiment=budget
  merl_events_critic: {reward: events, merl.rl_learner: persistent, merl.rl_slot: worst, dqn.double_q: true, dqn.tau: 0.005, dqn.target_update_interval: 1}
primary:                  # the pre-registered test against the baseline
  metric: fitness_at_steps      # best G reached within `steps` env steps
  steps: 500000
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [merl_events_critic]
evaluate: null
