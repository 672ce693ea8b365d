# learner=plan: the best measured way to learn the whole plan at equal wall time (docs/results_pages/plan.md).
# The first population is random plans (ea.init=homing): in each member every agent homes on its
# own point drawn uniformly within the farthest task's distance of the base, with heading heads
# (dqn.heading), in which homing on a point is exactly a linear head. The points know nothing of
# the tasks; the EA moves them and grows the weights that switch targets on task flags.
#   python -m erl_sb3.train learner=plan reward=none
ea:
  init: homing
dqn:
  heading: true
