name: l2
distance_scalar: 10000.0
