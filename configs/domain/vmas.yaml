# domain=vmas: VMAS (pip install 'erl-sb3[vmas]'), its own defaults over configs/train.yaml's MOP-BS ones.
# A scenario= or reward= on the command line wins over the two below.
scenario: navigation      # configs/vmas/<name>.yaml (BenchMARL's task configs) or any VMAS scenario's name
reward: env               # VMAS's own per-agent rewards label the learner's transitions
eval_episodes: 200        # eval_score: the generation's champion's mean return on 200 episodes of their own (BenchMARL's paper)
ea:
  population_size: 50     # 50 members x 4 episodes x 100 steps: 2*10^4 frames a generation
  episodes: 4             # episodes are drawn per member (VMAS): one alone selects on luck
  reevaluate: true        # elites meet new episodes too, so no lucky elite stays
  elites: 5
  tournament_size: 3
  init: default           # PyTorch's layer init (homing is MOP-BS's)
  reach_bonus: 0.0        # MOP-BS's reach: none here
dqn:
  net_arch: [64]          # the trunk, one set of weights run on each agent's own observation
  heading: false          # MOP-BS's 8 compass moves: none here
  decentralized: true     # each head reads its own agent's observation (as MAPPO's and QMIX's actors)
td3:                      # the learner with scenario.actions=continuous (each agent's 2-D force): MultiHeadTD3
  net_arch: [64]          # the actor's trunk, one set of weights run on each agent's own observation
  decentralized: true     # each actor head reads its own agent's observation; the critics read them all
