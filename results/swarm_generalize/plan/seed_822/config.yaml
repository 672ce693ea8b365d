domain: mopbs
reward:
  name: none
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
    - -90.0
    - 90.0
  current: null
learner: plan_restarts
algorithm: merl
seed: 822
generations: 1000000
max_seconds: 600
stop_at_fitness: null
eval_episodes: 0
name: seed_822
runs_dir: runs/swarm_generalize/plan
resume: null
device: cpu
threads: 1
checkpoint_every: 100
checkpoint: light
progress: false
log_interval: 0
print_config: false
ea:
  population_size: 400
  episodes: 10
  elites: 20
  tournament_size: 10
  crossover: rows
  crossover_prob: 1.0
  archive_share: 0.0
  mutation_prob: 0.9
  mutation_frac: 0.1
  mutation_strength: 0.5
  super_mutation_prob: 0.05
  super_mutation_strength: 10.0
  reset_prob: 0.05
  weight_limit: 1000000.0
  epsilon: 0.0
  reevaluate: true
  reach_bonus: 0.5
  init: homing
  hold_position: 0
  restart_after: 300
  evaluator: local
  actors: 2
merl:
  rl_every: 1
  rl_learner: clone
  rl_slot: child
  rl_explore: 0
  rl_explore_epsilon: 0.2
  rl_restarts: 0
  rl_restart_from: best
  variation: ssne
  variation_share: 0.5
  distill_steps: 50
  distill_lr: 0.01
  distill_margin: 0.05
  distill_batch: 256
  distill_compile: auto
  portfolio_gammas:
  - 0.9
  - 0.99
  - 0.999
  portfolio_mc: true
  portfolio_ucb: 1.0
dqn:
  net_arch: []
  head_arch: []
  heading: true
  learning_rate: 0.0001
  gamma: 0.9
  batch_size: 256
  gradient_steps: 100
  buffer_size: 1000000
  target_update_interval: 100
  tau: 1.0
  loss: mse
  max_grad_norm: 10.0
  train_trunk: false
  double_q: false
  replay_ratio: null
  dueling: false
  decentralized: false
  compile: auto
td3:
  net_arch: []
  head_arch: []
  critic_arch:
  - 64
  - 64
  learning_rate: 0.001
  gamma: 0.9
  batch_size: 256
  gradient_steps: 100
  buffer_size: 1000000
  tau: 0.005
  loss: mse
  train_trunk: false
  replay_ratio: null
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  decentralized: false
rl_only:
  steps_per_generation: 1000
  learning_starts: 1000
  train_freq: 4
  gradient_steps: 1
  exploration_fraction: 0.3
  exploration_final_eps: 0.05
peer:
  frames_per_batch: null
  max_frames: null
  eval_every: 1
