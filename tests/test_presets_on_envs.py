"""Every algorithm's preset resolves on every registered environment (or is refused in one line), and
trains there at smoke size so that no preset rots on a real env: a hundred-odd env steps with tiny networks,
a checkpoint written and loaded back, finite losses. Training covers PEAR-IRL and PEAR-BC on every env and
every other algorithm on two envs of different tasks, in rotation, so every env trains several kinds of
agent (the whole product, 128 runs, would take most of the suite's time for little more coverage). Each
preset's own mechanism has its focused test elsewhere (test_train, test_hac, test_primitives, test_relabel)."""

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
         "final_eval_train_episodes": 1, "hidden": (16, 16), "batch_size": 16, "updates_per_episode": 2, "n_demos": 3, "buffer_size": 5000,
         "repopulate_every": 100, "snapshots": False, "eval_async": False}


@pytest.fixture(scope="module")
def demo_files(tmp_path_factory):
    """Three expert demos per env, collected once for the module."""
    root = tmp_path_factory.mktemp("demos")
    return {env: collect(env, 3, root / f"{env}.h5", seed=0).path for env in ENVS}


def _needs_demos(algo: str) -> bool:
    values = ALGOS[algo].values
    return values.get("il", "irl") != "none" or values.get("relabel", "adaptive") != "none"


EVERY_ENV = ("pear-irl", "pear-bc")  # the product's own algorithms train on every env


def _trained_pairs() -> list[tuple[str, str]]:
    pairs = [(algo, env) for algo in EVERY_ENV for env in ENVS]
    others = [algo for algo in ALGOS if algo not in EVERY_ENV]
    for i, algo in enumerate(others):
        tasks: list[str] = []
        for env in (ENVS[(i + 3 * j) % len(ENVS)] for j in range(len(ENVS))):  # steps of 3: every env, mixed
            if len(tasks) < 2 and pear.envs.family(env) not in ALGOS[algo].not_on + tuple(tasks):
                tasks.append(pear.envs.family(env))
                pairs.append((algo, env))
    return pairs


@pytest.mark.parametrize("env", ENVS)
@pytest.mark.parametrize("algo", list(ALGOS))
def test_every_algorithm_resolves_on_every_env_or_says_why_not(algo, env):
    over = {**SMOKE, "demos": "demos.h5" if _needs_demos(algo) else ""}
    if pear.envs.family(env) in ALGOS[algo].not_on:
        with pytest.raises(UsageError, match=f"{algo} does not run on {env}"):
            resolve(algo, env, "cpu", over)
    else:
        cfg = resolve(algo, env, "cpu", over)
        assert cfg.algo == algo and cfg.env == env and cfg.steps == 100


def test_the_trained_pairs_cover_every_algorithm_and_env():
    pairs = _trained_pairs()
    assert {a for a, _ in pairs} == set(ALGOS) and {e for _, e in pairs} == set(ENVS)
    assert all(sum(e == env for _, e in pairs) >= 3 for env in ENVS)  # PEAR-IRL, PEAR-BC and a baseline at least


@pytest.mark.parametrize("algo, env", _trained_pairs())
def test_algorithms_train_on_real_envs(algo, env, demo_files, tmp_path):
    over = {**SMOKE, "demos": demo_files[env] if _needs_demos(algo) else ""}
    rows = Trainer(resolve(algo, env, "cpu", over), tmp_path / "run").run()
    last = rows[-1]
    assert last["final"] and last["env_steps"] >= 100 and 0.0 <= last["test_success"] <= 1.0
    losses = {k: v for k, v in last.items() if "/" in k and isinstance(v, float)}
    assert losses and all(math.isfinite(v) for v in losses.values()), losses
    trainer, cfg = load_run(tmp_path / "run")  # the checkpoint loads back into a fresh agent
    assert cfg.algo == algo and trainer.env_steps == last["env_steps"]
