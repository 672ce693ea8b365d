# Learning a plan that generalizes: trained on random task positions (`random_nearest`: each
# agent's nearest open task observed), scored on 100 held-out random scenarios (seeds never used in
# training), at equal wall time: 300 s of one core a cell. References on those draws: random walk
# 3.95, nearest-task chain 7.57 (a linear heading policy of this observation). EA-only runs at the
# best held-out setting measured (experiment=generalize). `best` is learner=plan_random: random
# plans, 200 members scored on 50 episodes each (docs/results_pages/plan.md). The first `best`,
# learner=plan at EA-only's 1000 x 10, was tested first (docs/results.md, 2026-12-18: 7.53 against
# 6.88); this test of learner=plan_random was declared in docs/results.md before any of its cells
# ran. `portfolio` (exploratory): the same start with CERL's critic portfolio on the events reward.
# `restarts_archive` (exploratory, declared in docs/results.md before its cells ran): the same start
# with a MAP-Elites archive lending second parents, a persistent critic, Go-Explore restarts from
# archive elites' episodes and children distilled towards the critic. `restarts_states` and `pga`
# (exploratory, declared in docs/results.md before their cells ran): the same with the restarts
# drawn from Go-Explore's archive of states; and PGA-MAP-Elites' critic operator on half the
# children, without restarts.
name: plan_generalize
seeds: 10
generations: 1000000      # wall time is the budget: max_seconds stops every cell
workers: null
executor: local
runs_dir: runs
progress: true
baseline: ea_only
train: {scenario: random_nearest, dqn.heading: true, ea.reevaluate: true, max_seconds: 300, threads: 1, checkpoint_every: 100}
methods:
  ea_only: {reward: none, ea.init: default, ea.population_size: 1000, ea.elites: 50, ea.episodes: 10}   # PyTorch's init: the first population of the train defaults when this was declared
  best: {learner: plan_random, reward: none}
  portfolio: {learner: plan_random, reward: events, merl.rl_learner: portfolio, merl.rl_slot: worst, dqn.dueling: true, dqn.double_q: true, dqn.tau: 0.005, dqn.target_update_interval: 1, dqn.gradient_steps: 200}
  restarts_archive: {learner: plan_random, reward: events, ea.archive_share: 0.5, merl.rl_learner: persistent, merl.rl_slot: worst, merl.rl_restarts: 5, merl.rl_restart_from: archive, merl.variation: critic, merl.variation_share: 0.1, dqn.dueling: true, dqn.double_q: true, dqn.tau: 0.005, dqn.target_update_interval: 1, dqn.gradient_steps: 200}   # exploratory: stepping stones and restarts together
  restarts_states: {learner: plan_random, reward: events, ea.archive_share: 0.5, merl.rl_learner: persistent, merl.rl_slot: worst, merl.rl_restarts: 5, merl.rl_restart_from: states, merl.variation: critic, merl.variation_share: 0.1, dqn.dueling: true, dqn.double_q: true, dqn.tau: 0.005, dqn.target_update_interval: 1, dqn.gradient_steps: 200}   # exploratory: restarts from the archive of states
  pga: {learner: plan_random, reward: events, ea.archive_share: 0.5, merl.rl_learner: persistent, merl.rl_slot: worst, merl.variation: pga, merl.variation_share: 0.5, dqn.dueling: true, dqn.double_q: true, dqn.tau: 0.005, dqn.target_update_interval: 1, dqn.gradient_steps: 200}   # exploratory: PGA-MAP-Elites' critic operator
primary:                  # the pre-registered test against the baseline
  metric: heldout         # mean G of the best policy on the held-out scenarios
  test: mannwhitney
  alternative: greater
  alpha: 0.05
  methods: [best]
evaluate: {scenario: random_nearest, episodes: 100, seed: 1000003}
