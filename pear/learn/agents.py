"""Agents: a hierarchical one (the paper's two SAC levels) and a flat one, behind the same interface.

The trainer and evaluator only call ``reset(obs)``, ``act(obs, deterministic)``, ``observe(...)``,
``end_episode()``, ``update(n)``, ``repopulate()`` and ``state_dict()``. A :class:`Level` is one SAC
learner with its normaliser, online HER buffer, expert rows and extra loss terms; algorithms differ only
in the config (which IL term, which relabeler, margin on or off), never in code paths of their own.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np
import torch

from pear.learn.buffers import HERBuffer, TransitionSet, mix
from pear.errors import UsageError
from pear.learn.normalizer import Normalizer
from pear.learn.config import TrainConfig
from pear.learn.regularizers import GAILTerm, MarginTerm, make_terms
from pear.learn.relabel import (DemoArrays, ManyScore, Segments, SubgoalData, adaptive_subgoals_many,
                                build_subgoal_data, fixed_window_segments, reach_threshold, single_segment)
from pear.learn.sac import SAC, SACConfig

CPU = torch.device("cpu")


@dataclass
class EnvSpec:
    """What the agent needs to know about an environment (no simulator access)."""

    obs_dim: int
    goal_dim: int
    act_dim: int
    c: int
    horizon: int
    reward_fn: Callable[[np.ndarray, np.ndarray], np.ndarray]
    distance_fn: Callable[[np.ndarray, np.ndarray], np.ndarray]
    goal_low: np.ndarray
    goal_high: np.ndarray
    #: the env's ``reflect(obs, goals, action, flip)`` (mirrored training rows, ``augment=reflect``), if any
    reflect: Callable | None = None
    #: the env's own subgoal space, if it has one and the run uses it: the high level's action size and the
    #: maps between its actions in [-1, 1] and goals (``subgoal_to_goal``, ``goal_to_subgoal``)
    subgoal_dim: int = 0
    decode: Callable[[np.ndarray], np.ndarray] | None = None
    encode: Callable[[np.ndarray], np.ndarray] | None = None
    #: the env's no-op action (``noop_within``), if it has one
    noop: np.ndarray | None = None

    @classmethod
    def from_env(cls, env: Any, demos: Sequence[DemoArrays], c: int = 0, subgoal_space: str = "env") -> "EnvSpec":
        """Subgoal bounds: the env's ``goal_space`` if it has one, else the demos' achieved goals +10%; with
        ``subgoal_space="env"``, the env's ``subgoal_space`` and its maps where it has them."""
        space = env.observation_space
        goal_dim = space["desired_goal"].shape[0]
        if getattr(env, "goal_space", None) is not None:
            low, high = np.asarray(env.goal_space.low, np.float64), np.asarray(env.goal_space.high, np.float64)
        elif demos:
            pts = np.concatenate([np.concatenate([d.ag, d.goal]) for d in demos])
            low, high = pts.min(0), pts.max(0)
            pad = np.maximum(0.1 * (high - low), 1e-3)
            low, high = low - pad, high + pad
        else:
            low, high = np.full(goal_dim, -1.0), np.full(goal_dim, 1.0)
        reward = lambda ag, g: np.asarray(env.compute_reward(ag, g, None), np.float32)
        own = getattr(env, "subgoal_space", None) if subgoal_space == "env" else None
        noop = np.asarray(env.noop_action(), np.float32) if hasattr(env, "noop_action") else None
        return cls(space["observation"].shape[0], goal_dim, env.action_space.shape[0], c or int(env.c),
                   int(env.horizon), reward, env.goal_distance, low, high, getattr(env, "reflect", None),
                   own.shape[0] if own is not None else 0, env.subgoal_to_goal if own is not None else None,
                   env.goal_to_subgoal if own is not None else None, noop)

    @property
    def high_act_dim(self) -> int:
        """The size of the high level's action: the env's subgoal space's, else the goal's."""
        return self.subgoal_dim or self.goal_dim


def level_sac(cfg: TrainConfig) -> SACConfig:
    """The SAC settings of a run's levels: the config's own, with no RL actor loss for BC-only algorithms."""
    return dataclasses.replace(cfg.sac, rl_scale=0.0) if cfg.imitation.bc_only else cfg.sac


