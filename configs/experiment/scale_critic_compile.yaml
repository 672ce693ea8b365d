# The compiled TD step at equal wall time: experiment=scale_critic_wall's setting (`scale`,
# population 100, 5 elites, PyTorch's layer init, plain heads, 60 s of one core a cell) and its
# full hybrid arm, run with the TD steps compiled (dqn.compile: auto, the default: blocks of 4
# steps through torch.compile once the learner has taken 10^4 steps, about generation 10 here)
# and eager (dqn.compile: false, as every cell of scale_critic_wall ran). The arms differ in
# speed only (their updates agree to float rounding): do the compiled run's extra generations
# buy G within the same 60 s? Sized before any cell ran (python -m erl_sb3.bench learner
# threads=1): a TD step 0.19 ms compiled against 0.33 ms eager, about 1050 steps a generation,
# and the arm's generation 0.48 s with them compiled (7.9x EA-only's). Scripted
# references on `scale`: random walk 7.98, nearest-task chain 14.0, relay chain 16.0, hold
# position 8. The primary test below was declared in docs/results.md before any cell ran.
# Result: it failed (10.1 against 10.1, p 0.5): 78 generations against 66, the same best G.
name: scale_critic_compile
seeds: 10
generations: 1000000      # wall time is the budget: max_seconds stops every cell
workers: null
executor: local
runs_dir: runs
progress: true
baseline: merl_critic_eager
train: {scenario: scale, ea.population_size: 100, ea.elites: 5, ea.init: default, dqn.heading: false, max_seconds: 60, threads: 1, checkpoint_every: 500}
methods:
  merl_critic_qfilter: {reward: events, merl.rl_learner: persistent, merl.rl_slot: worst, merl.rl_explore: 5, dqn.replay_ratio: 0.1, dqn.dueling: true, dqn.double_q: true, dqn.tau: 0.005, dqn.target_update_interval: 1, merl.variation: qfilter, dqn.compile: auto}
  merl_critic_eager: {reward: events, merl.rl_learner: persistent, merl.rl_slot: worst, merl.rl_explore: 5, dqn.replay_ratio: 0.1, dqn.dueling: true, dqn.double_q: true, dqn.tau: 0.005, dqn.target_update_interval: 1, merl.variation: qfilter, dqn.compile: false}
primary:                  # the pre-registered test against the baseline
  metric: fitness_at_seconds    # best G reached within `seconds` of wall time
  seconds: 60
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [merl_critic_qfilter]
evaluate: null
