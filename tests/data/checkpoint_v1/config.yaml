reward:
  name: l2
  distance_scalar: 10000.0
scenario:
  base:
  - 0.0
  - 0.0
  tasks:
  - - 11480.503
    - 27716.386
  - - 27716.386
    - 11480.503
  - - 27716.386
    - -11480.503
  - - 11480.503
    - -27716.386
  n_agents: 4
  comm_range: 20000.0
  speed: 1000.0
  task_radius: 1000.0
  horizon: 30
  obs_scale: 30000.0
  obs_task_flags: false
  obs_task_positions: false
  obs_nearest_task: false
  obs_time: false
  random_tasks: null
  current: null
algorithm: merl
seed: 4
generations: 2
name: old_half
runs_dir: /tmp/ref
resume: null
device: cpu
threads: null
checkpoint_every: 2
progress: false
print_config: false
ea:
  population_size: 6
  episodes: 1
  elites: 1
  tournament_size: 10
  crossover_prob: 1.0
  mutation_prob: 0.9
  mutation_frac: 0.1
  mutation_strength: 0.5
  super_mutation_prob: 0.05
  super_mutation_strength: 10.0
  reset_prob: 0.05
  weight_limit: 1000000.0
  rl_every: 1
  rl_learner: persistent
  rl_slot: child
  epsilon: 0.0
  reevaluate: false
  reach_bonus: 0.5
dqn:
  net_arch:
  - 16
  head_arch: []
  heading: false
  learning_rate: 0.0001
  gamma: 0.9
  batch_size: 32
  gradient_steps: 10
  buffer_size: 600
  target_update_interval: 100
  tau: 1.0
  loss: mse
  max_grad_norm: 10.0
  train_trunk: false
rl_only:
  steps_per_generation: 1000
  learning_starts: 1000
  train_freq: 4
  gradient_steps: 1
  exploration_fraction: 0.3
  exploration_final_eps: 0.05
