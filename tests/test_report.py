"""`pear report` over synthetic run folders: aggregation over seeds, IQM, figures, one-line errors."""

import json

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
