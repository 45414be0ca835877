"""The diagnostics read a trained run as they say: the level swap replaces the level it names and leaves
the other alone; the critic's reach profile inverts the relabeler's threshold."""

from __future__ import annotations

import importlib.util
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from pear.learn.evaluation import rollout
from pear.learn.presets import resolve
from pear.learn.relabel import reach_steps, reach_threshold
from pear.learn.trainer import Trainer

from pointmass import ENV, write_demos
from smoke import TINY, smoke

SMALL = smoke(TINY, steps=150, eval_every=150, repopulate_every=150, updates_per_episode=1,
              relabel="adaptive", relabel_reach=5, relabel_window=-1)


def _diagnostic(name: str):
    path = Path(__file__).resolve().parents[1] / "diagnostics" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> tuple[Trainer, Path]:
    tmp = tmp_path_factory.mktemp("diag")
    cfg = resolve("pear-irl", ENV, "cpu", {**SMALL, "demos": str(write_demos(tmp / "pm.h5", 6))})
    trainer = Trainer(cfg, tmp / "run")
    trainer.run()
    return trainer, tmp / "run"


def test_goal_subgoals_sends_the_trained_low_level_to_the_episodes_goal(run):
    trainer, _ = run
    env, agent = trainer.eval_env, trainer.agent
    state = _diagnostic("level_swap").swap(agent, env, ENV, "goal-subgoals", "test", {})
    assert "act" in vars(agent.high) and "act" not in vars(agent.low)  # only the high level is replaced
    for index in range(3):
        goal = env.reset(options={"split": "test", "index": index})[0]["desired_goal"]
        state["index"] = index
        rollout(env, agent, "test", index, deterministic=True, learn=False)
        subgoals = np.array([s for s, _ in agent.history])
        assert len(subgoals) >= 1
        named = np.clip(goal, agent.spec.goal_low, agent.spec.goal_high)  # as near as a proposal can name it
        np.testing.assert_allclose(subgoals, np.broadcast_to(named, subgoals.shape), atol=1e-5)


def test_reach_steps_inverts_the_reach_threshold():
    k = np.array([1.0, 5.0, 20.0, 60.0])
    np.testing.assert_allclose(reach_steps(reach_threshold(k, 0.98), 0.98), k, rtol=1e-9)
    assert reach_steps(-1 / (1 - 0.98) - 1.0, 0.98) > 1e3  # at or below the floor: out of any reach


def test_reach_profile_counts_every_start_state_and_matches_the_relabelers_scores(run):
    trainer, folder = run
    critic_reach = _diagnostic("critic_reach")
    out = critic_reach.reach_profile(str(folder), ahead=4)
    demos = trainer.agent.demos
    assert out["relabel_reach"] == 5 and [r["k"] for r in out["rows"]] == [1, 2, 3, 4]
    assert out["rows"][0]["n"] == sum(len(d) - 1 for d in demos)  # every start state has a next state
    assert out["rows"][3]["n"] == sum(max(len(d) - 4, 0) for d in demos)
    requests = [(d, i, np.array([i + 1])) for d, demo in enumerate(demos) for i in range(len(demo) - 1)]
    k_hat = reach_steps(np.concatenate(trainer.agent.subgoal_scorer()(requests)), trainer.cfg.sac.gamma)
    assert out["rows"][0]["k_hat_median"] == round(float(np.median(k_hat)), 2)
    share = out["next_state_out_of_reach"]
    assert share["share"] == round(float(np.mean(k_hat > 5)), 3)
    assert sum(share["per_tenth_of_demo"]) == int(np.sum(k_hat > 5))


