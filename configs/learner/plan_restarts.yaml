# learner=plan_restarts: learner=plan (random plans as the first population, heading heads) with
# the search that holds on fresh seeds: population 400 with 20 elites (a generation costs 1.5x
# population 100's on `scale` and scores 4x the members) and a restart from fresh random plans
# once the best G has not risen in 300 generations. On `scale` it reaches 16 on 10 of 10 fresh
# seeds within 43 s, where population 100 stalls at 15 on 3 (experiment=plan_scale_fresh, chosen
# on pilot seeds 300-309; docs/results_pages/plan.md). It spends more env steps than population 100.
#   python -m erl_sb3.train learner=plan_restarts reward=none scenario=scale
ea:
  init: homing
  population_size: 400
  elites: 20
  restart_after: 300
dqn:
  heading: true
