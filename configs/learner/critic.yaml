# learner=critic: the best measured hybrid, sized for the default population (2000): a
# persistent critic (ERL's learner) in the worst member's slot, with 5 epsilon-greedy rollouts of
# its own a generation, dueling heads, double-DQN targets and soft target updates, training on a
# replay ratio of 0.005 (about 500-900 TD steps a generation here); PDERL's Q-filtered distillation
# crossover makes a twentieth of the children (95). Train it on the `events` reward:
#   python -m erl_sb3.train learner=critic reward=events
# At populations of 100-200 (experiment=critic, scale_critic) the same hybrid used
# dqn.replay_ratio=0.1 and merl.variation_share=0.5. Measured in docs/results_pages/hybrid.md.
# It was measured from PyTorch's layer init with plain heads, which it keeps (the train defaults now
# start from random plans with heading heads).
ea:
  init: default
merl:
  rl_learner: persistent
  rl_slot: worst
  rl_explore: 5
  variation: qfilter
  variation_share: 0.05
dqn:
  heading: false
  replay_ratio: 0.005
  dueling: true
  double_q: true
  tau: 0.005
  target_update_interval: 1
