"""MERL: the EA wrapper around a :class:`MultiHeadDQN` or, for continuous actions, a
:class:`~erl_sb3.td3.MultiHeadTD3` (paper Algorithm 1, and learners beyond it).

One generation, in order: evaluate the unevaluated members in one batched simulation (their
transitions go into the DQN's replay buffer) -> pick the champion -> the learner turns it into a
migrant, which is evaluated -> next population = elites + migrant + children (tournament
selection, crossover, mutation). A reward without a dense signal (``none``) runs EA-only.
"""

from __future__ import annotations

import dataclasses
import io
import math
import random
import time
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import torch
from gymnasium import spaces

from erl_sb3.domains import DOMAINS, Domain, DomainError, domain_record, make_domain, saved_domain, tag_model
from erl_sb3.dqn.multihead_dqn import MultiAgentOffPolicy
from erl_sb3.dqn.weights import load_policy
from erl_sb3.ea import (
    EAConfig,
    Transitions,
    elite_indices,
    next_generation,
    row_ids,
    selection_fitness,
)
from erl_sb3.ea.archive import EliteArchive
from erl_sb3.ea.operators import REACH_COLUMN
from erl_sb3.ea.sharded import make_evaluator
from erl_sb3.merl.callbacks import (
    CallbackList,
    LogTableCallback,
    MERLCallback,
    ProgressBarCallback,
    champion_columns,
)
from erl_sb3.merl.checkpoint import (
    CHECKPOINT,
    CHECKPOINT_FORMAT,
    bytes_tensor,
    numpy_rng_state,
    plugin_from_state,
    plugin_state,
    read_checkpoint,
    set_numpy_rng_state,
    write_checkpoint,
)
from erl_sb3.merl.config import MERLConfig, moved_to_merl
from erl_sb3.merl.learners import LEARNERS, Learner, LearnerSpec, make_learner
from erl_sb3.merl.variation import Variation, VariationSpec, check_archive_use, distill_config, make_variation
from erl_sb3.rewards import RewardFunction, make_reward
from erl_sb3.rewards.registry import RewardSpec
from erl_sb3.utils.threads import set_threads


def initial_population(model: MultiAgentOffPolicy, k: int) -> torch.Tensor:
    """(k, D) freshly initialized networks (PyTorch's default layer init, global seeded RNG)."""
    vectors = []
    for _ in range(k):
        for layer in model.population_net.modules():
            if hasattr(layer, "reset_parameters"):
                layer.reset_parameters()
        vectors.append(model.parameters_to_vector())
    return torch.stack(vectors)


@contextmanager
def preserved_rng() -> Iterator[None]:
    """Leave torch's, NumPy's and Python's global generators as they were (SB3's ``load`` reseeds
    them), so that asking for the best policy mid-run does not change the run."""
    states = torch.get_rng_state(), np.random.get_state(), random.getstate()  # noqa: NPY002
    try:
        yield
    finally:
        torch.set_rng_state(states[0])
        np.random.set_state(states[1])  # noqa: NPY002
        random.setstate(states[2])


