# swarm64's AUVs with 64 task positions drawn per episode: radius uniform in [20000, 120000] (a third
# to twice swarm64's ring: chains 1 to 8 robots deep, ceil(radius / (comm_range - 3 speed))), bearing
# uniform in [-90, 90] degrees, and a horizon of 140 steps, so that how deep each chain goes and which
# tasks each tip visits is the problem (the chains for any N leave a fifth or so of the maximum).
# Task flags, positions and each robot's nearest open task are observed, as in random_nearest.
extends: swarm64
tasks: null
horizon: 140
obs_task_positions: true
obs_nearest_task: true
random_tasks:
  n_tasks: 64
  radius: [20000.0, 120000.0]
  bearing: [-90.0, 90.0]
