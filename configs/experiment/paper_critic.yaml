# The critic at the paper's settings (population 10, [64, 64] trunk, the paper observation),
# EA-only against the persistent learner with the events reward, and against the persistent critic
# with the learner's options (its trunk trained too), with and without PDERL's Q-filtered
# distillation crossover. 20 seeds. The primary test below was declared before any of these cells
# ran (docs/results.md, the critic-options entry): at equal env steps, EA-only's whole 100-generation budget.
name: paper_critic
seeds: 20
generations: 100
workers: null
executor: local
runs_dir: runs
progress: true
baseline: ea_only
train:                    # the paper's settings, as in experiment=paper
  ea.init: default
  dqn.heading: false
  scenario: paper
  ea.population_size: 10
  ea.elites: 1
  ea.tournament_size: 3
  ea.mutation_strength: 0.1
  ea.reach_bonus: 0.0
  dqn.net_arch: [64, 64]
  dqn.learning_rate: 0.001
  dqn.gamma: 0.99
methods:
  ea_only: {reward: none}
  merl_persistent_events: {reward: events, merl.rl_learner: persistent, merl.rl_slot: worst}
  merl_critic: {reward: events, merl.rl_learner: persistent, merl.rl_slot: worst, merl.rl_explore: 1, dqn.replay_ratio: 0.1, dqn.dueling: true, dqn.double_q: true, dqn.tau: 0.005, dqn.target_update_interval: 1, dqn.train_trunk: true}
  merl_critic_qfilter: {reward: events, merl.rl_learner: persistent, merl.rl_slot: worst, merl.rl_explore: 1, dqn.replay_ratio: 0.1, dqn.dueling: true, dqn.double_q: true, dqn.tau: 0.005, dqn.target_update_interval: 1, dqn.train_trunk: true, merl.variation: qfilter}
primary:                  # the pre-registered test against the baseline, Holm-corrected over the three
  metric: fitness_at_steps      # best G within EA-only's whole budget (100 generations: about 4e4 env steps)
  steps: 40000
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [merl_persistent_events, merl_critic, merl_critic_qfilter]
evaluate: null
