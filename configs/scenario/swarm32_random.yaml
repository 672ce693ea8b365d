# swarm32's AUVs with 32 task positions drawn per episode: radius uniform in [22500, 75000] (half to
# five thirds of swarm32's ring: chains 1 to 5 robots deep, ceil(radius / (comm_range - 3 speed))), bearing
# uniform in [-90, 90] degrees, and a horizon of 100 steps, so that how deep each chain goes and which
# tasks each tip visits is the problem. Task flags, positions and each robot's nearest open task are
# observed, as in random_nearest.
extends: swarm32
tasks: null
horizon: 100
obs_task_positions: true
obs_nearest_task: true
random_tasks:
  n_tasks: 32
  radius: [22500.0, 75000.0]
  bearing: [-90.0, 90.0]
