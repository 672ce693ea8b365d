# VMAS dispersion: BenchMARL 1.5.2's task config (benchmarl/conf/task/vmas/dispersion.yaml); horizon is its max_steps.
name: dispersion
horizon: 100
n_agents: 4
n_food: 4
share_reward: true
food_radius: 0.02
penalise_by_time: false
