# VMAS balance: BenchMARL 1.5.2's task config (benchmarl/conf/task/vmas/balance.yaml); horizon is its max_steps.
name: balance
horizon: 100
n_agents: 4
random_package_pos_on_line: true
package_mass: 5