class MERL:
    """Evolves a population of ``model``'s flat parameter vectors, with ``model`` as the RL half.

    :param model: the learner; its Q-network's shape is every member's shape, and its
        ``gradient_steps`` and ``batch_size`` are what the built-in learners train with.
    :param env: a domain's Gymnasium env (its ``domain`` and reward: a :class:`MOPBSEnv`, say), a
        :class:`~erl_sb3.domains.base.Domain`, anything :func:`~erl_sb3.domains.make_domain` takes
        (a MOP-BS scenario's name, mapping or :class:`Scenario`; a ``{"domain": ...}`` spec), or
        None for the model's own env.
    :param ea: the EA's settings.
    :param config: MERL's own settings: how the learner joins the EA, and the critic-guided variation.
    :param reward: labels the rollouts' transitions; None takes the env's (a scenario given as
        such takes the model env's). A reward without a dense signal runs EA-only.
    :param learner: ``clone``, ``persistent``, ``distill``, ``module:Class``, a Learner class or
        instance; None takes ``config.rl_learner``.
    :param variation: a critic-guided variation (``qfilter``, ``critic``, ``module:Class``, a
        Variation class or instance) for ``config.variation_share`` of the children; None takes
        ``config.variation`` (``ssne``: none).
    :param seed: seeds the EA's generator (episodes, selection, variation); None: the model's seed.
    :param threads: torch's CPU threads for this process, by the command line's rule: ``auto`` (1,
        measured fastest on a shared machine), an integer, or None to leave torch's setting alone.
    :param eval_episodes: where > 0, every generation's row also holds ``eval_score``: the
        generation's champion's mean fitness on this many episodes of their own (drawn from the
        seed and the generation, so a resumed run repeats them), as BenchMARL evaluates its
        current policy; counted neither in ``env_steps`` nor in ``wall_time``.
    """

    def __init__(
        self,
        model: MultiAgentOffPolicy,
        env: Any = None,
        ea: EAConfig | None = None,
        config: MERLConfig | None = None,
        reward: RewardSpec = None,
        learner: LearnerSpec | None = None,
        seed: int | None = None,
        variation: VariationSpec = None,
        threads: int | str | None = "auto",
        eval_episodes: int = 0,
    ) -> None:
        set_threads(threads)
        self.eval_episodes = eval_episodes
        self.model = model
        self.ea = ea if ea is not None else EAConfig()
        self.config = config if config is not None else MERLConfig()
        self.device = model.device
        self.domain, env_reward = _domain_and_reward(model, env, self.device)
        self.reward: RewardFunction = make_reward(reward) if reward is not None else env_reward
        # (a heading network refuses other than 8 actions itself)
        check_domain_use(
            self.domain, self.ea, self.config, self.reward, decentralized=model.population_net.decentralized
        )
        self.learner: Learner = make_learner(learner if learner is not None else self.config.rl_learner)
        self.variation: Variation | None = make_variation(
            variation if variation is not None else self.config.variation
        )
        check_archive_use(self.variation, self.config, self.ea.archive_share)
        check_model_use(model, self.domain, self.learner, self.variation)
        self.distillation = distill_config(self.config)
        self.seed = seed if seed is not None else (model.seed or 0)
        tag_model(model, self.domain)  # saved in every zip, so a policy knows its domain
        self.sim = self.domain  # its name before domains
        self.evaluator = make_evaluator(self.ea, self.domain, model.population_net, self.reward)
        self.rows = row_ids(model.population_net, self.ea.crossover)
        self.archive = (
            EliteArchive(len(self.rows), self.domain.archive_dims()) if self.ea.archive_share > 0 else None
        )
        self.state_archive = self.domain.state_archive() if self.config.rl_restart_from == "states" else None
        self.generator = torch.Generator().manual_seed(self.seed)
        k = self.ea.population_size
        self.population = self._initial_population(k).to(self.device)
        # Per member, the domain's scores (MOP-BS: mean G, tasks done, agents alive, reach).
        self.scores = torch.full((k, len(self.domain.score_names)), math.nan)
        # The best member ever (by selection fitness) and its scores; none yet: fitness -inf, the rest 0.
        self.best_vector = self.population[0].clone()
        self.best_scores = torch.tensor([-math.inf] + [0.0] * (len(self.domain.score_names) - 1))
        # The latest migrant's index while it waits for its first selection (rl_slot=child).
        self.migrant_index: int | None = None
        self.num_generations = 0  # generations done
        # ea.restart_after: restarts so far, the best fitness since the last one, and the
        # generations since it last rose.
        self.restarts, self.attempt_best, self.stagnant = 0, -math.inf, 0
        self.env_steps = 0  # every simulated episode-step: population and migrant rollouts
        self.new_transitions = 0  # transitions stored since the learner last trained
        self.wall_time = 0.0  # seconds spent in learn(), over every call and resume
        self._t0 = time.perf_counter()

    def _initial_population(self, k: int) -> torch.Tensor:
        """The first population ``ea.init`` names: fresh networks, or the domain's own (MOP-BS's
        ``homing``: random plans, every agent homing on a random point within the tasks' reach);
        its first ``ea.hold_position`` members then hold position where they start (the control)."""
        if self.ea.init == "default":
            pop = initial_population(self.model, k)
        else:
            pop = self.domain.initial_population(self.model, k, self.ea.init, self.generator)
        if self.ea.hold_position:
            pop[: self.ea.hold_position] = self.domain.hold_position(self.model)
        return pop

    # --- the loop ------------------------------------------------------------------------------
    def learn(
        self,
        generations: int,
        callback: MERLCallback | list[MERLCallback] | None = None,
        progress_bar: bool = False,
        log_interval: int | None = None,
    ) -> MERL:
        """Run ``generations`` more generations; a callback returning False stops after its
        generation. As in SB3, ``progress_bar`` shows a bar (a plain line every ``log_interval``
        generations, or 10, where stderr is not a terminal) and ``log_interval`` prints SB3's log
        table every so many generations."""
        end = self.num_generations + generations
        extra: list[MERLCallback] = []
        if progress_bar:
            extra.append(ProgressBarCallback(end, plain_every=log_interval or 10))
        if log_interval:
            extra.append(LogTableCallback(log_interval))
        callback = CallbackList([*CallbackList(callback).callbacks, *extra])
        self._t0 = time.perf_counter() - self.wall_time
        callback.on_training_start(self)
        try:
            while self.num_generations < end:
                row = self.generation()
                if callback.on_generation_end(self, row) is False:
                    break
        finally:
            for c in extra:  # a bar is closed even when a generation raised
                if isinstance(c, ProgressBarCallback):
                    c.on_training_end(self)
        callback.on_training_end(self)
        return self

    def generation(self) -> dict[str, float]:
        """One generation; returns its metrics row (the columns of ``metrics.csv``)."""
        t_gen = time.perf_counter()
        self.evaluate_population()
        champ = self.champion()
        fitness, champ_scores = self.scores[:, 0], self.scores[champ]
        stats = {"best_fitness": float(fitness.max()), "mean_fitness": float(fitness.mean()),
                 "median_fitness": float(fitness.median()),
                 **champion_columns(self.domain, champ_scores)}  # fmt: skip
        champion = self.population[champ]
        rl_vector, rl_scores, loss = self.learner_step(champion)
        self.population, self.scores, fate, self.migrant_index = next_generation(
            self.population, self.scores, rl_vector, rl_scores, self.ea, self.rows, self.generator,
            judge=self.migrant_index, vary=self._vary if self.critic_guides() else None, rl_slot=self.config.rl_slot,
            archive=self.archive,
        )  # fmt: skip
        self._restart_if_stalled(stats["best_fitness"])
        self.wall_time = time.perf_counter() - self._t0
        row = {
            "generation": self.num_generations, **stats, "rl_fitness": float(rl_scores[0]), "rl_fate": fate,
            "dqn_loss": loss, "buffer_size": self.model.replay_buffer.n_transitions, "env_steps": self.env_steps,
            "generation_seconds": time.perf_counter() - t_gen, "wall_time": self.wall_time,
        }  # fmt: skip
        if self.eval_episodes > 0:
            row["eval_score"] = self.eval_score(champion)
        if self.ea.restart_after:
            row["restarts"] = self.restarts
        self.num_generations += 1
        return row

    def _restart_if_stalled(self, top: float) -> None:
        """Start the population over from ``ea.init`` once the best fitness ``top`` (MOP-BS: G; the
        reach tie-break left out, as it creeps on a plateau) of its generations has not risen in
        ``ea.restart_after`` of them: a search whose time to the maximum is heavy-tailed gets
        fresh attempts instead of one stalled one. The best member ever stays the run's best
        policy, the learner keeps its network and data."""
        if not self.ea.restart_after:
            return
        if top > self.attempt_best:
            self.attempt_best, self.stagnant = top, 0
            return
        self.stagnant += 1
        if self.stagnant < self.ea.restart_after:
            return
        learner = self.model.parameters_to_vector()  # a fresh-network start re-initializes the model's layers
        self.population = self._initial_population(self.ea.population_size).to(self.device)
        self.model.vector_to_parameters(learner)
        self.scores = torch.full_like(self.scores, math.nan)
        self.migrant_index = None
        self.restarts, self.attempt_best, self.stagnant = self.restarts + 1, -math.inf, 0

    def eval_score(self, vector: torch.Tensor) -> float:
        """The mean fitness of ``vector`` (the generation's champion: what the EA holds now, as
        BenchMARL evaluates its current policy) on ``eval_episodes`` episodes of the evaluation's
        own, drawn from the seed and the generation (the run's generators are left alone); its time
        counts in no budget (``wall_time`` is taken before it)."""
        generator = torch.Generator().manual_seed(self.seed * 1_000_003 + self.num_generations + 1)
        ev = self.evaluator.evaluate(vector[None], self.eval_episodes, generator)
        return float(ev.fitness[0])

    def evaluate_population(self) -> None:
        """Score every unevaluated member (all of them with ``ea.reevaluate``) in one batched
        simulation; with a dense reward its transitions go into the replay buffer. The learner's
        ``config.rl_explore`` epsilon-greedy rollouts ride in the same batch: data only, never scored,
        counted in ``env_steps`` like every rollout; then the learner's :meth:`restart_rollouts`,
        with ``config.rl_restarts``."""
        todo = (self.scores[:, 0].isnan() | self.ea.reevaluate).nonzero().squeeze(1)
        self.episodes = self.evaluator.draw(self.ea.episodes, self.generator)
        members = self.population[todo.to(self.device)]
        epsilon: float | torch.Tensor = self.ea.epsilon
        explore = self.config.rl_explore if self.reward.dense and self.config.rl_every > 0 else 0
        if explore:  # the learner's current network, as it stands after its last training
            learner = self.model.parameters_to_vector().to(self.device)
            members = torch.cat([members, learner.expand(explore, -1)])
            epsilon = torch.tensor([self.ea.epsilon] * len(todo) + [self.config.rl_explore_epsilon] * explore)
        ev = self.evaluator.evaluate(members, self.ea.episodes, self.generator, epsilon,
                                     collect=self.reward.dense, start=self.episodes)  # fmt: skip
        self.scores[todo] = ev.scores[: len(todo)]
        if self.archive is not None:
            cells = self.domain.archive_cells(ev.final, len(members), self.ea.episodes)[: len(todo)]
            self.archive.add(members[: len(todo)], selection_fitness(self.scores[todo], self.ea), cells)
        self.env_steps += ev.env_steps
        if ev.transitions is not None:
            self.store(ev.transitions)
        if self.config.rl_restarts and self.reward.dense and self.model._n_updates > 0:
            self.restart_rollouts()

    def restart_rollouts(self) -> None:
        """Go-Explore's return, then explore, for the learner's data: a policy is rolled on this
        generation's episodes, one step of it is drawn (after the first, before the last), and
        ``config.rl_restarts`` epsilon-greedy rollouts of the learner's network go on from its
        states there, so that the plan's next tasks fall within the critic's horizon. The policy
        is the best so far, or with ``config.rl_restart_from="archive"`` the elite of a cell drawn
        uniformly over the MAP-Elites archive's occupied cells (Go-Explore's cell selection, its
        return made by that cell's own policy). With ``"states"`` the restarts start instead from
        states drawn uniformly over the cells of an archive of states (:class:`StateArchive`: the
        earliest state seen in each cell), which both rollouts add to, each episode at its own
        time. Their transitions are stored (with the returns of the episodes' rest) and both
        rollouts count in ``env_steps``; the critic's migrants and critic-guided variations carry
        what they find into the population."""
        policy = self.best_vector[None]
        if self.config.rl_restart_from == "archive" and self.archive is not None and len(self.archive):
            policy, _ = self.archive.sample(1, self.generator)
        best = self.evaluator.evaluate(policy.to(self.device), self.ea.episodes, self.generator,
                                       self.ea.epsilon, keep_history=True, start=self.episodes)  # fmt: skip
        self.env_steps += best.env_steps
        assert best.history is not None
        if self.state_archive is not None:
            self.state_archive.add_states(best.history, self.domain.horizon)
            if not len(self.state_archive):
                return
            start = self.state_archive.draw(self.ea.episodes, self.generator)
            start = type(start)(*(x.to(self.device) for x in start))
        else:
            if len(best.history) < 3:
                return
            start = best.history[int(torch.randint(1, len(best.history) - 1, (1,), generator=self.generator))]
        learner = self.model.parameters_to_vector().to(self.device)
        ev = self.evaluator.evaluate(learner.expand(self.config.rl_restarts, -1), self.ea.episodes, self.generator,
                                     self.config.rl_explore_epsilon, collect=True, start=start,
                                     keep_history=self.state_archive is not None)  # fmt: skip
        self.env_steps += ev.env_steps
        if self.state_archive is not None and ev.history is not None:
            self.state_archive.add_states(ev.history, self.domain.horizon)
        if ev.transitions is not None:
            self.store(ev.transitions)

    def store(self, transitions: Transitions) -> None:
        """Put a rollout's transitions into the learner's replay buffer, their actions as it stores
        them (``model.buffer_actions``: continuous actions scaled to [-1, 1])."""
        transitions = transitions._replace(actions=self.model.buffer_actions(transitions.actions))
        self.model.replay_buffer.extend_batch(*transitions)
        self.new_transitions += len(transitions.actions)

    def pending_steps(self) -> int:
        """The TD steps the learner takes now: ``model.steps_for`` the transitions stored since it
        last trained (``dqn.replay_ratio`` per transition, or ``dqn.gradient_steps``); counted
        from here on."""
        steps, self.new_transitions = self.model.steps_for(self.new_transitions), 0
        return steps

    def train_model(self) -> None:
        """The learner's :meth:`pending_steps` TD steps on its buffer, in batches of
        ``model.batch_size``. The built-in learners train through this or a stack of critics."""
        self.model.train(self.pending_steps(), self.model.batch_size)

    def champion(self) -> int:
        """The index of the generation's best member (by selection fitness); it may become the best ever."""
        champ = int(elite_indices(selection_fitness(self.scores, self.ea), 1)[0])
        self._offer_best(self.population[champ], self.scores[champ])
        return champ

    def migrates(self) -> bool:
        """Whether this generation trains the learner: a dense reward, every ``config.rl_every``-th
        generation, and data in the buffer."""
        every = self.config.rl_every
        return (
            self.reward.dense
            and every > 0
            and self.num_generations % every == 0
            and self.model.replay_buffer.n_transitions > 0
        )

    def learner_step(self, champion: torch.Tensor) -> tuple[torch.Tensor | None, torch.Tensor, float]:
        """(migrant vector or None, its scores (M,), the learner's loss): the learner's migrant,
        evaluated on this generation's episodes (those the population met), its transitions stored."""
        if not self.migrates():
            return None, torch.full((len(self.domain.score_names),), math.nan), math.nan
        vector = self.learner.migrate(self, champion).to(self.device)
        ev = self.evaluator.evaluate(vector[None], self.ea.episodes, self.generator, self.ea.epsilon,
                                     collect=True, start=self.episodes)  # fmt: skip
        self.env_steps += ev.env_steps
        self.store(ev.transitions)
        self.learner.scored(self, ev.scores[0])
        self._offer_best(vector, ev.scores[0])
        return vector, ev.scores[0], getattr(self.model, "last_loss", math.nan)

    def critic_guides(self) -> bool:
        """Whether this generation's children meet the critic-guided variation: one is set, the
        reward is dense and the learner has trained."""
        return self.variation is not None and self.reward.dense and self.model._n_updates > 0

    def _vary(self, children: torch.Tensor, first: torch.Tensor, second: torch.Tensor,
              first_fitness: torch.Tensor, second_fitness: torch.Tensor) -> torch.Tensor:  # fmt: skip
        """The children with their first ``config.variation_share`` rewritten by the variation (the
        tournaments drew them in random order, so these are a random share)."""
        m = round(self.config.variation_share * len(children))
        if m == 0:
            return children
        assert self.variation is not None
        out = children.clone()
        out[:m] = self.variation.vary(
            self, children[:m], first[:m], second[:m], first_fitness[:m], second_fitness[:m]
        )
        return out

    def _format_1_migrant_index(self) -> int | None:
        """Where the last generation's migrant sits, for a checkpoint that did not record it."""
        g = self.num_generations - 1
        migrated = g >= 0 and self.reward.dense and self.config.rl_every > 0 and g % self.config.rl_every == 0
        return self.ea.elites if migrated and self.config.rl_slot == "child" else None

    def _offer_best(self, vector: torch.Tensor, scores: torch.Tensor) -> None:
        both = selection_fitness(torch.stack([scores, self.best_scores]), self.ea)
        if bool(both[0] > both[1]):
            self.best_vector, self.best_scores = vector.clone(), scores.clone()

    # --- results --------------------------------------------------------------------------------
    def best_policy(self) -> MultiAgentOffPolicy:
        """A new model of the learner's class holding the best member found so far (the learner is
        left as it is)."""
        model_zip = io.BytesIO()
        self.model.save(model_zip, exclude=["replay_buffer"])
        with preserved_rng():
            policy = load_policy(model_zip, env=self.model.get_env(), device=self.device)
        policy.vector_to_parameters(self.best_vector)
        return policy

    # --- checkpoints ----------------------------------------------------------------------------
    def save(self, run_dir: str | Path, replay_buffer: bool = True) -> Path:
        """Write ``run_dir/checkpoint.pt`` atomically: everything :meth:`load` needs to go on
        exactly as if the run had not stopped, as tensors and plain values
        (:mod:`erl_sb3.merl.checkpoint`). Without the ``replay_buffer`` (most of its size) a
        resume goes on with an empty buffer, so the learner's data restarts. Returns its path."""
        model_zip = io.BytesIO()
        self.model.save(model_zip, exclude=["replay_buffer"])
        state = {
            "format": CHECKPOINT_FORMAT, "generation": self.num_generations, "population": self.population.cpu(),
            "scores": self.scores, "best_vector": self.best_vector.cpu(), "best_scores": self.best_scores,
            "env_steps": self.env_steps, "new_transitions": self.new_transitions, "wall_time": self.wall_time,
            "generator": self.generator.get_state(), "torch_rng": torch.get_rng_state(), "numpy_rng": numpy_rng_state(),
            "model": bytes_tensor(model_zip.getvalue()),
            "replay_buffer": self.model.replay_buffer.state_dict() if replay_buffer else None,
            "migrant_index": self.migrant_index,
            "restarts": {"count": self.restarts, "attempt_best": self.attempt_best, "stagnant": self.stagnant},
            "archive": self.archive.state_dict() if self.archive is not None else None,
            "state_archive": self.state_archive.state_dict() if self.state_archive is not None else None,
            "settings": {**domain_record(self.domain, "scenario"), "ea": dataclasses.asdict(self.ea),
                         "merl": dataclasses.asdict(self.config),
                         "reward": plugin_state(self.reward), "learner": plugin_state(self.learner), "seed": self.seed,
                         "variation": plugin_state(self.variation), "eval_episodes": self.eval_episodes},
        }  # fmt: skip
        return write_checkpoint(state, Path(run_dir) / CHECKPOINT)

    @classmethod
    def load(
        cls,
        run_dir: str | Path,
        device: str = "auto",
        reward: RewardSpec = None,
        learner: LearnerSpec | None = None,
        variation: VariationSpec = None,
        threads: int | str | None = "auto",
    ) -> MERL:
        """The MERL that :meth:`save` wrote into ``run_dir``; ``learn`` goes on from there. Nothing
        is unpickled: a reward, learner or variation that could not be saved as data (a lambda, a
        class made inside a function) must be given again. ``threads`` as in the constructor."""
        path = Path(run_dir) / CHECKPOINT
        ckpt = read_checkpoint(path)
        settings = ckpt.get("settings")
        if settings is None:
            raise ValueError(
                f"{path} does not hold the MERL settings (it was converted from checkpoint format 1, erl_sb3 "
                f"before MERL.save): resume it with `python -m erl_sb3.train resume={Path(run_dir)}`"
            )
        ea, config = saved_configs(settings)
        plugins = _saved_plugins(path, settings, config, reward=reward, learner=learner, variation=variation)
        domain = make_domain(saved_domain(settings), device="cpu")
        env = domain.make_env(plugins["reward"])
        model = load_policy(bytes(ckpt["model"].numpy()), env=env, device=device)  # restore() resets the RNGs
        eval_episodes = settings.get("eval_episodes", 0)
        merl = cls(model, saved_domain(settings), ea, config, seed=settings["seed"], threads=threads,
                   eval_episodes=eval_episodes, **plugins)  # fmt: skip
        merl.restore(ckpt)
        return merl

    def restore(self, checkpoint: str | Path | dict[str, Any]) -> None:
        """Continue from a checkpoint (a path or its loaded dict) of a run with this MERL's settings:
        the DQN, its buffer, the population, the counters and every generator."""
        ckpt = checkpoint if isinstance(checkpoint, dict) else read_checkpoint(Path(checkpoint))
        built = self.model
        self.model = load_policy(bytes(ckpt["model"].numpy()), env=built.get_env(), device=self.device)
        # A zip converted from format 1 has SB3's default gradient_steps (1): the learner's is this MERL's.
        self.model.gradient_steps = built.gradient_steps
        self.model.replay_buffer = built.replay_buffer
        if ckpt["replay_buffer"] is not None:
            self.model.replay_buffer.load_state_dict(ckpt["replay_buffer"])
        else:
            warnings.warn("the checkpoint has no replay buffer (checkpoint=light): the learner's data restarts, "
                          "so this resume is not exact", stacklevel=2)  # fmt: skip
        self.evaluator = make_evaluator(self.ea, self.domain, self.model.population_net, self.reward)
        self.population, self.scores = ckpt["population"].to(self.device), ckpt["scores"]
        self.best_vector, self.best_scores = ckpt["best_vector"].to(self.device), ckpt["best_scores"]
        self.num_generations, self.env_steps, self.wall_time = (
            ckpt["generation"],
            ckpt["env_steps"],
            ckpt["wall_time"],
        )
        self.migrant_index = ckpt.get("migrant_index", self._format_1_migrant_index())
        self.new_transitions = ckpt.get("new_transitions", 0)
        restarts = ckpt.get("restarts", {"count": 0, "attempt_best": -math.inf, "stagnant": 0})
        self.restarts, self.attempt_best, self.stagnant = (
            restarts["count"],
            restarts["attempt_best"],
            restarts["stagnant"],
        )
        if self.archive is not None and ckpt.get("archive") is not None:
            self.archive.load_state_dict(ckpt["archive"])
        if self.state_archive is not None and ckpt.get("state_archive") is not None:
            self.state_archive.load_state_dict(ckpt["state_archive"])
        self.generator.set_state(ckpt["generator"])
        torch.set_rng_state(ckpt["torch_rng"])
        set_numpy_rng_state(ckpt["numpy_rng"])  # SB3 draws from NumPy's global generator


