"""Smoke-size run settings shared by the tests: runs of seconds that still pass through every stage
(evaluation, re-population of D_g, the final held-out test) at least once."""

from __future__ import annotations

from pear.learn.config import spelled

SMOKE = {"steps": 300, "eval_every": 150, "eval_episodes": 4, "eval_train_episodes": 2, "final_eval_episodes": 4,
         "final_eval_train_episodes": 2,
         "repopulate_every": 150, "hidden": (32, 32), "batch_size": 32, "updates_per_episode": 3, "n_demos": 8}
TINY = {"steps": 40, "eval_every": 20, "eval_episodes": 2, "eval_train_episodes": 1, "final_eval_episodes": 2,
        "final_eval_train_episodes": 1,
        "repopulate_every": 20, "hidden": (16, 16), "batch_size": 16, "updates_per_episode": 2, "n_demos": 4}


def smoke(base: dict = SMOKE, **changes) -> dict:
    """``base`` with ``changes``; a change to None leaves that field at its preset's value."""
    return {k: v for k, v in {**base, **changes}.items() if v is not None}


def as_sets(over: dict) -> list[str]:
    """The same settings as `pear train` / `pear sweep` options: ``--set=key=value`` each."""
    return [f"--set={k}={spelled(v)}" for k, v in over.items()]
