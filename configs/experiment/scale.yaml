# 8 agents and 8 tasks (configs/scenario/scale.yaml).
name: scale
seeds: 10
generations: 100
workers: null
executor: local
runs_dir: runs
progress: true
baseline: ea_only
train: {scenario: scale}
methods:
  ea_only: {reward: none}
  merl_l1: {reward: l1}
  merl_difference: {reward: difference}
primary: null             # a pre-registered test (see configs/experiment/budget.yaml)
evaluate: null
