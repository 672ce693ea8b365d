# Learning the whole plan on `scale` (8 agents, 8 tasks, max G 16; scripted references: random walk
# 7.98, nearest-task chain 14.0, relay chain 16.0, hold control 8) at equal wall time: every cell
# gets 300 s of one core (threads: 1) and stops earlier only once it reaches the maximum G. EA-only
# keeps the population measured best for this scenario at 5e5 env steps (100, 5 elites; the
# fair-harness entry of docs/results.md); it was not re-tuned for 300 s. `best` is learner=plan:
# the same EA started from random plans (docs/results_pages/plan.md). The primary test below was
# declared in docs/results.md before any of these cells ran.
name: plan_scale
seeds: 10
generations: 1000000      # wall time is the budget: max_seconds stops every cell
workers: null
executor: local
runs_dir: runs
progress: true
baseline: ea_only
train: {scenario: scale, ea.population_size: 100, ea.elites: 5, max_seconds: 300, stop_at_fitness: 16, threads: 1, checkpoint_every: 500}
methods:
  ea_only: {reward: none, ea.init: default, dqn.heading: false}   # the first population and heads of the train defaults when this was declared
  best: {learner: plan, reward: none}
primary:                  # the pre-registered test against the baseline
  metric: fitness_at_seconds    # best G reached within `seconds` of wall time
  seconds: 300
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [best]
evaluate: null
