# L2 reward, EA, DQN and observation settings for learning quality on the paper scenario (docs/results.md).
reward.distance_scalar: {low: 3000.0, high: 50000.0, log: true}
ea.population_size: {low: 10, high: 60, type: int}
ea.elites: {low: 1, high: 5, type: int}
ea.mutation_strength: {low: 0.05, high: 1.0, log: true}
ea.mutation_frac: {low: 0.02, high: 0.5, log: true}
ea.super_mutation_prob: {low: 0.0, high: 0.1}
ea.reset_prob: {low: 0.0, high: 0.1}
ea.tournament_size: {low: 2, high: 5, type: int}
merl.rl_slot: {choices: [child, worst]}
dqn.learning_rate: {low: 0.0001, high: 0.01, log: true}
dqn.gradient_steps: {low: 20, high: 200, type: int, log: true}
dqn.gamma: {low: 0.9, high: 0.995}
dqn.train_trunk: {choices: [true, false]}
scenario.obs_time: {choices: [true, false]}
