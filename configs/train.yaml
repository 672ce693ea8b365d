# MERL training (python -m erl_sb3.train). Groups: reward=<configs/reward/*>, scenario=<configs/scenario/*>; presets: domain=<configs/domain/*>, learner=<configs/learner/*>.
domain: mopbs         # the simulator: mopbs (these defaults are its own) or vmas (configs/domain/vmas.yaml: its own defaults, scenario=<configs/vmas/*> or any VMAS scenario, reward=env; pip install 'erl-sb3[vmas]')
reward: l1
scenario: paper_flags   # the paper scenario, task completion flags observed (scenario=paper: the paper's observation)
learner: null         # a preset of the ea/merl/dqn keys below, set before key=value overrides: plan (configs/learner/plan.yaml: random plans as the first population, the best measured method, which these defaults already are), plan_random (plan sized for random task positions: 200 members x 50 episodes), critic (configs/learner/critic.yaml, the best measured hybrid; with reward=events) or null (these values)
algorithm: merl       # merl (EA + heads-only DQN; reward=none: EA-only), dqn (the RL-only baseline), or a BenchMARL peer on domain=vmas: mappo, ippo, qmix, vdn, iql, masac, isac (peer: below; pip install 'erl-sb3[peers]')
seed: 0
generations: 100
max_seconds: null     # wall seconds (resumed parts included) after which the run stops as a signal stops it: checkpoint and best policy written, resume= with more goes on
stop_at_fitness: null # stop (as max_seconds does) once the best fitness (MOP-BS: G) reaches this, e.g. the scenario's maximum, where nothing is left to gain (stop_at_g: its old name)
eval_episodes: 0      # >0: every generation also evaluates its champion on this many episodes of their own (metrics.csv's eval_score; not counted in env_steps nor in the wall time); domain=vmas: 200, as BenchMARL's paper
name: null            # run directory name under runs_dir; default: <reward>-seed<seed>-<timestamp>
runs_dir: runs
resume: null          # a run directory to continue (to `generations`)
device: cpu           # cpu, cuda, cuda:1, or auto
threads: auto         # torch CPU threads: auto (1: measured the robust choice, see docs/results.md), an integer, or null (torch's default)
checkpoint_every: 20  # generations between checkpoints (one is also written at the end and on SIGINT/SIGTERM); 20 keeps their cost near 3% of a default generation
checkpoint: keep      # what an ended run keeps: keep (exact resume), light (no replay buffer; tune trials and experiment cells use it), delete
progress: true        # progress bar (a plain line every log_interval generations where stderr is not a terminal)
log_interval: 10      # generations between SB3-style log tables on stdout (0: none)
print_config: false   # print the resolved config and exit
ea:
  population_size: 2000      # batched evaluation makes a large population cheap (the paper: 10)
  episodes: 1               # episodes per fitness evaluation (greedy policies: 1 suffices on a fixed scenario)
  elites: 100
  tournament_size: 10
  crossover: rows           # the unit a child takes from one parent: rows (SSNE: each weight row) or heads (each agent's whole head)
  crossover_prob: 1.0
  archive_share: 0.0        # the share of children whose second parent is drawn from a MAP-Elites archive (pyribs; the best member per done-task subset x agents alive), uniformly over its cells; 0: no archive
  mutation_prob: 0.9
  mutation_frac: 0.1
  mutation_strength: 0.5
  super_mutation_prob: 0.05
  super_mutation_strength: 10.0
  reset_prob: 0.05
  weight_limit: 1000000.0
  epsilon: 0.0              # per-agent random-action probability in EA rollouts
  reevaluate: false         # re-evaluate the elites every generation too (random scenarios: no lucky elites)
  reach_bonus: 0.5          # in [0, 1): selection ranks G + reach_bonus * reach (how close connected agents got to the tasks)
  init: homing              # the first population: homing (random plans: each agent homes on its own random point within the tasks' reach, or follows an observed task; measured best, docs/results_pages/plan.md) or default (PyTorch's layer init)
  hold_position: 0          # a control: this many initial members hold position at the base (every agent connected: G = n_agents)
  restart_after: 0          # generations without a rise in the best G (the reach tie-break left out) before the population starts over from `init` (the best ever stays the run's best policy); 0: never
  evaluator: local          # local: one batched simulation in this process; ray: greedy evaluations sharded over Ray actors (RAY_ADDRESS, or a `ray start` cluster on this machine), the same G seed for seed
  actors: 2                 # evaluator=ray: actors, one CPU and one simulator each
