# Paper geometry with the 4 task positions drawn per episode from a seeded distribution.
# Task flags and positions are observed, since they change from episode to episode.
base: [0.0, 0.0]
tasks: null
n_agents: 4
comm_range: 20000.0
speed: 1000.0
task_radius: 1000.0
horizon: 100
obs_scale: 30000.0
obs_task_flags: true
obs_task_positions: true
obs_nearest_task: false
obs_time: false
random_tasks:
  n_tasks: 4
  radius: [25000.0, 35000.0]
  bearing: [-90.0, 90.0]
current: null
