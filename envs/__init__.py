"""PEAR environments, registered with Gymnasium at import under versioned ids (``pear/Maze-v0`` ...).

This folder installs as ``pear.envs`` (see pyproject.toml); it is the only part of the project that
imports ``mujoco``. Use :func:`make` with a short name or a full id.
"""

from __future__ import annotations

import importlib
import importlib.util
from dataclasses import dataclass

import gymnasium as gym

from pear.errors import UsageError


@dataclass(frozen=True)
class EnvEntry:
    name: str
    env_id: str
    entry_point: str


_ENTRIES = [
    EnvEntry("maze", "pear/Maze-v0", "pear.envs.maze:MazeEnv"),
    EnvEntry("pick", "pear/Pick-v0", "pear.envs.fetch:PickEnv"),
    EnvEntry("bin", "pear/Bin-v0", "pear.envs.fetch:BinEnv"),
    EnvEntry("hollow", "pear/Hollow-v0", "pear.envs.fetch:HollowEnv"),
    EnvEntry("rope", "pear/Rope-v0", "pear.envs.rope:RopeEnv"),
    EnvEntry("kitchen", "pear/Kitchen-v0", "pear.envs.kitchen:KitchenEnv"),
]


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


def make(name: str, **kwargs) -> gym.Env:
    """Create an environment by short name or id (unwrapped: the contract's own step/reset, no TimeLimit
    wrapper needed), or ``package.module:Class`` for a custom env with the same contract."""
    if ":" in name:
        module, _, cls = name.partition(":")
        try:
            return getattr(importlib.import_module(module), cls)(**kwargs)
        except (ImportError, AttributeError) as exc:
            raise UsageError(f"cannot load env {name!r}: {exc}") from exc
    return gym.make(resolve(name).env_id, disable_env_checker=True, **kwargs).unwrapped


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
        }
    finally:
        env.close()
