"""Every run folder committed under results/ still loads: its config (flat, from older code, or nested)
and its metrics, as `pear report` and `pear eval` read them."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pear.learn.config import TrainConfig
from pear.workflows.report_runs import find_runs, load_run

RESULTS = Path(__file__).resolve().parent.parent / "results"
RUNS = sorted(p.parent for p in RESULTS.rglob("metrics.jsonl"))


@pytest.mark.skipif(not RUNS, reason="no run folders under results/")
def test_every_committed_run_folder_loads():
    for run in RUNS:
        cfg = TrainConfig.from_dict(json.loads((run / "config.json").read_text()))
        assert cfg.algo and cfg.env, run
        loaded = load_run(run)
        assert loaded.algo.split("+")[0] == cfg.algo and loaded.rows, run
    assert len(find_runs([RESULTS])) == len(RUNS)


@pytest.mark.skipif(not RUNS, reason="no run folders under results/")
def test_a_run_on_noisy_demos_keeps_their_record():
    """Without demos.json a report would pool a run on sub-optimal demos with the preset's seeds."""
    for run in RUNS:
        if "_noisy" in str(json.loads((run / "config.json").read_text()).get("demos")):
            assert "+noisy_share=" in load_run(run).algo, run
