# MOP-BS at swarm scale on random layouts: trained on `swarm16_random` (16 AUVs, 16 tasks drawn per
# episode at radius 10000-60000 and bearing -90..90 degrees, horizon 70: chains 1 to 4 robots deep),
# each best policy scored on the 30 held-out episodes of seed 1000003 (those of the per-episode
# limit, results/bounds/swarm16_random: upper bound 32, clairvoyant lower bound 28.83 at 60 s an
# episode, the chains for any N 27.83) and on the shifted family `swarm16_random_shifted` (task
# bearings turned by 45 degrees). 600 s of one core a cell (threads: 1). `plan` is
# learner=plan_restarts scored on 10 episodes a member, every member re-scored each generation
# (population 400, 20 elites, restarts after 300 stalled generations); `ea_only` the same EA from
# random networks with plain heads and no restarts; `hybrid` is `plan` with the swarm experiments'
# learner (a persistent DQN critic in the worst member's slot, 5 rollouts of its own a generation,
# Q-filtered distillation on a fiftieth of the children, the `events` reward). Chosen on pilots on
# seed 301 with held-out episodes of seed 2000001 (docs/results.md); seeds 820-824 and the episodes
# of seed 1000003 were never used for a choice. The tests below were declared in docs/results.md
# before any of these cells ran.
name: swarm_generalize
seeds: [820, 821, 822, 823, 824]
generations: 1000000      # wall time is the budget: max_seconds stops every cell
workers: null
executor: local
runs_dir: runs
progress: true
baseline: ea_only
train: {scenario: swarm16_random, learner: plan_restarts, reward: none, ea.episodes: 10, ea.reevaluate: true, max_seconds: 600, threads: 1, checkpoint_every: 100}
methods:
  ea_only: {ea.init: default, dqn.heading: false, ea.restart_after: 0}
  plan: {}
  hybrid: {reward: events, merl.rl_learner: persistent, merl.rl_slot: worst, merl.rl_explore: 5, merl.variation: qfilter, merl.variation_share: 0.02, dqn.replay_ratio: 0.001, dqn.dueling: true, dqn.double_q: true, dqn.tau: 0.005, dqn.target_update_interval: 1}
primary:                  # the pre-registered test against the baseline
  metric: heldout         # mean G of the best policy on the held-out episodes
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [plan, hybrid]
secondary:
  - {metric: heldout_shifted, baseline: ea_only, alternative: greater, methods: [plan, hybrid]}
  - {metric: heldout, baseline: plan, alternative: two-sided, methods: [hybrid]}   # the RL half
  - {metric: fitness_at_steps, steps: 5000000, baseline: ea_only, alternative: greater, methods: [plan, hybrid]}
evaluate: {scenario: swarm16_random, episodes: 30, seed: 1000003, bounds: results/bounds/swarm16_random, shifted: swarm16_random_shifted, shifted_bounds: results/bounds/swarm16_random_shifted}
