# swarm16's AUVs with 16 task positions drawn per episode: radius uniform in [10000, 60000] (a third
# to twice swarm16's ring: chains 1 to 4 robots deep, ceil(radius / (comm_range - 3 speed))), bearing
# uniform in [-90, 90] degrees, and a horizon of 70 steps, so that how deep each chain goes and which
# tasks each tip visits is the problem (the chains for any N leave a fifth or so of the maximum).
# Task flags, positions and each robot's nearest open task are observed, as in random_nearest.
extends: swarm16
tasks: null
horizon: 70
obs_task_positions: true
obs_nearest_task: true
random_tasks:
  n_tasks: 16
  radius: [10000.0, 60000.0]
  bearing: [-90.0, 90.0]
