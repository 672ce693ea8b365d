algorithm: mappo
versions:
  benchmarl: 1.5.2
  torchrl: 0.11.1
  tensordict: 0.11.0
  vmas: 1.5.2
  torch: 2.13.0+cpu
experiment_changes:
  sampling_device: cpu
  train_device: cpu
  buffer_device: cpu
  prefer_continuous_actions: true
  evaluation_interval: 6000
  evaluation_episodes: 200
  render: false
  loggers:
  - csv
  create_json: false
  checkpoint_interval: 30000
  checkpoint_at_end: true
  keep_checkpoints_num: 1
  max_n_frames: null
  max_n_iters: 500
  exploration_anneal_frames: 1000000
task: balance
task_changes: {}