def saved_configs(settings: dict[str, Any]) -> tuple[EAConfig, MERLConfig]:
    """The EA's and MERL's settings in a checkpoint's ``settings``; a checkpoint written before MERL
    had its own config group kept MERL's keys among the EA's."""
    ea, config = moved_to_merl(settings["ea"], settings.get("merl"))
    return EAConfig(**ea), MERLConfig(**config)


def _saved_plugins(path: Path, settings: dict[str, Any], config: MERLConfig, **given: Any) -> dict[str, Any]:
    """The reward, learner and variation that :meth:`MERL.load` builds with: each as given, else
    rebuilt from the checkpoint's data; one that is neither, and that the run needs (the variation
    only where ``config.variation`` names one), is an error that says to pass it."""
    bases = {"reward": RewardFunction, "learner": Learner, "variation": Variation}
    plugins = {
        name: value if value is not None or settings[name] is None else plugin_from_state(settings[name], bases[name], name)
        for name, value in given.items()
    }  # fmt: skip
    needed = ["reward", "learner"] + (["variation"] if make_variation(config.variation) is not None else [])
    for name in needed:
        if plugins[name] is None:
            raise ValueError(
                f"{path}: its {name} could not be saved as data; pass MERL.load(..., {name}=...)"
            )
    return plugins


