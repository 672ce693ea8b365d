# vmas_navigation_continuous again, after the written-out MultiHeadTD3 step came to cover VMAS's
# actors (a box's tanh heads on a trained trunk run on each agent's own observation: the same
# updates to float rounding, about 2x faster a step): does a cheaper TD3 step lift MERL's `best`
# to MAPPO? The same arms, seeds, budgets and tests (vmas_navigation_continuous.yaml says what
# each is); `best` unchanged, chosen on seed 100 (docs/results.md, 2026-12-24). First only `best`
# ran again, the other arms' cells copied from vmas_navigation_continuous; those had run on a
# slower machine, so every arm ran again on one machine (name=vmas_navigation_continuous_one_machine,
# docs/results.md, 2026-12-25, says so): a run from nothing runs them all. The tests below were
# declared in docs/results.md before any `best` cell of this experiment ran.
name: vmas_navigation_continuous_fast
seeds: [0, 1, 2, 3, 4]
generations: 1000000      # wall time is the budget: max_seconds stops every cell
workers: null
executor: local
runs_dir: runs
progress: true
baseline: mappo
train: {domain: vmas, scenario: navigation, scenario.actions: continuous, max_seconds: 300, threads: 1, checkpoint_every: 5}
methods:
  ea_only: {reward: none, checkpoint_every: 50}
  best: {reward: env, merl.rl_learner: persistent, td3.train_trunk: true, td3.gradient_steps: 500, td3.learning_rate: 0.0005, checkpoint_every: 50}   # a persistent MultiHeadTD3 learner, trunk trained too, 500 TD3 steps a generation
  mappo: {algorithm: mappo}
  masac: {algorithm: masac}
primary:                  # the pre-registered test: best against MAPPO
  metric: eval_at_seconds # the eval return of the last evaluation within `seconds` of wall time
  seconds: 300
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [best]
secondary:
  - {metric: eval_at_seconds, seconds: 300, baseline: ea_only, methods: [best]}   # the RL half
  - {metric: eval_at_seconds, seconds: 300, baseline: masac, methods: [best]}
  - {metric: eval_at_steps, steps: final, baseline: mappo, methods: [best]}       # equal frames: at MAPPO's final frames (median)
  - {metric: eval_at_steps, steps: 500000, baseline: ea_only, methods: [best]}     # the RL half at equal env steps
evaluate: null
