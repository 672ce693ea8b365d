# The paper's comparison (Fig. 5) plus MERL with the difference reward and the RL-only baseline.
name: paper
seeds: 10                 # a count (0 .. n-1) or a list of seeds
generations: 100
workers: null             # local executor: parallel cells; null = one per CPU core
executor: local           # local (worker processes) or ray (RAY_ADDRESS, or a local Ray instance)
runs_dir: runs
progress: true
baseline: ea_only         # the report's reference for % change and Welch's t-test
train: {}                 # train overrides shared by every method, e.g. {ea.population_size: 20}
methods:                  # method name -> its train overrides
  ea_only: {reward: none}
  merl_l1: {reward: l1}
  merl_l2: {reward: l2}
  merl_difference: {reward: difference}
  rl_only: {algorithm: dqn, reward: difference}
evaluate: null            # {scenario, episodes, seed}: the report re-evaluates each best policy there
