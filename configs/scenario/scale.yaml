# Scaled-up problem: 8 agents and 8 tasks at radius 30000, bearings -78.75 ... +78.75 degrees.
base: [0.0, 0.0]
tasks:
  - [5852.710, 29423.558]
  - [16667.107, 24944.088]
  - [24944.088, 16667.107]
  - [29423.558, 5852.710]
  - [29423.558, -5852.710]
  - [24944.088, -16667.107]
  - [16667.107, -24944.088]
  - [5852.710, -29423.558]
n_agents: 8
comm_range: 20000.0
speed: 1000.0
task_radius: 1000.0
horizon: 100
obs_scale: 30000.0
obs_task_flags: true
obs_task_positions: false
obs_nearest_task: false
obs_time: false
random_tasks: null
current: null
