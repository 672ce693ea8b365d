# The paper's comparison (Fig. 5) with the paper's settings (population 10, a [64, 64] trunk, the
# paper's observation, no reach bonus), plus MERL with the difference reward, MERL with a persistent
# learner (ERL's design) and the RL-only baseline.
# experiment=best runs the same methods with the library's tuned defaults.
name: paper
seeds: 10                 # a count (0 .. n-1) or a list of seeds
generations: 100
workers: null             # local executor: parallel cells; null = one per CPU core
executor: local           # local (worker processes) or ray (RAY_ADDRESS, or a local Ray instance)
runs_dir: runs
progress: true
baseline: ea_only         # the report's reference for % change and Welch's t-test
train:                    # train overrides shared by every method: the paper's settings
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
methods:                  # method name -> its train overrides
  ea_only: {reward: none}
  merl_l1: {reward: l1}
  merl_l2: {reward: l2}
  merl_difference: {reward: difference}
  merl_l1_persistent: {reward: l1, merl.rl_learner: persistent}   # ERL's learner: not reset to the champion
  merl_l2_persistent: {reward: l2, merl.rl_learner: persistent}
  rl_only: {algorithm: dqn, reward: difference}
primary: null             # a pre-registered test (see configs/experiment/budget.yaml)
evaluate: null            # {scenario, episodes, seed}: the report re-evaluates each best policy there
