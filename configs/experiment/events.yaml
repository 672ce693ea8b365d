# The aligned event reward at the budget benchmark's settings (configs/experiment/budget.yaml):
# does MERL with `events` (+1 per task an agent completes, -1 when it is lost) beat EA-only tuned for
# this budget? 20 seeds. The primary test below was declared before any of these cells ran
# (docs/results.md, the speed entry).
name: events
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
  merl_events: {reward: events}
  merl_events_persistent: {reward: events, merl.rl_learner: persistent, merl.rl_slot: worst}
primary:                  # the pre-registered test: each listed method against the baseline, Holm-corrected
  metric: fitness_at_steps      # best G reached within `steps` env steps
  steps: 500000
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [merl_events, merl_events_persistent]
evaluate: null
