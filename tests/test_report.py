"""`pear report` over synthetic run folders: aggregation over seeds, IQM, figures, one-line errors;
subgoal pictures from a real (tiny) run."""

import ctypes.util
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from pear.report import bootstrap_ci, find_runs, iqm, summary
from pear_cli.app import run


def make_run(root, env, algo, seed, finals):
    d = root / f"{env}-{algo}-s{seed}"
    d.mkdir(parents=True)
    (d / "config.json").write_text(json.dumps({"env": env, "algo": algo, "seed": seed}))
    rows = [{"env_steps": 100 * (i + 1), "test_success": v, "nonstationarity": 1 - v} for i, v in enumerate(finals)]
    rows.append(dict(rows[-1], final=True))
    (d / "metrics.jsonl").write_text("\n".join(json.dumps(r) for r in rows) + "\n")


def test_iqm_and_bootstrap():
    assert iqm(np.array([0.0, 1.0, 2.0, 3.0])) == pytest.approx(1.5)
    assert iqm(np.array([0.0, 0.5, 0.5, 0.5, 100.0, 0.5, 0.5, 0.5])) == pytest.approx(0.5)
    lo, hi = bootstrap_ci(np.array([0.2, 0.4, 0.6, 0.8]))
    assert 0.2 <= lo <= hi <= 0.8


def test_summary_over_seeds_and_report_files(tmp_path, capsys):
    for seed, final in enumerate([0.6, 0.8, 1.0]):
        make_run(tmp_path / "runs", "pick", "pear-irl", seed, [0.0, 0.3, final])
    make_run(tmp_path / "runs", "pick", "pear-bc", 0, [0.0, 0.1, 0.2])
    rows = {r["algo"]: r for r in summary(find_runs([tmp_path / "runs"]))}
    irl = rows["pear-irl"]
    assert irl["n"] == 3 and irl["mean"] == pytest.approx(0.8) and (irl["min"], irl["max"]) == (0.6, 1.0)
    out = tmp_path / "report"
    assert run(["report", str(tmp_path / "runs"), "--out", str(out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["runs"] == 4
    for name in ("test_success_pick.png", "nonstationarity_pick.png", "summary.json", "summary.md"):
        assert (out / name).stat().st_size > 0
    assert "pear-irl" in (out / "summary.md").read_text()


def test_report_errors(tmp_path, capsys):
    assert run(["report", str(tmp_path / "missing")]) == 2
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "config.json").write_text("{}")
    (tmp_path / "bad" / "metrics.jsonl").write_text("{not json\n")
    assert run(["report", str(tmp_path / "bad")]) == 3
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 2 and all(line.startswith("error: ") for line in lines)


@pytest.mark.skipif(ctypes.util.find_library("OSMesa") is None and "DISPLAY" not in os.environ,
                    reason="no OpenGL backend: install libosmesa6 (MUJOCO_GL=osmesa) to render on CPU")
def test_subgoal_picture_from_a_real_checkpoint(tmp_path):
    demos, run_dir, out = tmp_path / "pick.h5", tmp_path / "runs" / "r", tmp_path / "report"
    py = [sys.executable, "-m", "pear_cli"]
    env = dict(os.environ, MUJOCO_GL="osmesa", PYOPENGL_PLATFORM="osmesa")
    subprocess.run(py + ["collect", "--env", "pick", "-n", "3", "--out", str(demos)], check=True, capture_output=True)
    subprocess.run(py + ["train", "--algo", "pear-bc", "--env", "pick", "--steps", "200", "--demos", str(demos),
                         "--out", str(run_dir), "--set", "eval_every=100", "--set", "eval_episodes=2",
                         "--set", "eval_train_episodes=1", "--set", "final_eval_episodes=2"],
                   check=True, capture_output=True)
    proc = subprocess.run(py + ["report", str(run_dir), "--out", str(out), "--subgoals", "--json"], check=True,
                          capture_output=True, text=True, env=env)
    (pic,) = json.loads(proc.stdout)["subgoal_pictures"]
    assert len(pic["subgoals"]) == 7 and all(len(s) == 3 for s in pic["subgoals"])  # 49 steps / c = 7
    import matplotlib.image

    img = matplotlib.image.imread(pic["picture"])
    assert img.shape[:2] == (480, 640) and np.std(img[..., :3]) > 0.02
