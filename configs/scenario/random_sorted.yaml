# scenario=random with the drawn tasks numbered by increasing bearing: the same task sets, so the
# same held-out episodes, but task k always means the k-th from the right.
extends: random
random_tasks:
  sort_by_bearing: true
