# L1 spacing reward: preferred distance and width of the Gaussian.
reward.dist_opt: {low: 2000.0, high: 20000.0}
reward.scale: {low: 500.0, high: 10000.0, log: true}
