# The paper scenario with each task's completion flag observed as well (the training default):
# with the flags, a relay-chain plan that scores the full G = 8 is a linear function of the
# observation (tests/test_ea.py), so the EA can find it with linear heads (dqn.net_arch: []).
extends: paper
obs_task_flags: true
