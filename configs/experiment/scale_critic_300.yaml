# experiment=scale_critic_wall's two hybrid arms at the README's wall-time budget: 300 s of one
# core a cell (threads: 1), 10 seeds. At 60 s the arm with its learner cut to about a tenth
# (merl_critic_fast: about 4.5x the full arm's generations) and the full one tied; this asks
# whether the cheap learner pulls ahead when both run five times longer. References at 300 s on
# the same settings (experiment=plan_scale): EA-only 9.5, learner=plan 16.0; scripted: random
# walk 7.98, nearest-task chain 14.0, relay chain 16.0, hold position 8. The primary test below
# was declared in docs/results.md before any of these cells ran. Result: it failed (11.1 against
# 11.7, p 0.86).
name: scale_critic_300
seeds: 10
generations: 1000000      # wall time is the budget: max_seconds stops every cell
workers: null
executor: local
runs_dir: runs
progress: true
baseline: merl_critic_qfilter
train: {scenario: scale, ea.population_size: 100, ea.elites: 5, ea.init: default, dqn.heading: false, max_seconds: 300, threads: 1, checkpoint_every: 500}
methods:
  merl_critic_qfilter: {reward: events, merl.rl_learner: persistent, merl.rl_slot: worst, merl.rl_explore: 5, dqn.replay_ratio: 0.1, dqn.dueling: true, dqn.double_q: true, dqn.tau: 0.005, dqn.target_update_interval: 1, merl.variation: qfilter}
  merl_critic_fast: {reward: events, merl.rl_learner: persistent, merl.rl_slot: worst, merl.rl_explore: 5, dqn.replay_ratio: 0.01, dqn.dueling: true, dqn.double_q: true, dqn.tau: 0.005, dqn.target_update_interval: 1, merl.variation: qfilter, merl.variation_share: 0.1, merl.distill_steps: 10}
primary:                  # the pre-registered test against the baseline
  metric: fitness_at_seconds    # best G reached within `seconds` of wall time
  seconds: 300
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [merl_critic_fast]
evaluate: null
