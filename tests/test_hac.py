"""HAC's mechanisms on the point mass: hindsight actions, subgoal testing, the high level's Q bound [-c, 0]."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pear.errors import UsageError
from pear.learn.presets import resolve
from pear.learn.evaluation import rollout
from pear.learn.trainer import Trainer

from pointmass import ENV, strip_timing
from smoke import smoke

SMALL = smoke(repopulate_every=None, n_demos=None)


def _trainer(tmp_path, **over) -> Trainer:
    return Trainer(resolve("hac", ENV, "cpu", {**SMALL, "demos": "", **over}), tmp_path)


@pytest.mark.parametrize("hindsight", [True, False])
def test_high_level_stores_the_reached_subgoal_as_its_action(tmp_path, hindsight):
    t = _trainer(tmp_path, hindsight_action=hindsight, subgoal_test=0.0)
    agent = t.agent
    rollout(t.env, agent, "train", 0, deterministic=False, learn=True)
    proposed = np.array([agent.to_unit(s) for s, _ in agent.history])
    reached = np.array([agent.to_unit(r) for _, r in agent.history])
    stored = agent.high.buffer.act[:len(agent.history)]
    assert agent.high.buffer.transitions == len(agent.history) == 6  # horizon 30, c 5
    assert not np.allclose(proposed, reached, atol=0.05)  # an untrained low level misses its subgoals
    if hindsight:
        np.testing.assert_array_equal(stored, reached)
    else:
        np.testing.assert_allclose(stored, proposed, atol=1e-5)


def _drive(t: Trainer, plans: list[str]) -> tuple[list[np.ndarray], dict]:
    """One episode by hand: every action is zero (the point stays put) and after each proposal the subgoal
    is set to the current position ("reach") or 0.5 away ("miss"). Returns the missed segments' subgoals
    (unit space) and the first observation; checks that a tested segment's low level acts deterministically."""
    agent, env, c = t.agent, t.env, t.spec.c
    obs, _ = env.reset(options={"split": "train", "index": 0})
    first = obs
    agent.reset(obs)
    missed = []
    for plan in plans:
        for k in range(c):
            a = agent.act(obs, deterministic=False)
            mean = agent.low.act(obs["observation"], agent.subgoal, True)
            assert np.array_equal(a, mean) == agent.testing
            if k == 0:
                ag = obs["achieved_goal"]
                target = ag if plan == "reach" else np.where(ag > 0, ag - 0.5, ag + 0.5)
                agent.subgoal_unit = agent.to_unit(target)
                agent.subgoal = agent.to_goal(agent.subgoal_unit)
                if plan == "miss":
                    missed.append(agent.subgoal_unit.copy())
            next_obs, _, term, trunc, _ = env.step(np.zeros(2))
            agent.observe(obs, a, next_obs, term, trunc)
            obs = next_obs
    return missed, first


def test_missed_tested_subgoal_adds_a_penalty_transition(tmp_path):
    t = _trainer(tmp_path, subgoal_test=1.0)
    c, buf = t.spec.c, t.agent.high.buffer
    missed, first = _drive(t, ["reach", "miss", "reach", "miss"])
    # only the two missed tests are stored so far (the episode itself is flushed at its end)
    assert buf.episodes == 2 and buf.transitions == 2 and buf.fixed[:buf.size].sum() == 2
    rows = np.flatnonzero(buf.fixed[:buf.size])
    np.testing.assert_array_equal(buf.act[rows], np.array(missed))  # the proposed subgoal, not the reached one
    b = buf.sample(200, np.random.default_rng(0))  # HER (k = 4) leaves these rows alone
    assert (b["r"] == -c).all() and (b["mask"] == 0).all()
    np.testing.assert_allclose(b["goal"], np.repeat(first["desired_goal"][None], 200, 0), atol=1e-6)
    t.agent.end_episode()
    assert buf.episodes == 3 and buf.fixed[:buf.size].sum() == 2
    b = buf.sample(500, np.random.default_rng(1))
    fixed = np.isin(b["act"], np.array(missed)).all(1)
    assert fixed.any() and not fixed.all()
    assert np.isin(b["r"][~fixed], [-1.0, 0.0]).all() and (b["mask"][~fixed] == 1).all()


@pytest.mark.parametrize("test_p,plans", [(0.0, ["miss", "miss", "reach"]), (1.0, ["reach", "reach", "reach"])])
def test_untested_or_reached_subgoals_add_no_penalty(tmp_path, test_p, plans):
    t = _trainer(tmp_path, subgoal_test=test_p)
    _drive(t, plans)
    buf = t.agent.high.buffer
    assert buf.episodes == 0
    t.agent.end_episode()
    assert buf.episodes == 1 and not buf.fixed[:buf.size].any()


def test_high_level_targets_are_clipped_to_minus_c(tmp_path):
    t = _trainer(tmp_path)
    agent, c, gamma = t.agent, t.spec.c, t.cfg.sac.gamma
    rollout(t.env, agent, "train", 0, deterministic=False, learn=True)
    assert agent.high.sac.q_low == -c and agent.low.sac.q_low == pytest.approx(-1 / (1 - gamma))
    for level, low in ((agent.high, -c), (agent.low, -1 / (1 - gamma))):
        b = level.batch(np.random.default_rng(0))
        n = len(b["r"])
        b["mask"] = torch.zeros(n)
        b["r"] = torch.linspace(-100.0, 5.0, n)
        y = level.sac.td_target(b)
        torch.testing.assert_close(y, b["r"].clamp(low, 0.0))
        b["mask"], b["r"] = torch.ones(n), torch.full((n,), -100.0)  # bootstrapped targets too
        assert torch.allclose(level.sac.td_target(b), torch.tensor(float(low)))
    # without HAC's switch the high level keeps the discount bound
    hier = Trainer(resolve("hier", ENV, "cpu", {**SMALL, "demos": ""}), tmp_path / "hier")
    assert hier.agent.high.sac.q_low == pytest.approx(-1 / (1 - gamma))


def test_bad_hac_options_are_usage_errors(tmp_path):
    with pytest.raises(UsageError):
        _trainer(tmp_path, high_q_low="zero")
    with pytest.raises(UsageError):
        _trainer(tmp_path, subgoal_test=1.5)


def test_hac_same_seed_same_metrics(tmp_path):
    a = _trainer(tmp_path / "a").run()
    b = _trainer(tmp_path / "b").run()
    c = _trainer(tmp_path / "c", seed=1).run()
    assert strip_timing(a) == strip_timing(b) and strip_timing(a) != strip_timing(c)


def test_hac_resume_equals_uninterrupted(tmp_path):
    """The penalty rows (buffer field ``fixed``) survive a checkpoint round trip."""
    full = _trainer(tmp_path / "full", steps=450).run()

    class Kill(Exception):
        pass

    def killer(step, row):
        if row is None and step > 200:
            raise Kill
    with pytest.raises(Kill):
        _trainer(tmp_path / "cut", steps=450).run(killer)
    t = _trainer(tmp_path / "cut", steps=450)
    assert t.resume() and t.agent.high.buffer.fixed.any()
    assert strip_timing(t.run()) == strip_timing(full)
