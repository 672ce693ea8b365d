# 32 AUVs and 32 tasks evenly spread on the half circle of radius 45000 facing away from the
# base (bearings 90 - 180 (i + 1/2) / 32 degrees, i = 0..31), with the comm range of 20000: every task
# needs a chain 3 robots deep (ceil(45000 / (comm_range - 3 speed))), so 10 chains of 3 go out and
# each tip visits its share of 32/10 neighbouring tasks. The chains for any N (scripted:chain) score the maximum,
# G = 32 + 32, within the horizon of 100 steps (tests/test_swarm.py).
base: [0.0, 0.0]
tasks:
  - [2208.045, 44945.796]
  - [6602.871, 44512.943]
  - [10934.108, 43651.406]
  - [15160.043, 42369.483]
  - [19239.979, 40679.518]
  - [23134.623, 38597.787]
  - [26806.469, 36144.339]
  - [30220.153, 33342.801]
  - [33342.801, 30220.153]
  - [36144.339, 26806.469]
  - [38597.787, 23134.623]
  - [40679.518, 19239.979]
  - [42369.483, 15160.043]
  - [43651.406, 10934.108]
  - [44512.943, 6602.871]
  - [44945.796, 2208.045]
  - [44945.796, -2208.045]
  - [44512.943, -6602.871]
  - [43651.406, -10934.108]
  - [42369.483, -15160.043]
  - [40679.518, -19239.979]
  - [38597.787, -23134.623]
  - [36144.339, -26806.469]
  - [33342.801, -30220.153]
  - [30220.153, -33342.801]
  - [26806.469, -36144.339]
  - [23134.623, -38597.787]
  - [19239.979, -40679.518]
  - [15160.043, -42369.483]
  - [10934.108, -43651.406]
  - [6602.871, -44512.943]
  - [2208.045, -44945.796]
n_agents: 32
comm_range: 20000.0
speed: 1000.0
task_radius: 1000.0
horizon: 100
obs_scale: 45000.0
obs_task_flags: true
obs_task_positions: false
obs_nearest_task: false
obs_time: false
random_tasks: null
current: null
