scenario:
  base:
  - 0.0
  - 0.0
  tasks: null
  n_agents: 16
  comm_range: 20000.0
  speed: 1000.0
  task_radius: 1000.0
  horizon: 70
  obs_scale: 30000.0
  obs_task_flags: true
  obs_task_positions: true
  obs_nearest_task: true
  obs_time: false
  random_tasks:
    n_tasks: 16
    radius:
    - 10000.0
    - 60000.0
    bearing:
    - -45.0
    - 135.0
  current: null
episodes: 30
seed: 1000003
seconds: 60
search:
- learner=plan_restarts
- reward=none
- threads=1
- progress=false
- log_interval=0
- checkpoint_every=500
