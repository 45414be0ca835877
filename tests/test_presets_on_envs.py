"""Every algorithm trains on every registered environment at smoke size, so that no preset rots on a real
env: a hundred-odd env steps with tiny networks, a checkpoint written and loaded back, finite losses; an
algorithm that cannot run on an env says so in one line. Each preset's own mechanism has its focused test
elsewhere (test_train, test_hac, test_primitives, test_relabel)."""

from __future__ import annotations

import math

import pytest

import pear.envs
from pear.errors import UsageError
from pear.learn.algos import ALGOS
from pear.learn.presets import resolve
from pear.learn.trainer import Trainer, load_run
from pear.workflows.collect import collect

ENVS = list(pear.envs.REGISTRY)
SMOKE = {"steps": 100, "eval_every": 10**9, "eval_episodes": 1, "eval_train_episodes": 1, "final_eval_episodes": 1,
         "hidden": (16, 16), "batch_size": 16, "updates_per_episode": 2, "n_demos": 3, "buffer_size": 5000,
         "repopulate_every": 100, "snapshots": False, "eval_async": False}


@pytest.fixture(scope="module")
def demo_files(tmp_path_factory):
    """Three expert demos per env, collected once for the module."""
    root = tmp_path_factory.mktemp("demos")
    return {env: collect(env, 3, root / f"{env}.h5", seed=0).path for env in ENVS}


def _needs_demos(algo: str) -> bool:
    values = ALGOS[algo].values
    return values.get("il", "irl") != "none" or values.get("relabel", "adaptive") != "none"


@pytest.mark.parametrize("env", ENVS)
@pytest.mark.parametrize("algo", list(ALGOS))
def test_every_algorithm_trains_on_every_env(algo, env, demo_files, tmp_path):
    over = {**SMOKE, "demos": demo_files[env] if _needs_demos(algo) else ""}
    if pear.envs.family(env) in ALGOS[algo].not_on:
        with pytest.raises(UsageError, match=f"{algo} does not run on {env}"):
            resolve(algo, env, "cpu", over)
        return
    rows = Trainer(resolve(algo, env, "cpu", over), tmp_path / "run").run()
    last = rows[-1]
    assert last["final"] and last["env_steps"] >= 100 and 0.0 <= last["test_success"] <= 1.0
    losses = {k: v for k, v in last.items() if "/" in k and isinstance(v, float)}
    assert losses and all(math.isfinite(v) for v in losses.values()), losses
    trainer, cfg = load_run(tmp_path / "run")  # the checkpoint loads back into a fresh agent
    assert cfg.algo == algo and trainer.env_steps == last["env_steps"]
