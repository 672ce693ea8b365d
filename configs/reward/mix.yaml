name: mix
l1_weight: 1.0
l2_weight: 1.0
dist_opt: 15000.0
scale: 3000.0
distance_scalar: 10000.0
