"""Versioned envs: short names and ids, a demo file of one version refused by the other, run folders made
before versions, the per-task values every version shares, and the agent's use of the anchored rope's
subgoal space and no-op poke."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import pear.envs
from pear.errors import UsageError
from pear.experts import make_expert
from pear.learn.presets import resolve
from pear.learn.run_folder import read_config
from pear.learn.trainer import Trainer
from pear.workflows.report_runs import load_run
from pear_cli.app import run as cli

from smoke import TINY, smoke

SMALL = smoke(TINY, steps=50, eval_every=50, eval_episodes=1, final_eval_episodes=1, updates_per_episode=1,
              repopulate_every=None, n_demos=None, demos="")
RESULTS = Path(__file__).resolve().parents[1] / "results"


def test_short_names_mean_the_newest_version_and_ids_name_each():
    assert pear.envs.resolve("rope").env_id == "pear/Rope-v2" and pear.envs.resolve("kitchen").env_id == "pear/Kitchen-v1"
    assert pear.envs.resolve("rope-v1").env_id == "pear/Rope-v1" and pear.envs.family("rope-v1") == "rope"
    assert pear.envs.resolve("rope-v0").env_id == "pear/Rope-v0" and pear.envs.resolve("pear/Kitchen-v0").name == "kitchen-v0"
    assert [pear.envs.family(n) for n in ("rope-v0", "rope", "kitchen-v0", "hier-neg")] == ["rope", "rope", "kitchen",
                                                                                           "hier-neg"]
    assert type(pear.envs.make("rope-v0")).__name__ == "RopeEnv" and pear.envs.make("kitchen").horizon == 289


def test_both_mazes_are_one_task_with_the_papers_values():
    """maze is the authors' maze (v1), maze-v0 the appendix one; c, horizon, delta, the paper's per-task
    values, the expert and the algorithms' reach hold for both."""
    assert pear.envs.resolve("maze").env_id == "pear/Maze-v1" and pear.envs.resolve("pear/Maze-v0").name == "maze-v0"
    assert pear.envs.family("maze-v0") == "maze"
    envs = [pear.envs.make(n) for n in ("maze", "maze-v0")]
    assert [type(e).__name__ for e in envs] == ["AuthorsMazeEnv", "MazeEnv"]
    assert {(e.c, e.horizon, e.delta) for e in envs} == {(15, 225, 0.05)}
    for name in ("maze", "maze-v0"):
        paper, cpu = resolve("pear-irl", name, "paper"), resolve("pear-irl", name, "cpu")
        assert (paper.steps, paper.imitation.psi, paper.relabel.repopulate_every, paper.relabel.q_thresh) == (
            473_000, 0.001, 11_000, 10.0)
        assert (cpu.steps, cpu.eval.every, cpu.relabel.q_thresh) == ({"maze": 473_000, "maze-v0": 150_000}[name],
                                                                      15_000, -13.0)
        assert type(make_expert(name)).__name__ == "RRTExpert"
        resolve("raps", name)  # the maze has primitives in both versions


def test_the_authors_maze_gives_pears_low_level_the_full_episode_copy_and_no_other_algo():
    """The cpu preset's PEAR on the authors' maze copies each whole episode into the low level's data, as the
    authors' code did (measured there); the appendix maze, the paper preset and the other algorithms keep it
    off, and a flat algorithm could not take it at all."""
    for algo in ("pear-irl", "pear-bc", "pear-irl-no-margin", "pear-bc-no-margin"):
        assert resolve(algo, "maze").replay.low_full_episode
        assert not resolve(algo, "maze-v0").replay.low_full_episode
        assert not resolve(algo, "maze", "paper").replay.low_full_episode
    for algo in ("rpl", "hac", "flat", "bc", "raps"):
        assert not resolve(algo, "maze").replay.low_full_episode
    assert not resolve("pear-irl", "maze", overrides={"low_full_episode": False}).replay.low_full_episode


