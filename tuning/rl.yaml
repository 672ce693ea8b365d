# The RL half of MERL alone (DQN settings and how the learner joins the EA), for the tuned EA of
# configs/train.yaml: does any DQN setting make the RL copy count (docs/results.md, the Optuna entry)?
dqn.learning_rate: {low: 0.00001, high: 0.01, log: true}
dqn.gradient_steps: {low: 10, high: 300, type: int, log: true}
dqn.batch_size: {low: 32, high: 512, type: int, log: true}
dqn.gamma: {low: 0.5, high: 0.99}
dqn.target_update_interval: {low: 10, high: 1000, type: int, log: true}
dqn.loss: {choices: [mse, huber]}
merl.rl_learner: {choices: [clone, persistent]}
merl.rl_slot: {choices: [child, worst]}
