# The paper scenario under an ocean current: a constant northward drift of 150 per step
# plus a weak shear that grows with the distance east of the base.
base: [0.0, 0.0]
tasks:
  - [11480.503, 27716.386]
  - [27716.386, 11480.503]
  - [27716.386, -11480.503]
  - [11480.503, -27716.386]
n_agents: 4
comm_range: 20000.0
speed: 1000.0
task_radius: 1000.0
horizon: 100
obs_scale: 30000.0
obs_task_flags: false
obs_task_positions: false
obs_nearest_task: false
obs_time: false
random_tasks: null
current:
  velocity: [0.0, 150.0]
  gradient: [[0.0, 0.0], [100.0, 0.0]]
