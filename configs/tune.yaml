# Optuna study settings (python -m erl_sb3.tune); every other key=value is a train override.
study: null               # required: the study's name (a rerun with the same name resumes it)
n_trials: 40              # global cap of COMPLETE trials, shared by every worker of the study
seeds: [0, 1]             # each trial trains once per seed; its value is the mean of the seeds' scores
objective: final          # a run's score: final (its final best G) or mean (its best-so-far G averaged over generations)
space: null               # tuning/<space>.yaml or a YAML path; null: the reward plugin's declared ranges
storage: null             # null: sqlite file <runs_dir>/<study>/study.db; "journal"; or an RDB URL
pruner: median            # median, halving or none
pruner_warmup: 20         # reported steps (generations) before a trial may be pruned
sampler: tpe              # tpe, random, cmaes (pip install cmaes) or qmc
sampler_seed: 0           # the sampler's seed
heartbeat_interval: 10    # seconds between a running trial's heartbeats (RDB storages)
grace_period: 30          # a running trial without a heartbeat for this long is failed and retried
max_retry: 3              # retries of a failed trial (its worker died)
max_failures: 10          # this worker gives up (exit 1, naming their errors) after so many failed trials (exceptions, NaN)
progress: true            # progress bar over trials
