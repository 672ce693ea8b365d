# Train on randomized task positions; the report evaluates every best policy on 100 held-out
# random scenarios (seeds never used in training) beside a uniform random policy.
name: generalize
seeds: 10
generations: 100
workers: null
executor: local
runs_dir: runs
progress: true
baseline: ea_only
train:                    # the best held-out setting measured (docs/results.md, W1/W5)
  scenario: random
  ea.population_size: 1000
  ea.elites: 50
  ea.episodes: 10
  ea.reevaluate: true
methods:
  ea_only: {reward: none}
  merl_l2: {reward: l2}
  merl_difference: {reward: difference}
evaluate: {scenario: random, episodes: 100, seed: 1000003}
