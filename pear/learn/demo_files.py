"""What a training run asks of its demo file before it starts: whether it needs one, the env options it was
collected with, and whether it fits the run (checked by `pear train` and, for a whole grid before its first
job, by `pear sweep`). Imports no environment module: the sweep checks its grid without loading MuJoCo
until a demo file names an env whose facts it must ask."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pear.envs
from pear.errors import DataError, SystemRefused, UsageError
from pear.learn.config import TrainConfig


def needs_demos(cfg: TrainConfig) -> bool:
    """Whether the algorithm imitates or relabels demos (else a demo file is optional)."""
    return cfg.imitation.term != "none" or cfg.relabel.mode != "none"


def demo_env_kwargs(cfg: TrainConfig) -> dict[str, Any]:
    """The env options the demos were collected with (e.g. maze ``goal_mode``, pick ``obs_mode``), so that
    training and evaluation run the environment the demos came from; {} without a demo file."""
    if not cfg.demos or not Path(cfg.demos).is_file() or ":" in cfg.env:
        return {}
    from pear.data.hdf5 import read_env_args
    args = read_env_args(cfg.demos)
    check_env_version(str(cfg.demos), args, cfg.env)
    kwargs = args.get("env_kwargs") or {}
    if not isinstance(kwargs, dict):
        raise DataError(f"{cfg.demos}: env_kwargs is {kwargs!r}, not a set of options")
    return dict(kwargs)


def check_env_version(path: str, env_args: dict[str, Any], env: str) -> None:
    """UsageError, one line, unless a demo file's ``env_args`` name ``env``'s id (a file of another version
    of the task is refused: its states and goals mean something else)."""
    entry = pear.envs.resolve(env)
    env_id, name = env_args.get("env_id"), env_args.get("env_name")
    if env_id and env_id != entry.env_id:
        others = [e.name for e in pear.envs.REGISTRY.values() if e.env_id == env_id]
        hint = f"; train with --env {others[0]}, or collect demos of {entry.env_id}" if others else ""
        raise UsageError(f"{path} holds demos of {env_id}, but env {env} is {entry.env_id}{hint}")
    if not env_id and name and entry.name != name:
        raise UsageError(f"{path} holds demos of env {name!r}, not {env!r}")


def check_demo_file(cfg: TrainConfig) -> None:
    """Everything about ``cfg.demos`` that can be told without training: there is one where the algorithm
    needs it, it is a valid demo file (shapes against the env it names, no NaN ...), it holds demos of
    ``cfg.env`` and successful train-split ones. UsageError or DataError with one line."""
    if not cfg.demos:
        if needs_demos(cfg):
            raise UsageError(f"algo {cfg.algo} needs demonstrations: pass --demos FILE.h5")
        return
    path = Path(cfg.demos)
    if path.is_dir():
        raise SystemRefused(f"{path} is a folder, not a demo file")
    if not path.is_file():
        raise UsageError(f"demo file not found: {path}")
    from pear.data.hdf5 import validated

    report = validated(path)
    kwargs = demo_env_kwargs(cfg)
    if needs_demos(cfg) and not report.info.successful_train:
        raise DataError(f"{path} holds no successful train-split demos")
    shapes = report.info.extra.get("shapes", {})
    if shapes:
        env = pear.envs.facts(cfg.env, kwargs)
        for key, fact in (("observation", "observation"), ("desired_goal", "desired_goal"), ("actions", "action")):
            if key == "actions" and cfg.structure.primitives:
                continue
            if key in shapes and tuple(shapes[key]) != tuple(env[fact]):
                raise DataError(f"{path}: the demos' {fact.replace('_', ' ')} has size {tuple(shapes[key])}, env "
                                f"{cfg.env} has {tuple(env[fact])} (demos of another env or env option?)")
