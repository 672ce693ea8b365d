name: events
task_reward: 1.0
loss_penalty: 1.0
