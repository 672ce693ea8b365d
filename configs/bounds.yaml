# The per-episode limit of a random MOP-BS scenario (python -m erl_sb3.bounds scenario=swarm16_random).
scenario: swarm16_random   # a scenario that draws its tasks (random_tasks)
episodes: 30               # held-out episodes, drawn as an experiment's `evaluate` draws them
seed: 1000003              # their seed (an experiment's evaluate.seed)
seconds: 300               # the clairvoyant search's wall seconds per episode (0: the upper bound only)
workers: 1                 # episodes searched at once, one process each
out: bounds                # directory: bounds.csv (one row an episode), summary.md, and the searches' run directories
search:                    # train overrides of the search that knows the episode's tasks (learner=plan on that one layout)
  - learner=plan_restarts    # random plans, population 400, restarts: the search that holds on fresh seeds
  - reward=none
  - threads=1
  - progress=false
  - log_interval=0
  - checkpoint_every=500
