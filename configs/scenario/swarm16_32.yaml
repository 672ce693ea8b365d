# 16 AUVs and 32 tasks evenly spread on the half circle of radius 30000 facing away from the
# base (bearings 90 - 180 (i + 1/2) / 32 degrees, i = 0..31), with the comm range of 20000: every task
# needs a chain 2 robots deep (ceil(30000 / (comm_range - 3 speed))), so 8 chains of 2 go out and
# each tip visits its share of 32/8 neighbouring tasks. The chains for any N (scripted:chain) score the maximum,
# G = 32 + 16, within the horizon of 100 steps (tests/test_swarm.py).
base: [0.0, 0.0]
tasks:
  - [1472.030, 29963.864]
  - [4401.914, 29675.295]
  - [7289.405, 29100.938]
  - [10106.696, 28246.322]
  - [12826.653, 27119.679]
  - [15423.082, 25731.858]
  - [17870.979, 24096.226]
  - [20146.769, 22228.534]
  - [22228.534, 20146.769]
  - [24096.226, 17870.979]
  - [25731.858, 15423.082]
  - [27119.679, 12826.653]
  - [28246.322, 10106.696]
  - [29100.938, 7289.405]
  - [29675.295, 4401.914]
  - [29963.864, 1472.030]
  - [29963.864, -1472.030]
  - [29675.295, -4401.914]
  - [29100.938, -7289.405]
  - [28246.322, -10106.696]
  - [27119.679, -12826.653]
  - [25731.858, -15423.082]
  - [24096.226, -17870.979]
  - [22228.534, -20146.769]
  - [20146.769, -22228.534]
  - [17870.979, -24096.226]
  - [15423.082, -25731.858]
  - [12826.653, -27119.679]
  - [10106.696, -28246.322]
  - [7289.405, -29100.938]
  - [4401.914, -29675.295]
  - [1472.030, -29963.864]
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
