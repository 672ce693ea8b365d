domain: vmas
reward:
  name: env
scenario:
  name: balance
  horizon: 100
  fitness: return
  actions: continuous
  n_agents: 4
  random_package_pos_on_line: true
  package_mass: 5
learner: null
algorithm: merl
seed: 9
generations: 1000000
max_seconds: 300
stop_at_fitness: null
eval_episodes: 200
name: seed_9
runs_dir: runs/vmas_balance_continuous_episodes/best
resume: null
device: cpu
threads: 1
checkpoint_every: 50
checkpoint: light
progress: false
log_interval: 0
print_config: false
ea:
  population_size: 25
  episodes: 8
  elites: 5
  tournament_size: 3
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
  reach_bonus: 0.0
  init: default
  hold_position: 0
  restart_after: 0
  evaluator: local
  actors: 2
merl:
  rl_every: 1
  rl_learner: persistent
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
  net_arch:
  - 64
  head_arch: []
  heading: false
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
  decentralized: true
  compile: auto
td3:
  net_arch:
  - 64
  head_arch: []
  critic_arch:
  - 64
  - 64
  learning_rate: 0.0005
  gamma: 0.9
  batch_size: 256
  gradient_steps: 500
  buffer_size: 1000000
  tau: 0.005
  loss: mse
  train_trunk: true
  replay_ratio: null
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  decentralized: true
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