def test_the_authors_maze_table_reads_both_protocols_and_the_curves_from_the_run_folders(run, tmp_path):
    """diagnostics/maze_authors_table.py: a row per method over the runs that reached 473k (final held-out, the
    train100 JSONs or a final row of 100 train episodes, the grid at 150k and 300k), the switch's arms at 150k
    (the 150k runs with the full-episode copy, the 473k runs' first 150k without) and at 473k, nothing from a
    run that stopped short."""
    _, folder = run
    table = _diagnostic("maze_authors_table")
    runs_dir, diag = tmp_path / "runs", tmp_path / "diag"
    diag.mkdir()

    def make(name: str, seed: int, rows: list[dict], full_episode: bool = False, train: float | None = None) -> None:
        d = runs_dir / name
        shutil.copytree(folder, d)
        cfg = json.loads((d / "config.json").read_text())
        cfg["seed"], cfg["replay"]["low_full_episode"] = seed, full_episode
        (d / "config.json").write_text(json.dumps(cfg))
        (d / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
        if train is not None:
            (diag / f"train100_{name}.json").write_text(json.dumps({"success": train}))

    for seed, (early, final, train) in enumerate([(0.2, 0.6, 0.7), (0.4, 0.8, 0.9)]):
        make(f"long-s{seed}", seed, [{"env_steps": 0, "test_success": 0.0, "train_success": 0.0},
                                     {"env_steps": 150_075, "test_success": early, "train_success": 0.5},
                                     {"env_steps": 300_000, "test_success": 0.5, "train_success": 0.6},
                                     {"env_steps": 473_000, "test_success": final, "final": True}], train=train)
    make("short-s0", 0, [{"env_steps": 0, "test_success": 0.0}, {"env_steps": 150_000, "test_success": 0.9,
                                                                  "train_success": 1.0, "final": True}], True)
    make("long-full-s0", 0, [{"env_steps": 0, "test_success": 0.2, "train_success": 0.0},
                             {"env_steps": 473_000, "test_success": 0.6, "train_success": 0.95, "train_episodes": 100,
                              "final": True}], True)
    runs = [table.load_run(p) for p in sorted(runs_dir.iterdir())]
    assert [table.final_train100(r) for r in runs] == [0.95, None, None, None]  # long-full, long-s0, long-s1, short
    main = [line for line in table.main_table(runs, diag).splitlines() if "0.95" not in line]
    assert len(main) == 3 and main[2].split(" | ")[1:5] == [
        "0.70 (0.60–0.80) ×2", "0.80 (0.70–0.90) ×2", "0.30 (0.20–0.40) ×2 / 0.50 (0.50–0.50) ×2",
        "0.50 (0.50–0.50) ×2 / 0.60 (0.60–0.60) ×2"]
    on, off = table.switch_table(runs, diag).splitlines()[2:]
    assert on.split(" | ")[1:] == ["0.90 ×1", "0.45 ×1", "1.00 ×1", "0 |"]
    assert off.split(" | ")[1:] == ["0.30 (0.20–0.40) ×2", "0.15 (0.10–0.20) ×2", "0.50 (0.50–0.50) ×2", "0, 1 |"]
    on, off = table.switch_table(runs, diag, 473_000).splitlines()[2:]
    assert on.split(" | ")[1:] == ["0.60 ×1", "0.40 ×1", "0.95 ×1", "0 |"]
    assert off.split(" | ")[1:] == ["0.70 (0.60–0.80) ×2", "0.38 (0.32–0.43) ×2", "0.80 (0.70–0.90) ×2", "0, 1 |"]
    for name, full, field in (("nomargin-s1", True, {"algo": "pear-irl-no-margin"}), ("paper-s1", False, {"preset": "paper"}),
                              ("goals-s1", True, {"norm_goals": "relabelled"})):
        make(name, 1, [{"env_steps": 473_000, "test_success": 0.1, "train_success": 0.1, "train_episodes": 100,
                        "final": True}], full)  # another algo, the paper preset, norm_goals: no arm's
        cfg = json.loads((runs_dir / name / "config.json").read_text())
        (runs_dir / name / "config.json").write_text(json.dumps({**cfg, **field}))
        runs.append(table.load_run(runs_dir / name))
    assert runs[-3].algo.startswith("pear-irl-no-margin") and runs[-2].algo.startswith("pear-irl+preset=paper")
    assert "+norm_goals=relabelled" in runs[-1].algo
    assert table.switch_table(runs, diag, 473_000).splitlines()[2:] == [on, off]
