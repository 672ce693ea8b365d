# The paper scenario under an ocean current (configs/scenario/current.yaml).
name: current
seeds: 10
generations: 100
workers: null
executor: local
runs_dir: runs
progress: true
baseline: ea_only
train: {scenario: current}
methods:
  ea_only: {reward: none}
  merl_l1: {reward: l1}
  merl_l2: {reward: l2}
  merl_difference: {reward: difference}
primary: null             # a pre-registered test (see configs/experiment/budget.yaml)
evaluate: null
