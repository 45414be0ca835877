"""Minari export through Minari's own create_dataset_from_buffers, loaded back with minari.load_dataset.

Skipped with a reason where Minari is not installed (pip install 'pear-hrl[minari]'), unless
PEAR_REQUIRE_EXTRAS=1 (CI), where a missing Minari is a failure.
"""

import importlib.util
import json
import os

import numpy as np
import pytest

from pear.workflows.collect import collect
from pear.data.hdf5 import OBS_KEYS, read_demos
from pear_cli.app import run

if importlib.util.find_spec("minari") is None:
    if os.environ.get("PEAR_REQUIRE_EXTRAS") == "1":
        raise ImportError("minari is required (PEAR_REQUIRE_EXTRAS=1): pip install 'pear-hrl[minari]'")
    pytest.skip("Minari not installed (pip install 'pear-hrl[minari]')", allow_module_level=True)

import minari  # noqa: E402


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    path = tmp_path_factory.mktemp("minari") / "pick.h5"
    assert collect("pick", 3, path, seed=2).kept == 3
    return path


def test_export_loads_with_minari_and_keeps_every_step(demos, tmp_path, monkeypatch, capsys):
    root = tmp_path / "datasets"
    assert run(["dataset", "convert", str(demos), "--to", "minari", "--out", str(root), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["dataset_id"] == "pear/pick/expert-v0" and summary["episodes"] == 3
    assert not list(tmp_path.glob(".*.partial")), "temporary root left behind"
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    ds = minari.load_dataset("pear/pick/expert-v0")
    orig = read_demos(demos)
    assert ds.total_episodes == 3 and ds.total_steps == sum(len(e) for e in orig)
    for ep, d in zip(ds.iterate_episodes(), orig):
        for k in OBS_KEYS:  # N+1 observations: the obs rows and the final next_obs row
            assert ep.observations[k].shape[0] == len(d) + 1
            np.testing.assert_array_equal(ep.observations[k], d.state_sequence(k))
        np.testing.assert_array_equal(ep.actions, d.actions)
        np.testing.assert_array_equal(ep.rewards, d.rewards)
        assert not ep.terminations.any() and ep.truncations[-1] and not ep.truncations[:-1].any()
        np.testing.assert_array_equal(ep.infos["is_success"][1:], d.successes.astype(bool))
        assert bool(ep.infos["is_success"][-1]) == d.success
    env = ds.recover_environment()
    assert env.spec.id == "pear/Pick-v0"
    env.close()


def test_existing_dataset_needs_overwrite(demos, tmp_path, capsys, monkeypatch):
    root = tmp_path / "datasets"
    args = ["dataset", "convert", str(demos), "--to", "minari", "--out", str(root), "--id", "pear/pick/x-v1"]
    assert run(args) == 0
    assert run(args) == 2
    assert "exists" in capsys.readouterr().err
    assert run(args + ["--overwrite"]) == 0
    shown = sorted(p.name for p in (root / "pear" / "pick").iterdir() if not p.name.startswith("."))
    assert shown == ["namespace_metadata.json", "x-v1"]  # beside them only the hidden lock file of x-v1
    assert [p.name for p in (root / "pear" / "pick").iterdir() if p.name.startswith(".")] == [".x-v1.lock"]
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    import minari
    assert "pear/pick/x-v1" in minari.list_local_datasets()
