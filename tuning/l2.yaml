# L2 go-to-tasks reward: decay length.
reward.distance_scalar: {low: 1000.0, high: 50000.0, log: true}
