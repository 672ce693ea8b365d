# The paper's comparison: its methods with the library's tuned defaults (configs/train.yaml:
# linear heads, task flags observed, population 2000, reach bonus), beside EA-only with the
# paper's settings (configs/experiment/paper.yaml) for scale.
name: best
seeds: 10
generations: 100
workers: null
executor: local
runs_dir: runs
progress: true
baseline: ea_only
train: {ea.init: default, dqn.heading: false}
methods:
  ea_only: {reward: none}
  merl_l1: {reward: l1}
  merl_l2: {reward: l2}
  merl_difference: {reward: difference}
  ea_only_paper: {reward: none, scenario: paper, ea.population_size: 10, ea.elites: 1, ea.tournament_size: 3,
                  ea.mutation_strength: 0.1, ea.reach_bonus: 0.0, dqn.net_arch: [64, 64]}
primary: null             # a pre-registered test (see configs/experiment/budget.yaml)
evaluate: null
