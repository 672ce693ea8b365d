# learner=plan: the best measured way to learn the whole plan at equal wall time (docs/results_pages/plan.md).
# The first population is random plans (ea.init=homing): in each member every agent homes on its
# own point drawn uniformly within the farthest task's distance of the base, with heading heads
# (dqn.heading), in which homing on a point is exactly a linear head. Where the observation holds
# task positions or nearest open tasks, half the agents instead follow a random fraction of a
# random one of those points. None of it reads where the tasks are; the EA moves the points and
# grows the weights that switch targets on task flags.
#   python -m erl_sb3.train learner=plan reward=none
ea:
  init: homing
dqn:
  heading: true
