# A persistent critic with every learner option at once (the learner's own exploration
# rollouts, a replay ratio, dueling heads, double-DQN targets, soft target updates, the events
# reward), with and without PDERL's Q-filtered distillation crossover, at the tuned EA-only's
# population (200, 10 elites, 50 generations) on the budget benchmark's geometry. 20 seeds. The
# primary test below was declared before any of these cells ran (docs/results.md, the critic-options entry).
name: critic
seeds: 20
generations: 50
workers: null
executor: local
runs_dir: runs
progress: true
baseline: ea_only
train: {ea.population_size: 200, ea.elites: 10, ea.init: default, dqn.heading: false}
methods:
  ea_only: {reward: none}  # as in experiment=budget: population 200, 10 elites, 50 generations
  merl_critic: {reward: events, merl.rl_learner: persistent, merl.rl_slot: worst, merl.rl_explore: 5, dqn.replay_ratio: 0.1, dqn.dueling: true, dqn.double_q: true, dqn.tau: 0.005, dqn.target_update_interval: 1}
  merl_critic_qfilter: {reward: events, merl.rl_learner: persistent, merl.rl_slot: worst, merl.rl_explore: 5, dqn.replay_ratio: 0.1, dqn.dueling: true, dqn.double_q: true, dqn.tau: 0.005, dqn.target_update_interval: 1, merl.variation: qfilter}
primary:                  # the pre-registered test against the baseline, Holm-corrected over both
  metric: fitness_at_steps      # best G reached within `steps` env steps
  steps: 500000
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [merl_critic, merl_critic_qfilter]
evaluate: null
