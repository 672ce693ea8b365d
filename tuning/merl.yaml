# Reward (L1) together with EA and DQN settings.
reward.dist_opt: {low: 2000.0, high: 20000.0}
reward.scale: {low: 500.0, high: 10000.0, log: true}
ea.population_size: {low: 10, high: 100, type: int, log: true}
ea.elites: {low: 1, high: 5, type: int}
ea.mutation_strength: {low: 0.02, high: 1.0, log: true}
ea.mutation_frac: {low: 0.01, high: 0.5, log: true}
ea.tournament_size: {low: 2, high: 5, type: int}
dqn.learning_rate: {low: 0.00001, high: 0.01, log: true}
dqn.gradient_steps: {low: 10, high: 500, type: int, log: true}
dqn.gamma: {low: 0.9, high: 0.999}
