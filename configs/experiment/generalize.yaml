# Train on randomized task positions; the report evaluates every best policy on 100 held-out
# random scenarios (seeds never used in training) beside a uniform random policy.
name: generalize
seeds: 10
generations: 300
workers: null
executor: local
runs_dir: runs
progress: true
baseline: ea_only
train:                    # the best held-out setting measured (docs/results.md, Z6/Z7)
  ea.init: default
  scenario: random_nearest  # scenario=random plus each agent's nearest open task observed
  dqn.heading: true
  ea.population_size: 1000
  ea.elites: 50
  ea.episodes: 10
  ea.reevaluate: true
methods:
  ea_only: {reward: none}
  merl_l2: {reward: l2}
  merl_difference: {reward: difference}
primary: null             # a pre-registered test (see configs/experiment/budget.yaml)
evaluate: {scenario: random_nearest, episodes: 100, seed: 1000003}