merl:                       # how the learner joins the EA, and the critic-guided variation
  rl_every: 1               # every n-th generation the champion is trained by DQN and migrates (0: never)
  rl_learner: clone         # clone: DQN starts from the champion every generation (paper); persistent: from the first one only (ERL); distill: persistent, the migrant is the champion distilled towards it; portfolio: critics of several discounts and a Monte-Carlo one (portfolio_* below); or module:Class (a Learner)
  rl_slot: child            # child: the RL copy takes a child's slot; worst: it replaces the worst member
  rl_explore: 0             # the learner's own epsilon-greedy rollouts per generation, batched with the population's (data only, counted in env steps)
  rl_explore_epsilon: 0.2   # their per-agent random-action probability
  rl_restarts: 0            # Go-Explore: the learner's rollouts a generation (epsilon rl_explore_epsilon) that go on from a random mid-episode step of the best policy's episodes (data only, counted in env steps)
  rl_restart_from: best     # where the restarts go on from: best (the best policy's episodes), archive (those of the elite of a cell drawn uniformly over the MAP-Elites archive; needs ea.archive_share > 0) or states (states drawn uniformly over the cells of an archive of the earliest state seen in each, each episode at its own time)
  variation: ssne           # ssne; qfilter (PDERL's Q-filtered distillation crossover) or critic (children distilled towards the critic's greedy actions) or pga (PGA-MAP-Elites: archive elites distilled towards them; needs ea.archive_share > 0) on variation_share of the children; or module:Class (a Variation)
  variation_share: 0.5
  distill_steps: 50         # margin-loss distillation (variation, rl_learner=distill): Adam steps,
  distill_lr: 0.01          # step size as a share of each network's RMS weight,
  distill_margin: 0.05      # the target action's required lead as a share of the state's Q spread,
  distill_batch: 256        # stored states the targets are set on;
  distill_compile: auto     # linear heads' distillation step through torch.compile (qfilter about 1.5x faster, bench learner): auto once the critic has taken 10^4 TD steps, as dqn.compile (a process's first compile takes 3-5 s, a sixth of a 30 s run); true from the first; false never. Warns and runs plain where it cannot compile
  portfolio_gammas: [0.9, 0.99, 0.999]  # rl_learner=portfolio (CERL): the TD critics' discounts, trained in one stacked step,
  portfolio_mc: true        # and a critic of Monte-Carlo returns (each agent's reward over the rest of its complete episode);
  portfolio_ucb: 1.0        # UCB1 on the G of each critic's migrants picks the one that migrates (exploration weight, in units of G)
dqn:
  net_arch: []              # trunk layers; [] = linear heads on the observation (the paper: [64, 64])
  head_arch: []
  heading: true             # heads output a 2-D heading; action values are its projections on the 8 moves (homing on a point is then a linear head)
  learning_rate: 0.0001
  gamma: 0.9
  batch_size: 256
  gradient_steps: 100       # TD steps per migration (when replay_ratio is null)
  buffer_size: 1000000
  target_update_interval: 100
  tau: 1.0
  loss: mse
  max_grad_norm: 10.0
  train_trunk: false
  double_q: false           # double-DQN targets: the target network values the online network's greedy action
  replay_ratio: null        # TD steps per transition stored since the last migration (ERL/MERL: about 1); null: gradient_steps
  dueling: false            # dueling heads: Q = V(s) + A(s, a) - mean_a A (a heading head adds V to its projections)
  decentralized: false      # each head reads its own agent's observation through one shared trunk (domains whose agents observe on their own: vmas); false: the joint observation
  compile: auto             # TD steps of linear heads under Adam in compiled blocks (0.18-0.19 ms a step against 0.30-0.37 eager, bench learner): auto once the learner has taken 10^4 steps, where the compiling (about 7 s a process, about 1 s with inductor's cache warm) pays; true from the first; false never. Warns and runs plain where it cannot compile
td3:                        # the learner where the actions are continuous (MOP-BS's actions: heading, VMAS's actions: continuous): MultiHeadTD3 in place of MultiHeadDQN, its actor's heads 2-D headings (the angle atan2(h)) or tanh-squashed forces (what the EA evolves), per-agent critics
  net_arch: []              # the actor's trunk layers; [] = linear heads on the observation (random plans are linear heads there)
  head_arch: []
  critic_arch: [64, 64]     # each critic's layers, from the observation and every agent's (cos, sin), or its force, to one value per agent (TD3's [400, 300] cost 30 ms a step against 6 ms at batch 256 on one core, both with the autograd step: docs/results.md, 2026-12-22)
  learning_rate: 0.001      # TD3's
  gamma: 0.9
  batch_size: 256
  gradient_steps: 100       # TD3 steps per migration (when replay_ratio is null)
  buffer_size: 1000000
  tau: 0.005                # TD3's soft target updates, every policy_delay steps
  loss: mse
  train_trunk: false        # false (the paper): the actor's trunk stays as the EA made it, its heads and the critics train
  replay_ratio: null        # TD3 steps per transition stored since the last migration; null: gradient_steps
  policy_delay: 2           # critic steps per actor step (TD3's)
  target_policy_noise: 0.2  # target-policy smoothing: Gaussian noise on the target's scaled actions (units of pi, or of a box's bound), wrapped around the circle (a box's: clipped at its bound),
  target_noise_clip: 0.5    # clipped at this
  decentralized: false      # each head reads its own agent's observation through one shared trunk (as dqn.decentralized)
rl_only:                    # algorithm=dqn: MultiHeadDQN.learn on the Gymnasium env (whole network trained)
  steps_per_generation: 1000  # env steps per metrics row ("generation")
  learning_starts: 1000
  train_freq: 4
  gradient_steps: 1
  exploration_fraction: 0.3
  exploration_final_eps: 0.05
peer:                       # algorithm=<a BenchMARL learner>: BenchMARL's own base configs, changed only where erl_sb3.peers.benchmarl says (recorded in the run's peer.yaml)
  frames_per_batch: null    # frames collected an iteration (null: BenchMARL's, 6000)
  max_frames: null          # frames before the run ends (null: BenchMARL's, 3*10^6); max_seconds and generations (iterations) stop it too
  eval_every: 1             # iterations between evaluations on eval_episodes episodes (a metrics row each)
