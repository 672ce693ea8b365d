# swarm32's AUVs with 32 task positions drawn per episode: radius uniform in [15000, 90000] (a third
# to twice swarm32's ring: chains 1 to 6 robots deep, ceil(radius / (comm_range - 3 speed))), bearing
# uniform in [-90, 90] degrees, and a horizon of 110 steps, so that how deep each chain goes and which
# tasks each tip visits is the problem (the chains for any N leave a fifth or so of the maximum).
# Task flags, positions and each robot's nearest open task are observed, as in random_nearest.
extends: swarm32
tasks: null
horizon: 110
obs_task_positions: true
obs_nearest_task: true
random_tasks:
  n_tasks: 32
  radius: [15000.0, 90000.0]
  bearing: [-90.0, 90.0]
