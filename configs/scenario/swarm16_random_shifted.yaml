# swarm16_random's family shifted: the same 16 AUVs, radii and horizon, with the task bearings drawn
# from [-45, 135] degrees instead of [-90, 90] (the half plane turned by 45 degrees towards the
# north), so that a plan fitted to the training family meets tasks where it never saw them. The
# observation is the same (task flags, positions, each robot's nearest open task), so a policy
# trained on swarm16_random runs here unchanged (experiment=swarm_generalize's shifted family).
extends: swarm16_random
random_tasks:
  n_tasks: 16
  radius: [10000.0, 60000.0]
  bearing: [-45.0, 135.0]
