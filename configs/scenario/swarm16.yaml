# 16 AUVs and 16 tasks evenly spread on the half circle of radius 30000 facing away from the
# base (bearings 90 - 180 (i + 1/2) / 16 degrees, i = 0..15), with the comm range of 20000: every task
# needs a chain 2 robots deep (ceil(30000 / (comm_range - 3 speed))), so 8 chains of 2 go out and
# each tip visits its share of 16/8 neighbouring tasks. The chains for any N (scripted:chain) score the maximum,
# G = 16 + 16, within the horizon of 100 steps (tests/test_swarm.py).
base: [0.0, 0.0]
tasks:
  - [2940.514, 29855.542]
  - [8708.540, 28708.210]
  - [14141.902, 26457.638]
  - [19031.799, 23190.314]
  - [23190.314, 19031.799]
  - [26457.638, 14141.902]
  - [28708.210, 8708.540]
  - [29855.542, 2940.514]
  - [29855.542, -2940.514]
  - [28708.210, -8708.540]
  - [26457.638, -14141.902]
  - [23190.314, -19031.799]
  - [19031.799, -23190.314]
  - [14141.902, -26457.638]
  - [8708.540, -28708.210]
  - [2940.514, -29855.542]
n_agents: 16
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
