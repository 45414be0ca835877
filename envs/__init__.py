"""PEAR environments, registered with Gymnasium at import under versioned ids (``pear/Maze-v0`` ...).

This folder installs as ``pear.envs`` (see pyproject.toml); it is the only part of the project that
imports ``mujoco``. Use :func:`make` with a short name or a full id. A short name without a version is
the env's newest version (``rope`` is ``pear/Rope-v2``); ``rope-v1`` and ``rope-v0`` name the older ones.
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
import inspect
import json
import warnings
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from pear.errors import UsageError


@dataclass(frozen=True)
class EnvEntry:
    name: str
    env_id: str
    entry_point: str
    #: std of the Gaussian noise a default ``pear collect`` adds to every expert action: where one
    #: deterministic start meets a deterministic expert, plain collection writes one trajectory N times
    demo_noise: float = 0.0

    def standard_noise(self) -> tuple[float, float]:
        """(noisy_share, noise_std) of the env's default demo collection: noise on every attempt, or none."""
        return (1.0, self.demo_noise) if self.demo_noise else (0.0, 0.0)


_ENTRIES = [
    EnvEntry("maze", "pear/Maze-v1", "pear.envs.maze:AuthorsMazeEnv"),
    EnvEntry("pick", "pear/Pick-v0", "pear.envs.fetch:PickEnv"),
    EnvEntry("bin", "pear/Bin-v0", "pear.envs.fetch:BinEnv"),
    EnvEntry("hollow", "pear/Hollow-v0", "pear.envs.fetch:HollowEnv"),
    EnvEntry("rope", "pear/Rope-v2", "pear.envs.rope:DrawnApartRopeEnv"),
    EnvEntry("kitchen", "pear/Kitchen-v1", "pear.envs.kitchen:TaskKitchenEnv", demo_noise=0.05),
    # the other versions: the paper's appendix maze, the anchored rope whose goal is poked from its own start,
    # a free rope and a kitchen whose goal is the whole state, from perturbed starts
    EnvEntry("maze-v0", "pear/Maze-v0", "pear.envs.maze:MazeEnv"),
    EnvEntry("rope-v1", "pear/Rope-v1", "pear.envs.rope:AnchoredRopeEnv"),
    EnvEntry("rope-v0", "pear/Rope-v0", "pear.envs.rope:RopeEnv"),
    EnvEntry("kitchen-v0", "pear/Kitchen-v0", "pear.envs.kitchen:KitchenEnv"),
]

#: what a short name meant before its env had versions: run folders that record no env id are of these
UNVERSIONED = {"maze": "maze-v0", "rope": "rope-v0", "kitchen": "kitchen-v0"}


def family(name: str) -> str:
    """The task a short name belongs to, whatever its version (``rope-v0`` -> ``rope``): the key of values
    that hold for every version (the paper's per-task settings, an algorithm's unsupported tasks)."""
    base, sep, version = name.rpartition("-v")
    return base if sep and version.isdigit() else name


def _available(entry: EnvEntry) -> bool:
    return importlib.util.find_spec(entry.entry_point.split(":")[0]) is not None


#: short name -> entry, for every environment whose module is installed
REGISTRY: dict[str, EnvEntry] = {e.name: e for e in _ENTRIES if _available(e)}

for _e in REGISTRY.values():
    if _e.env_id not in gym.registry:
        gym.register(id=_e.env_id, entry_point=_e.entry_point)


def resolve(name: str) -> EnvEntry:
    """Short name or full id -> registry entry; UsageError listing the choices otherwise."""
    for entry in REGISTRY.values():
        if name in (entry.name, entry.env_id):
            return entry
    raise UsageError(f"unknown env {name!r}; choose one of: {', '.join(REGISTRY)}")


#: constructor options about rendering, not about the task (not part of an env's options)
RENDER_OPTIONS = ("render_mode", "width", "height")


def env_class(name: str) -> type:
    """The class of an environment (short name, id, or ``package.module:Class``)."""
    target = name if ":" in name else resolve(name).entry_point
    module, _, cls = target.partition(":")
    try:
        return getattr(importlib.import_module(module), cls)
    except (ImportError, AttributeError) as exc:
        raise UsageError(f"cannot load env {name!r}: {exc}") from None


def options(name: str) -> dict[str, Any]:
    """The task options an environment's constructor takes, with their defaults (rendering options aside)."""
    params = inspect.signature(env_class(name).__init__).parameters
    return {k: p.default for k, p in params.items()
            if k != "self" and k not in RENDER_OPTIONS and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}


def check_options(name: str, kwargs: dict[str, Any], *, render: bool = True) -> None:
    """UsageError for an option the env's constructor does not take (``render``: rendering options allowed)."""
    params = inspect.signature(env_class(name).__init__).parameters
    if any(p.kind == p.VAR_KEYWORD for p in params.values()):
        return
    allowed = set(options(name)) | (set(RENDER_OPTIONS) & set(params) if render else set())
    unknown = sorted(set(kwargs) - allowed)
    if unknown:
        takes = ", ".join(sorted(set(options(name)))) or "none"
        raise UsageError(f"env {name} has no option {unknown[0]!r}; its options: {takes}")


def make(name: str, **kwargs) -> gym.Env:
    """Create an environment by short name or id (unwrapped: the contract's own step/reset, no TimeLimit
    wrapper needed), or ``package.module:Class`` for a custom env with the same contract. An option the
    env does not take, or a value its constructor rejects, is a UsageError."""
    check_options(name, kwargs)
    try:
        if ":" in name:
            return env_class(name)(**kwargs)
        with warnings.catch_warnings():  # an older version is a deliberate choice here (rope-v0), not outdated
            warnings.filterwarnings("ignore", message=".*is out of date", category=DeprecationWarning)
            return gym.make(resolve(name).env_id, disable_env_checker=True, **kwargs).unwrapped
    except (TypeError, ValueError) as exc:  # a constructor's own check of an option's value
        raise UsageError(f"bad option for env {name}: {' '.join(str(exc).split())}") from None


@functools.lru_cache(maxsize=32)
def _facts(name: str, kwargs_json: str) -> dict[str, Any]:
    env = make(name, **json.loads(kwargs_json))
    try:
        spaces = env.observation_space
        out = {key: tuple(spaces[key].shape) for key in ("observation", "achieved_goal", "desired_goal")}
        out["action"] = tuple(env.action_space.shape)
        if hasattr(env, "get_state"):
            out["state"] = tuple(np.shape(env.get_state()))
        return out
    finally:
        env.close()


def facts(name: str, env_kwargs: dict[str, Any] | None = None) -> dict[str, tuple[int, ...]]:
    """The shapes of one step of an environment with options: ``observation``, ``achieved_goal``,
    ``desired_goal``, ``action`` and (MuJoCo envs) ``state``; cached per process. For the dataset formats,
    which check a file against the env it names."""
    return dict(_facts(name, json.dumps(env_kwargs or {}, sort_keys=True)))


def describe(name: str) -> dict:
    """Shapes and constants of an environment (instantiates it once)."""
    entry = resolve(name)
    env = make(entry.name)
    try:
        spaces = env.observation_space
        return {
            "name": entry.name, "id": entry.env_id,
            "observation_shape": list(spaces["observation"].shape), "goal_shape": list(spaces["desired_goal"].shape),
            "action_shape": list(env.action_space.shape), "delta": float(env.delta), "c": int(env.c),
            "horizon": int(env.horizon), "n_substeps": int(env.n_substeps), "task": env.task,
            "demo_noise": entry.demo_noise,
        }
    finally:
        env.close()
