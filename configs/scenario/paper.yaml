# The paper scenario: 4 agents leave the base; 4 tasks at radius 30000 on bearings
# +67.5, +22.5, -22.5, -67.5 degrees, beyond the 20000 comm range, so only relay chains reach them.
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
obs_nearest_task: false   # per agent, its nearest incomplete task (the base once all are done)
obs_time: false
random_tasks: null
current: null
actions: moves            # one of the 8 compass moves per robot and step; heading: an angle in radians (scenario=headings)