def _domain_and_reward(model: MultiAgentOffPolicy, env: Any, device: Any) -> tuple[Domain, RewardFunction]:
    """The domain MERL simulates and the reward of the env it came from."""
    if hasattr(env, "domain") and hasattr(env, "reward_fn"):  # a domain's Gymnasium env
        return _trainable(env.domain, device), env.reward_fn
    vec_env = model.get_env()
    own = vec_env.get_attr("reward_fn")[0] if vec_env is not None else make_reward("none")
    if env is None:
        if vec_env is None:
            raise ValueError(
                "the model has no env: give MERL an env (a domain's env, a domain or a scenario)"
            )
        return _trainable(vec_env.get_attr("domain")[0], device), own
    if isinstance(env, Domain):
        return _trainable(env, device), own
    return make_domain(env, device=device), own


def _trainable(domain: Domain, device: Any) -> Domain:
    """A built-in domain rebuilt from its spec on ``device``, with what the trainer builds from it
    (MOP-BS's :class:`~erl_sb3.domains.mopbs.domain.MOPBSDomain` for its bare simulator); a user's domain as
    it is given."""
    return make_domain(domain.spec(), device=device) if domain.name in DOMAINS else domain


def check_domain_use(
    domain: Domain, ea: EAConfig, config: MERLConfig, reward: RewardFunction,
    heading: bool = False, decentralized: bool = False,
) -> None:  # fmt: skip
    """Refuse, naming the option and the domain, what belongs to another domain: MOP-BS's reach
    bonus (a reach where selection reads it), random-plan start, hold-position control, archives
    (a domain that does not override their methods) and heading heads (its 8 compass moves);
    restarts from a rollout's states and Ray shards (a simulator that keeps its own state);
    decentralized heads on a joint observation; and a reward written for other domains."""
    own = type(domain)
    needs = [
        (ea.init != "default", "initial_population", f"ea.init={ea.init}"),
        (ea.hold_position > 0, "hold_position", "ea.hold_position"),
        (ea.archive_share > 0, "archive_dims", "ea.archive_share"),
        (config.rl_restart_from == "states" and config.rl_restarts > 0, "state_archive", "merl.rl_restart_from=states"),
    ]  # fmt: skip
    for asked, method, option in needs:
        if asked and getattr(own, method) is getattr(Domain, method):
            raise domain.unsupported(option)
    if not domain.compilable and config.rl_restarts > 0:
        raise domain.unsupported(
            "merl.rl_restarts", "its simulator keeps its own state, so no rollout goes on from a copy of one"
        )
    if not domain.compilable and ea.evaluator == "ray":  # a shard starts the episodes sent from their state
        raise domain.unsupported(
            "ea.evaluator=ray", "its episodes start inside its simulator, not from a state sent to a shard"
        )
    if ea.reach_bonus and domain.score_names[REACH_COLUMN : REACH_COLUMN + 1] != ("reach",):
        raise domain.unsupported(f"ea.reach_bonus={ea.reach_bonus}", "it has no reach score (set it to 0)")
    if heading and domain.n_actions != 8:
        raise DomainError(f"dqn.heading=true needs MOP-BS's 8 compass moves; the {domain.name} domain has "
                          f"{domain.n_actions} actions (set dqn.heading=false)")  # fmt: skip
    if decentralized and domain.obs_size is None:
        raise DomainError(f"dqn.decentralized=true needs each agent's own observation; the {domain.name} domain "
                          "gives one joint observation (set dqn.decentralized=false)")  # fmt: skip
    check_reward_use(reward, domain)


