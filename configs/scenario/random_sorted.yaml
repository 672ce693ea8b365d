# scenario=random with the drawn tasks numbered by increasing bearing: the same task sets, so the
# same held-out episodes, but task k always means the k-th from the right.
extends: random
random_tasks:
  n_tasks: 4
  radius: [25000.0, 35000.0]
  bearing: [-90.0, 90.0]
  sort_by_bearing: true
