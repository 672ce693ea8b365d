name: l1
dist_opt: 15000.0
scale: 3000.0