def test_run_folders_without_an_env_id_are_of_the_former_version(tmp_path):
    old = RESULTS / "paper-table" / "pear-irl-rope-v0-s0"
    run = tmp_path / "old"
    shutil.copytree(old, run)
    assert json.loads((run / "config.json").read_text())["env"] == "rope" and "env_id" not in json.loads(
        (run / "env.json").read_text())
    assert read_config(run).env == "rope-v0" and load_run(run).env == "rope-v0"
    # the preset of rope-v0 it ran, not a variant of the anchored rope's; its cut, adaptive under a window cap,
    # is the cpu preset's earlier one
    assert load_run(run).algo == "pear-irl+relabel=adaptive"
    # a recorded id names the version, whatever the short name meant then
    (run / "env.json").write_text(json.dumps({"env": "rope", "env_id": "pear/Rope-v1", "env_kwargs": {}}))
    assert read_config(run).env == "rope-v1" and load_run(run).env == "rope-v1"
    (run / "env.json").write_text(json.dumps({"env": "rope", "env_id": "pear/Rope-v2", "env_kwargs": {}}))
    assert read_config(run).env == "rope" and load_run(run).env == "rope"


def test_hierarchy_on_the_anchored_rope_proposes_bends_and_leaves_a_reached_subgoal_alone(tmp_path):
    t = Trainer(resolve("hier", "rope", "cpu", SMALL), tmp_path / "a")
    agent, env = t.agent, t.env
    assert agent.spec.high_act_dim == 13 and agent.subgoal_unit.shape == (13,)
    obs, _ = env.reset(options={"split": "train", "index": 0})
    agent.reset(obs)
    action = agent.act(obs, deterministic=True)
    assert action.shape == (3,)
    np.testing.assert_allclose(agent.subgoal, env.subgoal_to_goal(agent.subgoal_unit))
    np.testing.assert_allclose(agent.to_unit(agent.subgoal), agent.subgoal_unit, atol=1e-5)
    # the authors' guard (the cpu preset's noop_within 0.1): at its subgoal the low level pokes off the rope
    assert t.cfg.structure.noop_within == 0.1
    agent.t, agent.subgoal = 1, obs["achieved_goal"].copy()  # within a segment, at its subgoal
    np.testing.assert_array_equal(agent.act(obs, deterministic=True), env.noop_action())
    box = Trainer(resolve("hier", "rope", "cpu", {**SMALL, "subgoal_space": "box", "noop_within": 0.0}), tmp_path / "b")
    assert box.agent.spec.high_act_dim == 30
    with pytest.raises(UsageError, match="subgoal_space=box"):
        Trainer(resolve("hier", "rope", "cpu", {**SMALL, "subgoal_range": 0.1}), tmp_path / "c")
    with pytest.raises(UsageError, match="no-op"):
        Trainer(resolve("hier", "pick", "cpu", {**SMALL, "noop_within": 0.1}), tmp_path / "d")


@pytest.mark.parametrize("old, new, old_id, new_id", [("kitchen-v0", "kitchen", "pear/Kitchen-v0", "pear/Kitchen-v1"),
                                                    ("maze-v0", "maze", "pear/Maze-v0", "pear/Maze-v1"),
                                                    ("rope-v1", "rope", "pear/Rope-v1", "pear/Rope-v2")])
def test_a_demo_file_of_another_version_is_refused_in_one_line(old, new, old_id, new_id, tmp_path, capsys):
    demos = tmp_path / "old.h5"
    assert cli(["collect", "--env", old, "--episodes", "1", "--out", str(demos)]) == 0
    capsys.readouterr()
    assert cli(["train", "--algo", "pear-bc", "--env", new, "--demos", str(demos), "--out",
                str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and old_id in err[0] and new_id in err[0] and f"--env {old}" in err[0]
    assert not (tmp_path / "run" / "checkpoint.pt").exists()