class Level:
    """One SAC learner over inputs [observation, goal]: normaliser, online buffer, expert rows, terms."""

    def __init__(self, obs_dim: int, goal_dim: int, act_dim: int, sac_cfg: SACConfig, cfg: TrainConfig,
                 capacity: int, reward_fn: Callable, margin: bool, il: str | None = None,
                 psi: float | None = None, device: torch.device = CPU) -> None:
        """``il``, ``psi``: this level's imitation term and its weight (default: the config's ``imitation``
        group, ``term`` and ``psi``); ``device``: where its networks and batches live."""
        x_dim = obs_dim + goal_dim
        il = cfg.imitation.term if il is None else il
        self.cfg, self.device = cfg, device
        self.norm = Normalizer(x_dim).to(device)
        if cfg.imitation.reward_source == "discriminator" and il != "irl":
            raise UsageError("reward_source=discriminator needs il=irl (the discriminator gives the reward)")
        dac = cfg.imitation.reward_source == "discriminator"
        if il == "irl" and not dac:  # the actor is the discriminator's generator
            sac_cfg = dataclasses.replace(sac_cfg, actor_beta1=cfg.imitation.gan_beta1)
        self.sac = SAC(x_dim, act_dim, sac_cfg, device)
        im = cfg.imitation
        self.terms = make_terms(il, im.psi if psi is None else psi, x_dim, act_dim, q_filter=im.bc_qfilter,
                                disc_hidden=tuple(cfg.sac.hidden), disc_lr=im.disc_lr, disc_gp=im.disc_gp,
                                margin_weight=cfg.margin.weight if margin else None,
                                disc_negatives="online" if dac else "policy", disc_beta1=im.gan_beta1)
        self.terms.to(device)  # in place: the terms' optimisers keep their parameters
        #: DAC: the discriminator whose reward replaces the env's in every critic batch
        self.reward_term = next(t for t in self.terms if isinstance(t, GAILTerm)) if dac else None
        self.buffer = HERBuffer(capacity, obs_dim, goal_dim, act_dim, reward_fn, cfg.replay.her_k)
        self.expert: TransitionSet | None = None
        #: maps the raw rows of a batch (obs, goal, act, next_obs, ...) to augmented ones (set by the agent)
        self.augment: Callable[[dict[str, np.ndarray], np.random.Generator], dict[str, np.ndarray]] | None = None

    def tensor(self, v: np.ndarray | torch.Tensor, dtype: torch.dtype = torch.float32) -> torch.Tensor:
        """An array on this level's device (one transfer)."""
        return torch.as_tensor(v, dtype=dtype).to(self.device, non_blocking=True)

    def inputs(self, obs: np.ndarray, goal: np.ndarray) -> torch.Tensor:
        return self.norm(self.tensor(np.concatenate([obs, goal], -1)))

    def inputs_parts(self, obs: np.ndarray | torch.Tensor,
                     goal: np.ndarray | torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The two column blocks of :meth:`inputs`, normalised separately (the same values), so that rows
        of each can be paired by gathering."""
        k = obs.shape[-1]
        return self.norm(self.tensor(obs), slice(0, k)), self.norm(self.tensor(goal), slice(k, None))

    def act(self, obs: np.ndarray, goal: np.ndarray, deterministic: bool) -> np.ndarray:
        actor = self.sac.eval_actor if deterministic else self.sac.actor
        return actor.act(self.inputs(obs, goal), deterministic).cpu().numpy()

    def mean_action(self, x: torch.Tensor) -> torch.Tensor:
        return self.sac.actor.act(x, deterministic=True)

    def ready(self) -> bool:
        return len(self.buffer) > 0 or (self.expert is not None and self.cfg.imitation.bc_only)

    def batch(self, rng: np.random.Generator) -> dict[str, torch.Tensor]:
        size = self.cfg.replay.batch_size
        n_exp = int(round(size * self.cfg.replay.expert_fraction)) if self.expert is not None else 0
        if self.cfg.imitation.bc_only or len(self.buffer) == 0:
            n_exp = size if self.expert is not None else 0
        online = self.buffer.sample(size - n_exp, rng) if n_exp < size else None
        expert = self.expert.sample(n_exp, rng) if n_exp else None
        b = mix(online, expert)
        if self.augment is not None:
            b = self.augment(b, rng)
        with torch.no_grad():
            t = {k: torch.from_numpy(v).to(self.device, non_blocking=True) for k, v in b.items()}
            x = self.inputs(b["obs"], b["goal"])
            r = t["r"] if self.reward_term is None else self.reward_term.reward(x, t["act"])
            return {"x": x, "x2": self.inputs(b["next_obs"], b["goal"]), "a": t["act"], "r": r, "mask": t["mask"],
                    "expert": t["expert"]}

    def update(self, batch: dict[str, torch.Tensor]) -> dict[str, float]:
        return self.sac.update(batch, self.terms)

    def observe_inputs(self, obs: np.ndarray, goal: np.ndarray) -> None:
        self.norm.update(np.concatenate([obs, goal], -1))

    def state_dict(self) -> dict[str, Any]:
        return {"sac": self.sac.state_dict(), "opt": self.sac.optimizer.state_dict(), "norm": self.norm.state_dict(),
                "terms": self.terms.state_dict(),
                "term_opts": [t.optimizer.state_dict() if t.optimizer else None for t in self.terms],
                "buffer": self.buffer.state_dict()}

    def load_state_dict(self, state: dict[str, Any], with_buffer: bool = True) -> None:
        self.sac.load_state_dict(state["sac"])
        self.sac.optimizer.load_state_dict(state["opt"])
        self.norm.load_state_dict(state["norm"])
        self.terms.load_state_dict(state["terms"])
        for t, s in zip(self.terms, state["term_opts"]):
            if t.optimizer is not None:
                t.optimizer.load_state_dict(s)
        if with_buffer:
            self.buffer.load_state_dict(state["buffer"])

    def policy_state(self) -> dict[str, Any]:
        """What deterministic acting needs (its actor and the normaliser, copied): a small snapshot, unlike
        :meth:`state_dict`."""
        copy = lambda sd: {k: v.detach().clone() for k, v in sd.items()}
        return {"actor": copy(self.sac.eval_actor.state_dict()), "norm": copy(self.norm.state_dict())}

    def load_policy_state(self, state: dict[str, Any]) -> None:
        self.sac.actor.load_state_dict(state["actor"])
        if self.sac.actor_avg is not None:  # the snapshot holds the averaged actor: both act as it did
            self.sac.actor_avg.load_state_dict(state["actor"])
        self.norm.load_state_dict(state["norm"])


class _Rollout:
    """Per-episode record of states, goals and actions for one level."""

    def __init__(self) -> None:
        self.obs: list[np.ndarray] = []
        self.ag: list[np.ndarray] = []
        self.goal: list[np.ndarray] = []
        self.act: list[np.ndarray] = []
        self.term: list[bool] = []
        self.bonus: list[float] = []

    def start(self, obs: np.ndarray, ag: np.ndarray) -> None:
        self.__init__()
        self.obs.append(obs); self.ag.append(ag)

    def step(self, goal: np.ndarray, act: np.ndarray, next_obs: np.ndarray, next_ag: np.ndarray, term: bool,
             bonus: float = 0.0) -> None:
        self.goal.append(goal); self.act.append(act); self.obs.append(next_obs); self.ag.append(next_ag)
        self.term.append(term); self.bonus.append(bonus)

    def flush(self, level: Level) -> None:
        if self.act:
            obs, goal = np.asarray(self.obs), np.asarray(self.goal)
            level.buffer.add_episode(obs, np.asarray(self.ag), goal, np.asarray(self.act), np.asarray(self.term),
                                     np.asarray(self.bonus, np.float32))
            if level.cfg.norm_inputs == "all":
                level.observe_inputs(obs[:-1], goal)
                k = level.buffer.her_k
                if level.cfg.norm_goals == "relabelled" and k:
                    # k relabelled goals per given one, as HER's batches hold them: where the task fixes its
                    # goal the given goals have no spread, and every other goal would sit at the clip
                    level.observe_inputs(np.tile(obs[:-1], (k, 1)), np.tile(np.asarray(self.ag[1:]), (k, 1)))
        self.start(self.obs[-1], self.ag[-1])


class _AgentBase:
    """Shared parts of both agents: the update loop and checkpoints."""

    levels: list[Level]

    def __init__(self, cfg: TrainConfig, spec: EnvSpec, demos: Sequence[DemoArrays], rng: np.random.Generator,
                 device: torch.device = CPU) -> None:
        self.cfg, self.spec, self.demos, self.rng, self.device = cfg, spec, list(demos), rng, device
        self.relabel_seconds = 0.0
        if cfg.norm_inputs == "demos" and not self.demos:
            raise UsageError("norm_inputs=demos needs demos (--demos FILE.h5): the normalisers would have no statistics")

    def update(self, n: int) -> dict[str, float]:
        """n gradient steps of every level (in ``levels`` order); mean of the logged losses per level."""
        sums: dict[str, float] = {}
        for _ in range(n):
            for name, level in zip(self.level_names, self.levels):
                if not level.ready():
                    continue
                batch = level.batch(self.rng)
                self._extra_batch(level, batch)
                for k, v in level.update(batch).items():
                    sums[f"{name}/{k}"] = sums.get(f"{name}/{k}", 0.0) + v
        return {k: v / n for k, v in sums.items()}

    def _extra_batch(self, level: Level, batch: dict[str, torch.Tensor]) -> None:
        pass

    def _set_augment(self, level: Level, subgoals: bool = False) -> None:
        """``augment=reflect`` / ``dihedral``: each row of the level's batches is mapped by one of the env's
        four mirrors / eight mirrors and transposes, drawn uniformly (identity included). Actions are mapped
        as env actions, or with ``subgoals`` (the high level's) as goal-space points (``to_goal``), or as
        offsets (``subgoal_range``: the difference of two mapped points, so the map's translation cancels)."""
        if self.cfg.structure.augment == "none":
            return
        reflect = self.spec.reflect
        if reflect is None:
            raise UsageError(f"augment={self.cfg.structure.augment} needs an env with reflect() (maze has one)")

        def augment(b: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, np.ndarray]:
            flip = rng.integers(8 if self.cfg.structure.augment == "dihedral" else 4, size=len(b["obs"]))
            r = self.cfg.structure.subgoal_range
            if not subgoals:
                obs, (goal,), act = reflect(b["obs"], [b["goal"]], b["act"], flip)
            elif r:
                zero = np.zeros_like(b["goal"])
                obs, (goal, tip, tail), _ = reflect(b["obs"], [b["goal"], r * b["act"], zero], None, flip)
                act = np.clip((tip - tail) / r, -1.0, 1.0)
            else:
                obs, (goal, sub), _ = reflect(b["obs"], [b["goal"], self.to_goal(b["act"])], None, flip)
                act = self.to_unit(sub)
            nxt = reflect(b["next_obs"], [], None, flip)[0]
            return {**b, "obs": obs, "goal": goal, "next_obs": nxt, "act": np.asarray(act, np.float32)}
        level.augment = augment

    def repopulate(self) -> dict[str, Any] | None:
        """Rebuild the subgoal data where the agent has any; its statistics (None: nothing rebuilt)."""
        return None

    def state_dict(self) -> dict[str, Any]:
        return {"levels": [lv.state_dict() for lv in self.levels]}

    def load_state_dict(self, state: dict[str, Any], with_buffers: bool = True) -> None:
        for lv, s in zip(self.levels, state["levels"]):
            lv.load_state_dict(s, with_buffers)
        self._after_load()

    def _after_load(self) -> None:
        pass

    def policy_state(self) -> dict[str, Any]:
        """Weights-only snapshot of the deterministic policy (no critics, optimisers or buffers)."""
        return {"levels": [lv.policy_state() for lv in self.levels]}

    def load_policy_state(self, state: dict[str, Any]) -> None:
        """Act as the snapshot's policy did; critics, buffers and D_g stay as they are."""
        if len(state["levels"]) != len(self.levels):
            raise UsageError(f"policy snapshot has {len(state['levels'])} levels, this agent {len(self.levels)}")
        for lv, s in zip(self.levels, state["levels"]):
            lv.load_policy_state(s)


class FlatAgent(_AgentBase):
    """One SAC level on [observation, desired goal]; demos give expert rows for the IL term."""

    level_names = ("flat",)

    def __init__(self, cfg: TrainConfig, spec: EnvSpec, demos: Sequence[DemoArrays], rng: np.random.Generator,
                 device: torch.device = CPU) -> None:
        super().__init__(cfg, spec, demos, rng, device)
        if cfg.replay.low_full_episode:
            raise UsageError("low_full_episode needs a low level: a hierarchical agent (levels=2)")
        self.level = Level(spec.obs_dim, spec.goal_dim, spec.act_dim, level_sac(cfg), cfg, cfg.replay.buffer_size,
                           spec.reward_fn, margin=False, device=device)
        self.levels = [self.level]
        self._set_augment(self.level)
        self.roll = _Rollout()
        self._set_expert()
        for d in self.demos:
            self.level.observe_inputs(d.obs, d.goal)

    def _set_expert(self) -> None:
        if self.cfg.imitation.term == "none" or not self.demos:
            return
        d = self.demos
        obs = np.concatenate([x.obs[:-1] for x in d]); goal = np.concatenate([x.goal[:-1] for x in d])
        nxt = np.concatenate([x.obs[1:] for x in d]); ag2 = np.concatenate([x.ag[1:] for x in d])
        self.level.expert = TransitionSet(obs, goal, np.concatenate([x.actions for x in d]), nxt,
                                          self.spec.reward_fn(ag2, goal))

    def _after_load(self) -> None:
        self._set_expert()

    def reset(self, obs: dict[str, np.ndarray]) -> None:
        self.roll.start(obs["observation"], obs["achieved_goal"])

    def act(self, obs: dict[str, np.ndarray], deterministic: bool) -> np.ndarray:
        if not deterministic and self.cfg.structure.random_eps and self.rng.random() < self.cfg.structure.random_eps:
            return self.rng.uniform(-1, 1, self.spec.act_dim).astype(np.float32)
        return self.level.act(obs["observation"], obs["desired_goal"], deterministic)

    def observe(self, obs, action, next_obs, terminated: bool, truncated: bool, learn: bool = True) -> None:
        if learn:
            self.roll.step(obs["desired_goal"], action, next_obs["observation"], next_obs["achieved_goal"], terminated)

    def end_episode(self, learn: bool = True) -> None:
        if learn:
            self.roll.flush(self.level)


class HierarchicalAgent(_AgentBase):
    """pi_H(subgoal | s, g) every c steps, pi_L(a | s, subgoal) for c steps; D_g from relabeled demos."""

    level_names = ("high", "low")

    def __init__(self, cfg: TrainConfig, spec: EnvSpec, demos: Sequence[DemoArrays], rng: np.random.Generator,
                 device: torch.device = CPU) -> None:
        super().__init__(cfg, spec, demos, rng, device)
        sac = level_sac(cfg)
        g = spec.goal_dim
        if not 0.0 <= cfg.structure.subgoal_test <= 1.0:
            raise UsageError(f"subgoal_test must be a probability, got {cfg.structure.subgoal_test}")
        if cfg.structure.subgoal_range < 0 or not np.isfinite(cfg.structure.subgoal_range):
            raise UsageError(f"subgoal_range must be >= 0 (0 = absolute subgoals), got {cfg.structure.subgoal_range}")
        if spec.decode is not None and cfg.structure.subgoal_range:
            raise UsageError("subgoal_range needs subgoals in the goal box: add --set subgoal_space=box")
        if cfg.structure.noop_within and spec.noop is None:
            raise UsageError(f"noop_within needs an env with a no-op action ({cfg.env} has none); set it to 0")
        high_sac = dataclasses.replace(sac, q_low=-float(spec.c)) if cfg.structure.high_q_low == "c" else sac
        self.high = Level(spec.obs_dim, g, spec.high_act_dim, high_sac, cfg, max(cfg.replay.buffer_size // spec.c, spec.horizon + 1),
                          spec.reward_fn, margin=cfg.margin.on and cfg.margin.level == "high",
                          il=cfg.imitation.term_high or cfg.imitation.term,
                          psi=cfg.imitation.psi_high or cfg.imitation.psi, device=device)
        self.low = Level(spec.obs_dim, g, spec.act_dim, sac, cfg, cfg.replay.buffer_size, spec.reward_fn,
                         margin=cfg.margin.on and cfg.margin.level == "low", device=device)
        self.levels = [self.high, self.low]
        self._set_augment(self.high, subgoals=True)
        self._set_augment(self.low)
        self.hl_roll, self.ll_roll = _Rollout(), _Rollout()
        #: low_full_episode: the whole episode under its final goal, for the low level's buffer
        self.ep_roll = _Rollout() if cfg.replay.low_full_episode else None
        self.dg: SubgoalData | None = None
        self._demo_rows: tuple[torch.Tensor, torch.Tensor] | None = None
        self.subgoal = np.zeros(g)
        self.subgoal_unit = np.zeros(spec.high_act_dim, np.float32)
        self.t = 0
        self.testing = False  # HAC: the current subgoal is tested (the low level acts without exploration)
        self.history: list[tuple[np.ndarray, np.ndarray]] = []  # (subgoal, reached) of this episode
        for d in self.demos:  # expert inputs count for the normalisers from the start
            self.high.observe_inputs(d.obs, d.goal)
            self.low.observe_inputs(d.obs[:-1], d.ag[1:])

    # ---------------------------------------------------------------- subgoal space
    def to_goal(self, u: np.ndarray, ag: np.ndarray | None = None) -> np.ndarray:
        """The subgoal a high-level action u in [-1, 1]^k names: the env's decoding of its subgoal space where
        the run uses one, else a point of the goal box, or with ``subgoal_range`` r the achieved goal ``ag``
        where it is proposed plus r * u (clipped to the box)."""
        low, high, r = self.spec.goal_low, self.spec.goal_high, self.cfg.structure.subgoal_range
        if self.spec.decode is not None:
            return self.spec.decode(u)
        if r:
            return np.clip(np.asarray(ag) + r * np.asarray(u), low, high)
        return low + (np.asarray(u) + 1.0) * 0.5 * (high - low)

    def to_unit(self, g: np.ndarray, ag: np.ndarray | None = None) -> np.ndarray:
        """The high-level action that names subgoal g (proposed at achieved goal ``ag``), clipped to [-1, 1]."""
        low, high, r = self.spec.goal_low, self.spec.goal_high, self.cfg.structure.subgoal_range
        if self.spec.encode is not None:
            return np.asarray(self.spec.encode(g), np.float32)
        u = (np.asarray(g) - np.asarray(ag)) / r if r else 2.0 * (np.asarray(g) - low) / (high - low) - 1.0
        return np.clip(u, -1.0, 1.0).astype(np.float32)

    # ---------------------------------------------------------------- acting
    def reset(self, obs: dict[str, np.ndarray]) -> None:
        self.t = 0
        self.testing = False
        self.history = []
        for roll in (self.hl_roll, self.ll_roll, self.ep_roll):
            if roll is not None:
                roll.start(obs["observation"], obs["achieved_goal"])

    def act(self, obs: dict[str, np.ndarray], deterministic: bool) -> np.ndarray:
        explore = not deterministic and self.cfg.structure.random_eps > 0
        if self.t % self.spec.c == 0:
            if explore and self.rng.random() < self.cfg.structure.random_eps:
                u = self.rng.uniform(-1, 1, self.spec.high_act_dim).astype(np.float32)
            else:
                u = self.high.act(obs["observation"], obs["desired_goal"], deterministic)
            self.subgoal_unit, self.subgoal = u, self.to_goal(u, obs["achieved_goal"])
            self.testing = (not deterministic and self.cfg.structure.subgoal_test > 0
                            and self.rng.random() < self.cfg.structure.subgoal_test)
        within = self.cfg.structure.noop_within
        if within and self.spec.distance_fn(obs["achieved_goal"], self.subgoal) < within:
            return self.spec.noop.copy()  # the authors' guard: leave a reached subgoal alone
        if self.testing:
            return self.low.act(obs["observation"], self.subgoal, True)
        if explore and self.rng.random() < self.cfg.structure.random_eps:
            return self.rng.uniform(-1, 1, self.spec.act_dim).astype(np.float32)
        return self.low.act(obs["observation"], self.subgoal, deterministic)

    def observe(self, obs, action, next_obs, terminated: bool, truncated: bool, learn: bool = True) -> None:
        self.t += 1
        if learn:
            self.ll_roll.step(self.subgoal, action, next_obs["observation"], next_obs["achieved_goal"], terminated)
            if self.ep_roll is not None:
                self.ep_roll.step(obs["desired_goal"], action, next_obs["observation"], next_obs["achieved_goal"],
                                  terminated)
        if self.t % self.spec.c == 0 or terminated or truncated:
            reached = next_obs["achieved_goal"]
            self.history.append((self.subgoal.copy(), reached.copy()))
            if learn:
                missed = bool((self.cfg.structure.miss_penalty or self.testing)
                              and self.spec.reward_fn(reached[None], self.subgoal[None])[0] < 0)
                if self.testing and missed:
                    self._store_test_penalty(obs["desired_goal"], next_obs)
                # hier-neg: the high level pays when the low level missed the subgoal
                penalty = -self.cfg.structure.miss_penalty if self.cfg.structure.miss_penalty and missed else 0.0
                # HAC's hindsight action: the subgoal the low level did reach
                hindsight = self.cfg.structure.hindsight_action
                act = self.to_unit(reached, self.hl_roll.ag[-1]) if hindsight else self.subgoal_unit
                self.hl_roll.step(obs["desired_goal"], act, next_obs["observation"], reached, terminated, penalty)
                self.ll_roll.flush(self.low)

    def _store_test_penalty(self, goal: np.ndarray, next_obs: dict[str, np.ndarray]) -> None:
        """HAC: a tested subgoal the low level missed gives the high level (s, g, proposed subgoal, s') with
        reward -c and no bootstrap, as a one-transition episode HER leaves alone (a ``fixed`` row)."""
        roll = self.hl_roll  # its last state is where this segment started
        self.high.buffer.add_episode(np.stack([roll.obs[-1], next_obs["observation"]]),
                                     np.stack([roll.ag[-1], next_obs["achieved_goal"]]), goal[None],
                                     self.subgoal_unit[None], np.ones(1, bool),
                                     bonus=np.full(1, -float(self.spec.c), np.float32), fixed=np.ones(1, bool))

    def end_episode(self, learn: bool = True) -> None:
        if learn:
            self.ll_roll.flush(self.low)
            self.hl_roll.flush(self.high)
            if self.ep_roll is not None:  # one episode of the whole horizon: HER draws from all of it
                self.ep_roll.flush(self.low)

    def episode_nonstationarity(self) -> float:
        """Mean distance between each proposed subgoal and the achieved goal c steps later."""
        if not self.history:
            return float("nan")
        sub, reached = map(np.asarray, zip(*self.history))
        return float(np.mean(self.spec.distance_fn(reached, sub)))

    # ---------------------------------------------------------------- learning
    def _extra_batch(self, level: Level, batch: dict[str, torch.Tensor]) -> None:
        """Margin rows: D_g states with the high level's subgoal (down) and the expert subgoal (up)."""
        if self.dg is None or not any(isinstance(t, MarginTerm) for t in level.terms):
            return
        n = max(1, int(round(self.cfg.replay.batch_size * self.cfg.replay.expert_fraction)))
        idx = self.rng.integers(len(self.dg), size=n)
        hl = self.dg.hl
        obs, ag, goal, sub_e = hl["obs"][idx], hl["ag"][idx], hl["goal"][idx], hl["subgoal"][idx]
        with torch.no_grad():
            u_pi = self.high.mean_action(self.high.inputs(obs, goal)).cpu().numpy()
            if level is self.low:
                x_down, x_up = self.low.inputs(obs, self.to_goal(u_pi, ag)), self.low.inputs(obs, sub_e)
                a_down, a_up = self.low.mean_action(x_down), self.low.mean_action(x_up)
            else:
                x_down = x_up = self.high.inputs(obs, goal)
                a_down, a_up = self.high.tensor(u_pi), self.high.tensor(self.to_unit(sub_e, ag))
        batch.update(margin_x_down=x_down, margin_a_down=a_down, margin_x_up=x_up, margin_a_up=a_up)

    def subgoal_scorer(self) -> ManyScore:
        """score_many([(demo, init, candidates), ...]): min twin Q_L(s_init, ag(s_i), a_i) of every request
        in one actor call and one critic call (see :func:`pear.learn.relabel.adaptive_subgoals_many`).

        ``relabel_action="prev"``: a_i = pi_L(s_{i-1}, s_i) (paper), computed for all demos at once up
        front; ``"init"``: a_i = pi_L(s_init, s_i) (authors' code), computed with the scores.
        """
        low, prev = self.low, self.cfg.relabel.action == "prev"
        states = np.cumsum([0] + [len(d) for d in self.demos])  # first state of each demo
        # every demo state's observation and achieved goal normalised once per re-population; the critic
        # takes each request's start state once (TwinQ.forward_shared), not once per candidate
        obs_n, ag_n = low.inputs_parts(*self._demo_states())
        with torch.no_grad():  # a_prev[s - 1] = pi_L(s_{s-1}, ag(s_s)); rows pairing two demos go unused
            a_prev = low.mean_action(torch.cat([obs_n[:-1], ag_n[1:]], -1)) if prev else None

        def score_many(requests: list[tuple[int, int, np.ndarray]]) -> list[np.ndarray]:
            d, init = np.array([r[0] for r in requests]), np.array([r[1] for r in requests])
            counts = np.array([len(r[2]) for r in requests])
            cand = np.concatenate([r[2] for r in requests])
            index = lambda v: low.tensor(v, torch.int64)
            own = index(np.repeat(np.arange(len(requests)), counts))  # each candidate's request
            x_init = obs_n[index(states[d] + init)]
            g = ag_n[index(np.repeat(states[d], counts) + cand)]
            with torch.no_grad():
                if prev:
                    a = a_prev[index(np.repeat(states[d], counts) + cand - 1)]
                else:
                    a = low.mean_action(torch.cat([x_init[own], g], -1))
                q = low.sac.q_values_shared(x_init, own, g, a).cpu().numpy()
            return np.split(q, np.cumsum(counts)[:-1])

        return score_many

    def _demo_states(self) -> tuple[torch.Tensor, torch.Tensor]:
        """All demo states' observations and achieved goals, concatenated (float32, built once per run)."""
        if self._demo_rows is None:
            cat = lambda key: self.low.tensor(np.concatenate([getattr(d, key) for d in self.demos]))
            self._demo_rows = cat("obs"), cat("ag")
        return self._demo_rows

    def window_cap(self) -> int | None:
        w = self.cfg.relabel.cap
        return None if w < 0 else (w or self.spec.c)

    def threshold(self) -> float:
        """The adaptive threshold as the rule compares it: ``reach`` steps as a raw critic value, else q_thresh."""
        r = self.cfg.relabel
        return reach_threshold(r.reach, self.cfg.sac.gamma) if r.reach > 0 else r.q_thresh

    def segments(self, mode: str = "lockstep", recorder: Callable | None = None) -> Segments:
        """Where each demo is cut and why. ``mode``: "lockstep" (one critic call per round over all demos, the
        default), "per_demo" (one call per (demo, start index)) or "per_candidate" (one call per
        candidate: the naive loop the relabel benchmark compares against); all give the same segments."""
        cfg = self.cfg
        if cfg.relabel.mode in ("fixed", "single"):
            one = (lambda n: fixed_window_segments(n, cfg.relabel.window or self.spec.c)) \
                if cfg.relabel.mode == "fixed" else single_segment
            return sum((one(len(d)) for d in self.demos), Segments([], []))
        score_many = self.subgoal_scorer()
        if recorder is not None:
            score_many = recorder(score_many)
        raw = cfg.relabel.reach > 0 or not cfg.relabel.normalize
        kw = dict(normalize=not raw, choose=cfg.relabel.choose, max_window=self.window_cap())
        lengths = [len(d) for d in self.demos]
        if mode == "lockstep":
            return adaptive_subgoals_many(score_many, lengths, self.threshold(), **kw)
        if mode == "per_demo":
            one_demo = lambda d: (lambda reqs: [score_many([(d, init, c)])[0] for _, init, c in reqs])
        elif mode == "per_candidate":
            one_demo = lambda d: (lambda reqs: [np.concatenate([score_many([(d, init, c[i:i + 1])])[0]
                                                                for i in range(len(c))]) for _, init, c in reqs])
        else:
            raise ValueError(f"unknown relabel mode {mode!r}")
        return sum((adaptive_subgoals_many(one_demo(i), [n], self.threshold(), **kw) for i, n in enumerate(lengths)),
                   Segments([], []))

    def repopulate(self) -> dict[str, float] | None:
        """Clear and rebuild D_g (Algorithm 2) and the expert rows of both levels from it; the statistics of
        the new cut (:meth:`Segments.stats`, with the subgoals of demo 0), or None where nothing was rebuilt."""
        if self.cfg.relabel.mode == "none" or not self.demos:
            return None
        if self.dg is not None and self.cfg.relabel.mode in ("fixed", "single"):
            return None
        t0 = time.perf_counter()
        cut = self.segments()
        self.set_subgoal_data(build_subgoal_data(self.demos, cut.subgoals, self.spec.reward_fn))
        self.relabel_seconds += time.perf_counter() - t0
        return {**cut.stats(), "demo0_subgoals": cut.subgoals[0]}

    def set_subgoal_data(self, dg: SubgoalData) -> None:
        self.dg = dg
        hl, ll = dg.hl, dg.ll
        self.high.expert = TransitionSet(hl["obs"], hl["goal"], self.to_unit(hl["subgoal"], hl["ag"]), hl["next_obs"],
                                         hl["r"])
        if self.cfg.replay.low_full_episode:  # the demos' own transitions under their final goal as well
            d = self.demos
            final = {"obs": np.concatenate([x.obs[:-1] for x in d]), "goal": np.concatenate([x.goal[:-1] for x in d]),
                     "act": np.concatenate([x.actions for x in d]), "next_obs": np.concatenate([x.obs[1:] for x in d])}
            final["r"] = self.spec.reward_fn(np.concatenate([x.ag[1:] for x in d]), final["goal"])
            ll = {k: np.concatenate([ll[k], np.asarray(final[k], np.float32)]) for k in final}
        self.low.expert = TransitionSet(ll["obs"], ll["goal"], ll["act"], ll["next_obs"], ll["r"])

    def state_dict(self) -> dict[str, Any]:
        out = super().state_dict()
        out["subgoals"] = None if self.dg is None else [s.tolist() for s in self.dg.subgoals]
        out["goal_bounds"] = (self.spec.goal_low.tolist(), self.spec.goal_high.tolist())
        return out

    def load_state_dict(self, state: dict[str, Any], with_buffers: bool = True) -> None:
        super().load_state_dict(state, with_buffers)
        self.spec.goal_low, self.spec.goal_high = (np.asarray(b, np.float64) for b in state["goal_bounds"])
        if state.get("subgoals") is not None and self.demos:
            self.set_subgoal_data(build_subgoal_data(self.demos, state["subgoals"], self.spec.reward_fn))

    def policy_state(self) -> dict[str, Any]:
        out = super().policy_state()
        out["goal_bounds"] = (self.spec.goal_low.tolist(), self.spec.goal_high.tolist())
        return out

    def load_policy_state(self, state: dict[str, Any]) -> None:
        super().load_policy_state(state)
        self.spec.goal_low, self.spec.goal_high = (np.asarray(b, np.float64) for b in state["goal_bounds"])


def make_agent(cfg: TrainConfig, spec: EnvSpec, demos: Sequence[DemoArrays], rng: np.random.Generator,
               device: torch.device = CPU):
    """The agent of ``cfg.structure.levels`` (1 = flat, 2 = hierarchical), its networks on ``device``."""
    return (FlatAgent if cfg.structure.levels == 1 else HierarchicalAgent)(cfg, spec, demos, rng, device)


def demo_arrays(episodes: Sequence[Any], n: int, tail: int = -1) -> list[DemoArrays]:
    """At most n successful demos as state sequences (failed expert episodes are no supervision), each
    cut ``tail`` steps after its first successful step (-1: whole)."""
    kept = [ep for ep in episodes if ep.success][:n]
    demos = [DemoArrays.from_episode(ep) for ep in kept]
    if tail < 0:
        return demos
    return [d.head(int(np.argmax(ep.successes)) + 1 + tail) for d, ep in zip(demos, kept)]
