# The critic on generalize: experiment=generalize's settings (randomized task positions, heading heads,
# population 1000 x 10 episodes, 300 generations) with the state-value fix: the persistent critic's
# heading heads are dueling (Q = V + u_a . h), with the rest of experiment=critic's best variant.
# Two choices keep a generation's learner cost near experiment=critic's at up to 1e6 env steps a
# generation: a replay ratio of 0.001 (estimated beforehand at 300-450 TD steps a generation;
# measured about 970 on average, where critic took about 1000) and qfilter on a tenth of the
# children (95, as there). 4 seeds, for the time a cell takes (measured: 24 min). The report evaluates every best policy on the 100 held-out scenarios of
# experiment=generalize. The test was declared before any cell ran (docs/results.md, the critic-on-scale entry).
name: generalize_critic
seeds: 4
generations: 300
workers: null
executor: local
runs_dir: runs
progress: true
baseline: ea_only
train:                    # as in experiment=generalize
  ea.init: default
  scenario: random_nearest
  dqn.heading: true
  ea.population_size: 1000
  ea.elites: 50
  ea.episodes: 10
  ea.reevaluate: true
methods:
  ea_only: {reward: none}
  merl_critic_qfilter: {reward: events, merl.rl_learner: persistent, merl.rl_slot: worst, merl.rl_explore: 5, dqn.replay_ratio: 0.001, dqn.dueling: true, dqn.double_q: true, dqn.tau: 0.005, dqn.target_update_interval: 1, merl.variation: qfilter, merl.variation_share: 0.1}
primary:                  # the pre-registered test against the baseline
  metric: heldout         # each cell's best policy: mean G on the 100 held-out episodes of `evaluate`
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [merl_critic_qfilter]
evaluate: {scenario: random_nearest, episodes: 100, seed: 1000003}
