# scenario=random that also observes each agent's nearest incomplete task: the same episodes, and
# a plan that chains relays towards the tasks becomes linear in the observation (docs/results.md).
extends: random
obs_nearest_task: true
