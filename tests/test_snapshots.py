"""Policy snapshots on the numpy point mass: one per evaluation, each reproduces its step's deterministic
policy, switched off they are absent and the metrics unchanged, a resumed run writes the same ones."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from pear.errors import UsageError
from pear.learn.presets import resolve
from pear.workflows.report_figures import choose_snapshots
from pear.learn.evaluation import evaluate
from pear.learn.run_folder import SNAPSHOTS, list_snapshots, load_snapshot
from pear.learn.trainer import Trainer

from pointmass import ENV, strip_timing, write_demos
from smoke import smoke

SMALL = smoke(eval_every=100, eval_train_episodes=1)
X = np.random.default_rng(0).standard_normal((7, 3))
G = np.random.default_rng(1).standard_normal((7, 2))


def _cfg(demos: Path, **over):
    return resolve("pear-irl", ENV, "cpu", {**SMALL, "demos": str(demos), **over})


def _actions(agent) -> list[np.ndarray]:
    return [lv.act(X, G, True) for lv in agent.levels]


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    return write_demos(tmp_path_factory.mktemp("demos") / "pm.h5", 10)


@pytest.fixture(scope="module")
def run(demos, tmp_path_factory):
    """A finished run, with the deterministic actions of both levels recorded at every evaluation. It
    evaluates in-process, so that a row's callback comes before training moves on (with ``eval_async`` it
    comes when the child reports); the other tests' runs evaluate in a child and must match this one."""
    out = tmp_path_factory.mktemp("runs") / "on"
    trainer = Trainer(_cfg(demos, eval_async=False), out)
    at_eval: dict[int, list[np.ndarray]] = {}
    trainer.run(lambda step, row: at_eval.__setitem__(step, _actions(trainer.agent)) if row else None)
    return out, trainer, at_eval


def test_a_snapshot_at_every_evaluation_reproduces_that_policy(run, demos, tmp_path):
    out, trainer, at_eval = run
    snaps = list_snapshots(out)
    assert [s for s, _ in snaps] == [r["env_steps"] for r in trainer.metrics] == sorted(at_eval)
    assert [load_snapshot(p)["step"] for _, p in snaps] == [r["step"] for r in trainer.metrics]
    assert all(p.stat().st_size < (out / "checkpoint.pt").stat().st_size / 5 for _, p in snaps)
    fresh = Trainer(_cfg(demos), tmp_path / "fresh")  # an untrained agent takes each snapshot's policy
    for (steps, path), row in zip(snaps, trainer.metrics):
        snap = load_snapshot(path)
        assert snap["env_steps"] == steps and set(snap["policy"]) == {"levels", "goal_bounds"}
        fresh.agent.load_policy_state(snap["policy"])
        for a, b in zip(_actions(fresh.agent), at_eval[steps]):
            assert np.array_equal(a, b)
        n = row["test_episodes"]
        assert evaluate(fresh.eval_env, fresh.agent, "test", n)["success"] == row["test_success"]
    assert not any(np.array_equal(a, b) for a, b in zip(at_eval[snaps[0][0]], at_eval[snaps[-1][0]]))


def test_switched_off_no_snapshots_same_metrics(run, demos, tmp_path):
    rows = Trainer(_cfg(demos, snapshots=False), tmp_path / "off").run()
    assert not (tmp_path / "off" / SNAPSHOTS).exists() and list_snapshots(tmp_path / "off") == []
    assert strip_timing(rows) == strip_timing(run[1].metrics)


class _Kill(Exception):
    pass


def test_resumed_run_writes_the_same_snapshots(run, demos, tmp_path):
    def killer(step, row):  # die during the episodes after the second evaluation
        if row is None and step > 150:
            raise _Kill
    with pytest.raises(_Kill):
        Trainer(_cfg(demos), tmp_path / "cut").run(killer)
    assert len(list_snapshots(tmp_path / "cut")) == 2
    t = Trainer(_cfg(demos), tmp_path / "cut")
    assert t.resume()
    t.run()
    full, cut = list_snapshots(run[0]), list_snapshots(tmp_path / "cut")
    assert [s for s, _ in cut] == [s for s, _ in full]
    for (_, a), (_, b) in zip(full, cut):
        pa, pb = load_snapshot(a)["policy"], load_snapshot(b)["policy"]
        assert pa["goal_bounds"] == pb["goal_bounds"]
        for la, lb in zip(pa["levels"], pb["levels"]):
            for part in ("actor", "norm"):
                assert all(torch.equal(la[part][k], lb[part][k]) for k in la[part])


def test_choose_snapshots():
    steps = [0, 104, 205, 301, 402, 510]
    assert choose_snapshots(steps) == [104, 301, 510]  # first after 0, middle, last
    assert choose_snapshots([0, 120]) == [120]
    assert choose_snapshots([0]) == [0]
    assert choose_snapshots(steps, [100, 300, 500]) == [104, 301, 510]  # the evaluation of each grid point
    assert choose_snapshots(steps, [0, 205]) == [0, 205]
    with pytest.raises(UsageError, match="no snapshot at or after step 600"):
        choose_snapshots(steps, [600])


def test_averaged_actor_acts_and_is_what_the_snapshot_keeps(demos, tmp_path):
    """With actor_avg the deterministic actions (evaluation) come from the averaged actor, not the online
    one, and the snapshot reproduces them."""
    trainer = Trainer(_cfg(demos, steps=200, actor_avg=0.05), tmp_path / "avg")
    trainer.run()
    acts = _actions(trainer.agent)
    online = [torch.tanh(lv.sac.actor.net(lv.inputs(X, G)).chunk(2, -1)[0]).detach().numpy()
              for lv in trainer.agent.levels]
    assert not any(np.allclose(a, b) for a, b in zip(acts, online))
    fresh = Trainer(_cfg(demos, actor_avg=0.05), tmp_path / "fresh")
    fresh.agent.load_policy_state(load_snapshot(list_snapshots(tmp_path / "avg")[-1][1])["policy"])
    assert all(np.array_equal(a, b) for a, b in zip(_actions(fresh.agent), acts))
