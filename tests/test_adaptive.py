"""The relabeler in training: its statistics in every metrics row, a threshold in steps that fires on a
critic made for the test, the three modes' switches, `pear relabel --set`, and the threshold's ranges."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pear.errors import UsageError
from pear.learn.presets import resolve
from pear.learn.relabel import Segments, reach_threshold
from pear.learn.run_folder import DEMO0_FILE
from pear.learn.trainer import Trainer
from pear_cli.app import run as cli

from pointmass import ENV, write_demos
from smoke import smoke

# the adaptive relabeler (the cpu preset's PEAR cuts each demo into one segment)
SMALL = smoke(eval_episodes=2, final_eval_episodes=2, repopulate_every=100, updates_per_episode=2,
              eval_async=False, relabel="adaptive")
STAT_KEYS = {"env_steps", "demos", "subgoals_mean", "subgoals_min", "subgoals_max", "segment_mean", "ended_threshold",
             "ended_cap", "ended_end", "demo0_subgoals"}


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    return write_demos(tmp_path_factory.mktemp("demos") / "pm.h5", 10)


def _trainer(demos: Path, out: Path, **over) -> Trainer:
    return Trainer(resolve("pear-bc", ENV, "cpu", {**SMALL, "demos": str(demos), **over}), out)


def test_every_repopulation_is_in_the_metrics(demos, tmp_path):
    trainer = _trainer(demos, tmp_path / "r", relabel_reach=3, relabel_window=-1, steps=240, eval_every=120)
    rows = trainer.run()
    entries = [e for r in rows for e in r.get("relabel", [])]
    # p = 100 env steps of 30-step episodes: at 0, at the first episode end at or after 100 (120), then 100
    # later (240, the last step: re-populated before the loop ends)
    assert [e["env_steps"] for e in entries] == [0, 120, 240]
    assert [[e["env_steps"] for e in r.get("relabel", [])] for r in rows] == [[0], [120], [240]]
    assert all(set(e) == STAT_KEYS for e in entries) and entries[0] in rows[0]["relabel"]
    lengths = [len(d) for d in trainer.agent.demos]
    for e in entries:
        assert e["demos"] == len(lengths) and e["subgoals_min"] <= e["subgoals_mean"] <= e["subgoals_max"]
        assert e["ended_threshold"] + e["ended_cap"] + e["ended_end"] == pytest.approx(1.0, abs=1e-3)
        assert e["ended_cap"] == 0.0  # no cap
        assert e["demo0_subgoals"][-1] == lengths[0] - 1
    # the last re-population came after the last update: the agent's own cut now is the same
    cut = trainer.agent.segments()
    assert entries[-1] == {"env_steps": 240, **cut.stats(), "demo0_subgoals": cut.subgoals[0]}
    demo0 = json.loads((tmp_path / "r" / DEMO0_FILE).read_text())
    assert len(demo0["achieved_goal"]) == lengths[0]


def test_a_threshold_in_steps_fires_on_a_critic_that_knows_the_steps(demos, tmp_path):
    """A made critic whose value of a candidate d steps ahead is exactly the discounted -1s of d steps:
    relabel_reach=k cuts every demo every k steps, each segment ended by the threshold (the last by the end)."""
    for k in (2, 5):
        trainer = _trainer(demos, tmp_path / f"k{k}", relabel_reach=k, relabel_window=-1)
        agent = trainer.agent
        gamma = trainer.cfg.sac.gamma
        agent.subgoal_scorer = lambda: (lambda reqs: [reach_threshold(c - init, gamma) for _, init, c in reqs])
        cut = agent.segments()
        for subs, ends, d in zip(cut.subgoals, cut.ends, agent.demos):
            n = len(d) - 1
            assert subs == [*range(k, n, k), n] if n % k else list(range(k, n + 1, k))
            assert set(ends[:-1]) == {"threshold"} and ends[-1] in ("threshold", "end")
        # a cap above k never binds; a cap below it does, and is counted
        agent.cfg.relabel.cap = k - 1
        if k - 1 >= 1:
            assert set(e for ends in agent.segments().ends for e in ends[:-1]) == {"cap"}


@pytest.mark.parametrize("mode,ends", [("single", {"end"}), ("fixed", {"cap", "end"})])
def test_single_and_fixed_modes_build_once(demos, tmp_path, mode, ends):
    rows = _trainer(demos, tmp_path / mode, relabel=mode, **({"window": 4} if mode == "fixed" else {})).run()
    entries = [e for r in rows for e in r.get("relabel", [])]
    assert len(entries) == 1 and entries[0]["env_steps"] == 0
    if mode == "single":
        assert entries[0]["subgoals_mean"] == entries[0]["subgoals_max"] == 1 and entries[0]["ended_end"] == 1.0
    else:
        assert entries[0]["ended_cap"] > 0 and entries[0]["segment_mean"] <= 4


def test_the_modes_resolve_and_the_thresholds_are_range_checked():
    # the cpu preset cuts PEAR's demos into one segment each, the paper preset adaptively; the baselines keep
    # their own rule under both
    for algo in ("pear-irl", "pear-bc", "pear-irl-no-margin", "pear-bc-no-margin"):
        assert resolve(algo, "pick", "cpu").relabel.mode == "single"
        assert resolve(algo, "pick", "paper").relabel.mode == "adaptive"
    assert [resolve(a, "maze", "cpu").relabel.mode for a in ("pear-rpl", "rpl", "hier")] == ["fixed", "fixed", "none"]
    adaptive = {"relabel": "adaptive"}
    assert resolve("pear-irl", "pick", "cpu", {**adaptive, "relabel_reach": 7}).relabel.reach == 7
    # a field the resolved mode ignores, set by hand, is refused with the switch that would read it
    for key, value, mode in (("relabel_reach", 7, "adaptive"), ("q_thresh", 5, "adaptive"), ("window", 3, "fixed")):
        with pytest.raises(UsageError, match=f"^{key} applies to relabel={mode} only; this config cuts "
                                             rf"relabel=single \(add --set relabel={mode}\)$"):
            resolve("pear-irl", "pick", "cpu", {key: value})
    with pytest.raises(UsageError, match="relabel_window applies to relabel=adaptive only"):
        resolve("rpl", "pick", "cpu", {"relabel_window": -1})
    assert resolve("rpl", "pick", "cpu", {"window": 3}).relabel.window == 3
    for bad in ({**adaptive, "q_thresh": 101}, {**adaptive, "q_thresh": -1},
                {**adaptive, "relabel_normalize": False, "q_thresh": 1},
                {**adaptive, "relabel_normalize": False, "q_thresh": -51}, {"relabel_reach": -1},
                {"relabel": "adaptve"}, {"relabel_window": -2}):
        with pytest.raises(UsageError, match="bad value"):
            resolve("pear-irl", "pick", "cpu", bad)
    # a raw threshold at gamma 0.98 lies in [-50, 0]; the window-cap and the reach fields are not thresholds
    raw = {**adaptive, "relabel_normalize": False, "q_thresh": -50}
    assert resolve("pear-irl", "pick", "cpu", raw).relabel.q_thresh == -50


def test_relabel_prints_the_statistics_and_takes_relabel_settings(demos, tmp_path, capsys):
    run = tmp_path / "run"
    _trainer(demos, run, steps=60, eval_every=60).run()
    capsys.readouterr()
    argv = ["relabel", "--run", str(run), "--demos", str(demos), "--device", "cpu", "--json"]
    assert cli([*argv, "--out", str(tmp_path / "a.h5"), "--set", "relabel=single"]) == 0
    single = json.loads(capsys.readouterr().out)
    assert (single["subgoals_mean"], single["ended_end"], single["relabel"]) == (1.0, 1.0, "single")
    assert cli([*argv, "--out", str(tmp_path / "b.h5"), "--set", "relabel_reach=2", "--set", "relabel_window=-1"]) == 0
    reach = json.loads(capsys.readouterr().out)
    assert reach["reach"] == 2 and reach["threshold"] == pytest.approx(reach_threshold(2, 0.98))
    assert set(STAT_KEYS) - {"env_steps", "demo0_subgoals"} <= set(reach)
    assert cli([*argv, "--out", str(tmp_path / "c.h5"), "--set", "psi=1"]) == 2
    assert "relabel fields only" in capsys.readouterr().err
    assert cli([*argv, "--out", str(tmp_path / "d.h5"), "--set", "relabel=single", "--set", "relabel_reach=2"]) == 2
    assert "relabel_reach applies to relabel=adaptive only" in capsys.readouterr().err


def test_segments_add_and_compare():
    a, b = Segments([[2]], [["end"]]), Segments([[1, 3]], [["threshold", "end"]])
    st = (a + b).stats()  # segments 2 | 1, 2
    assert (a + b).subgoals == [[2], [1, 3]] and st["segment_mean"] == pytest.approx(5 / 3, abs=1e-4)
    assert (st["subgoals_mean"], st["ended_threshold"], st["ended_end"]) == (1.5, pytest.approx(1 / 3, abs=1e-4),
                                                                           pytest.approx(2 / 3, abs=1e-4))


def test_the_report_draws_the_statistics_and_refuses_bad_ones(demos, tmp_path, capsys):
    from pear.workflows.report import build_report
    from pear.workflows.report_runs import load_run

    runs = tmp_path / "runs"
    trainer = _trainer(demos, runs / "r", relabel_reach=3, relabel_window=-1, steps=240, eval_every=120)
    rows = trainer.run()
    entries = [e for r in rows for e in r.get("relabel", [])]
    steps, means = load_run(runs / "r").series("relabel/subgoals_mean")
    assert steps.tolist() == [0, 120, 240] and means.tolist() == [e["subgoals_mean"] for e in entries]
    built = build_report([runs], tmp_path / "rep")
    assert built["summary"][0]["subgoals_per_demo"] == pytest.approx(entries[-1]["subgoals_mean"])
    assert f"{entries[-1]['subgoals_mean']:.1f} subgoals/demo" in (tmp_path / "rep" / "table_grid.md").read_text()
    relabel = (tmp_path / "rep" / "table_relabel.md").read_text().splitlines()
    first = entries[0]
    assert len(relabel) == 3 and relabel[2].startswith(f"| {ENV} | PEAR-BC · adaptive (reach 3) · ") and (
        f" | 0 | 0: {first['subgoals_mean']:.1f} ({first['subgoals_min']}–{first['subgoals_max']}), "
        f"{first['segment_mean']:.0f} steps, {100 * first['ended_threshold']:.0f}% |") in relabel[2]
    names = [Path(f).name for f in built["figures"]]
    assert f"relabel_subgoals_mean_{ENV}.png" in names
    assert any(n.startswith(f"demo_segments_{ENV}_") for n in names)
    # a statistic that is no number is bad data (exit 3) with one line
    met = runs / "r" / "metrics.jsonl"
    bad = [json.loads(line) for line in met.read_text().splitlines()]
    bad[1]["relabel"][0]["subgoals_mean"] = None
    met.write_text("\n".join(json.dumps(r) for r in bad) + "\n")
    capsys.readouterr()
    assert cli(["report", str(runs), "--out", str(tmp_path / "rep2")]) == 3
    err = capsys.readouterr().err.strip()
    assert "row 2: relabel entry subgoals_mean is None" in err and len(err.splitlines()) == 1


def test_the_relabel_benchmark_times_the_adaptive_relabeler_whatever_the_presets_cut(demos):
    """`pear bench relabel` measures the adaptive relabeler even where the preset cuts one segment per demo;
    its three implementations cut alike."""
    from pear.workflows.benchmarks import bench_relabel

    out = bench_relabel(ENV, str(demos), n_demos=4, repeats=1, sets={"hidden": (16, 16), "relabel_window": -1})
    assert out["demos"] == 4 and out["same_subgoals_lockstep"] == out["same_subgoals_per_demo"] == 1.0
    assert out["seconds_lockstep"] > 0 and out["ratio"] > 0
