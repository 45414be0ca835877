"""The demo file layer: round trip, validation of every kind of damage, crash leftovers, resume."""

import json

import h5py
import numpy as np
import pytest

from pear.data.hdf5 import OBS_KEYS, DemoWriter, iter_demos, read_demos, validate
from pear.errors import DataError, UsageError
from pear_cli.app import run

ENV_ARGS = {"env_name": "toy", "env_id": "pear/Toy-v0", "env_kwargs": {}}


def write_file(path, episodes):
    with DemoWriter(path, ENV_ARGS) as w:
        for ep in episodes:
            w.append(ep)
        w.mark_complete()


def test_round_trip_preserves_arrays_and_attributes(tmp_path, make_episode):
    eps = [make_episode(n=3 + i, seed=i, split=("train", "valid", "test")[i % 3]) for i in range(5)]
    path = tmp_path / "d.h5"
    write_file(path, eps)
    back = read_demos(path)
    assert len(back) == 5
    for a, b in zip(eps, back):
        for k in OBS_KEYS:
            np.testing.assert_array_equal(a.obs[k], b.obs[k])
            np.testing.assert_array_equal(a.next_obs[k], b.next_obs[k])
        np.testing.assert_array_equal(a.actions, b.actions)
        np.testing.assert_array_equal(a.states, b.states)
        assert (a.split, a.config_index, a.seed, a.success) == (b.split, b.config_index, b.seed, b.success)
        assert b.env_id == "pear/Toy-v0"
    assert [e.split for e in read_demos(path, split="valid")] == ["valid", "valid"]
    report = validate(path)
    assert report.ok and report.info.episodes == 5 and report.info.steps == sum(len(e) for e in eps)
    assert report.info.splits == {"train": 2, "valid": 2, "test": 1}
    with h5py.File(path) as f:  # robomimic layout
        assert f["data"].attrs["total"] == report.info.steps
        assert json.loads(f["data"].attrs["env_args"])["env_id"] == "pear/Toy-v0"
        assert f["data/demo_0"].attrs["num_samples"] == 3
        assert sorted(x.decode() for x in f["mask/train"][()]) == ["demo_0", "demo_3"]


def test_existing_file_needs_resume_or_overwrite(tmp_path, make_episode):
    path = tmp_path / "d.h5"
    write_file(path, [make_episode()])
    with pytest.raises(UsageError):
        DemoWriter(path, ENV_ARGS)
    with pytest.raises(UsageError, match="cannot resume"):
        DemoWriter(path, ENV_ARGS | {"env_id": "other"}, resume=True)


def test_uncommitted_group_is_ignored_then_removed_on_resume(tmp_path, make_episode):
    path = tmp_path / "d.h5"
    write_file(path, [make_episode(seed=0), make_episode(seed=1)])
    with h5py.File(path, "a") as f:  # what a kill -9 in the middle of a write leaves
        g = f["data"].create_group("demo_2")
        g.create_dataset("actions", data=np.zeros((2, 2)))
    report = validate(path)
    assert report.ok and report.info.episodes == 2 and report.info.uncommitted == 1
    assert len(list(iter_demos(path))) == 2
    with DemoWriter(path, ENV_ARGS, resume=True) as w:
        w.append(make_episode(seed=2))
    back = read_demos(path)
    assert [e.seed for e in back] == [0, 1, 2]
    assert validate(path).info.uncommitted == 0


def _damage(path, how):
    with h5py.File(path, "a") as f:
        g = f["data/demo_1"]
        if how == "nan":
            g["obs/observation"][2, 1] = np.nan
        elif how == "inf_action":
            g["actions"][0, 0] = np.inf
        elif how == "shape":
            del g["actions"]
            g.create_dataset("actions", data=np.zeros((g.attrs["num_samples"] + 1, 2), dtype=np.float32))
        elif how == "total":
            f["data"].attrs["total"] = 999
        elif how == "mask":
            del f["mask/train"]
            f["mask"].create_dataset("train", data=np.array([b"demo_0"]), maxshape=(None,))
        elif how == "gap":
            g["next_obs/observation"][0, 0] += 1.0


@pytest.mark.parametrize("how", ["nan", "inf_action", "shape", "total", "mask", "gap"])
def test_validate_rejects_damage(tmp_path, make_episode, how, capsys):
    path = tmp_path / "d.h5"
    write_file(path, [make_episode(n=5, seed=i) for i in range(3)])
    _damage(path, how)
    assert not validate(path).ok
    with pytest.raises(DataError):
        read_demos(path)
    assert run(["dataset", "validate", str(path)]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")


def test_truncated_and_foreign_files(tmp_path, make_episode, capsys):
    path = tmp_path / "d.h5"
    write_file(path, [make_episode(n=50, seed=i) for i in range(5)])
    data = path.read_bytes()
    (tmp_path / "trunc.h5").write_bytes(data[: len(data) // 2])
    (tmp_path / "junk.h5").write_bytes(b"not hdf5 at all" * 10)
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f.create_dataset("x", data=[1, 2])
    for name in ("trunc.h5", "junk.h5", "other.h5"):
        assert run(["dataset", "validate", str(tmp_path / name)]) == 3, name
        assert run(["dataset", "info", str(tmp_path / name)]) == 3, name
    assert run(["dataset", "info", str(tmp_path / "missing.h5")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 7 and all(line.startswith("error: ") for line in lines)


def test_info_json(tmp_path, make_episode, capsys):
    path = tmp_path / "d.h5"
    write_file(path, [make_episode(n=4, seed=i, success=i != 1) for i in range(3)])
    assert run(["dataset", "info", str(path), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["episodes"] == 3 and d["steps"] == 12 and d["successful"] == 2 and d["complete"]
    assert d["demo_success_rate"] == pytest.approx(2 / 3)
