# learner=plan_random: learner=plan (random plans as the first population, heading heads) sized
# for random task positions at 300 s of one core: a smaller population scored on more episodes
# (200 members x 50 episodes, against 1000 x 10 at the same env steps a generation), every member
# re-scored each generation. On 10 episodes a good plan soon scores the maximum by luck, and the
# run's best policy is then an early lucky one; on 50 its fitness still ranks plans late in the
# run. Chosen on pilot runs on the tuning seeds (docs/results.md, 2026-12-18: plan_generalize).
#   python -m erl_sb3.train learner=plan_random scenario=random_nearest reward=none
ea:
  init: homing
  population_size: 200
  elites: 10
  episodes: 50
  reevaluate: true
dqn:
  heading: true
