"""Scripted demonstrators, one per environment (installed as ``pear.experts``).

An expert may read privileged simulator facts from the unwrapped env (wall layout, object poses,
Jacobians) through the env's public methods; it never imports ``mujoco`` itself.
"""

from __future__ import annotations

import importlib
from typing import Any, Protocol

import numpy as np

from pear.errors import UsageError


class Expert(Protocol):
    """Plans at reset, then maps observations to actions."""

    def reset(self, env: Any, obs: dict[str, np.ndarray]) -> None: ...

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray: ...


#: env short name -> (expert class, its settings there)
_EXPERTS: dict[str, tuple[str, dict[str, Any]]] = {
    "maze": ("pear.experts.maze:RRTExpert", {}),
    "maze-v0": ("pear.experts.maze:RRTExpert", {}),
    "pick": ("pear.experts.fetch:PickExpert", {}),
    "bin": ("pear.experts.fetch:BinExpert", {}),
    "hollow": ("pear.experts.fetch:HollowExpert", {}),
    "rope": ("pear.experts.rope:RopePoker", {}),
    "rope-v1": ("pear.experts.rope:RopePoker", {}),
    "rope-v0": ("pear.experts.rope:RopePoker", {}),
    # the authors' kitchen: twice as fast in free space and a shorter hook, so both tasks end by about half
    # of its 289 steps (their human demos: 38%)
    "kitchen": ("pear.experts.kitchen:KitchenExpert", {"pace": 2.0, "hook_steps": 8}),
    "kitchen-v0": ("pear.experts.kitchen:KitchenExpert", {}),
}


def make_expert(env_name: str, **kwargs: Any) -> Expert:
    """The scripted expert of an environment (short name), with its settings there (``kwargs`` override)."""
    if env_name not in _EXPERTS:
        raise UsageError(f"no expert for env {env_name!r}; experts exist for: {', '.join(_EXPERTS)}")
    target, settings = _EXPERTS[env_name]
    kwargs = {**settings, **kwargs}
    module, cls = target.split(":")
    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as exc:
        raise UsageError(f"the {env_name} expert is not installed ({exc})") from exc
    return getattr(mod, cls)(**kwargs)