def check_model_use(
    model: MultiAgentOffPolicy | None, domain: Domain, learner: Learner, variation: Variation | None
) -> None:
    """Refuse a model whose actions are not the domain's (MultiHeadDQN for discrete actions,
    MultiHeadTD3 for continuous ones), and on continuous actions a learner or variation that reads a DQN's
    Q-values (``continuous = False``), naming it and what works. ``model`` None: the one the
    train config would build, which fits."""
    if model is not None and isinstance(model.action_space, spaces.Box) != domain.continuous:
        wanted = (
            "MultiHeadTD3 (continuous actions)" if domain.continuous else "MultiHeadDQN (discrete actions)"
        )
        raise DomainError(f"the {domain.name} domain's actions need a {wanted}, not a {type(model).__name__}")
    if not domain.continuous:
        return
    works = ", ".join(name for name, (cls, _) in LEARNERS.items() if cls.continuous)
    if not learner.continuous:
        raise ValueError(f"merl.rl_learner={type(learner).__name__} reads a DQN's Q-values, and the "
                         f"{domain.name} domain's actions are continuous (MultiHeadTD3): choose {works}")  # fmt: skip
    if variation is not None and not variation.continuous:
        raise ValueError(f"merl.variation={type(variation).__name__} reads a DQN's Q-values, and the "
                         f"{domain.name} domain's actions are continuous (MultiHeadTD3): set merl.variation=ssne")  # fmt: skip


def check_reward_use(reward: RewardFunction, domain: Domain) -> None:
    """Refuse a reward plugin written for other domains (``domains``, None: any), or one that
    passes on rewards the domain does not give."""
    if reward.uses_env_rewards and not domain.has_env_rewards:
        raise ValueError(
            f"reward {reward.plugin_name!r} passes on the simulator's own rewards, and the {domain.name} "
            "domain gives none: choose one of its reward plugins"
        )
    if reward.domains is not None and domain.name not in reward.domains:
        raise ValueError(
            f"reward {reward.plugin_name!r} is for the {', '.join(reward.domains)} domain, not {domain.name}: "
            f"choose a reward for {domain.name} (env: the simulator's own rewards) or none"
        )
