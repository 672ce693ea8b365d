# VMAS navigation: BenchMARL 1.5.2's task config (benchmarl/conf/task/vmas/navigation.yaml); horizon is its max_steps.
name: navigation
horizon: 100
n_agents: 3
collisions: true
agents_with_same_goal: 1
split_goals: false
observe_all_goals: false
shared_rew: false
lidar_range: 0.35
agent_radius: 0.1
