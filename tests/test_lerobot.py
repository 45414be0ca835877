"""LeRobot v3.0 export and import against the real LeRobot writer and loader (in LeRobot's own venv).

Skipped with a reason where LeRobot is not installed (scripts/install_lerobot.sh), unless
PEAR_REQUIRE_EXTRAS=1 (CI), where a missing LeRobot is a failure.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import pear.envs
from pear.data.hdf5 import OBS_KEYS, DemoWriter, read_demos, read_env_args, validate
from pear.errors import UsageError
from pear.data.lerobot import FEATURES, lerobot_python

try:
    LEROBOT_PY = lerobot_python()
except UsageError as exc:
    if os.environ.get("PEAR_REQUIRE_EXTRAS") == "1":
        raise
    pytest.skip(f"LeRobot not installed ({exc})", allow_module_level=True)

OFFLINE = {**os.environ, "HF_HUB_OFFLINE": "1", "OMP_NUM_THREADS": "1"}


def pear_cmd(*args, **kw):
    return subprocess.run([sys.executable, "-m", "pear_cli", *args], capture_output=True, text=True, env=OFFLINE, **kw)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """`pear collect --format hdf5,lerobot`: the HDF5 file and the LeRobot folder beside it."""
    root = tmp_path_factory.mktemp("lerobot")
    h5 = root / "pick_demos.h5"
    stale = root / ".pick_demos_lerobot.dead.partial"  # left by a kill -9 of an earlier export
    stale.mkdir()
    (stale / "owner.pid").write_text("999999999")
    proc = pear_cmd("collect", "--env", "pick", "--episodes", "3", "--seed", "1", "--out", str(h5),
                    "--format", "hdf5,lerobot")
    assert proc.returncode == 0, proc.stderr
    assert not stale.exists(), "stale temporary folder of a killed export was not removed"
    return h5, root / "pick_demos_lerobot"


def test_lerobot_loader_opens_the_export_offline(exported):
    h5, folder = exported
    for rel in ("meta/info.json", "meta/stats.json", "meta/tasks.parquet", "meta/episodes/chunk-000/file-000.parquet",
                "data/chunk-000/file-000.parquet", "meta/pear.json"):
        assert (folder / rel).exists(), rel
    assert not list(folder.parent.glob(".*.partial")), "temporary folder left behind"
    info = json.loads((folder / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0"
    probe = """
import json, sys
from lerobot.datasets.lerobot_dataset import LeRobotDataset
ds = LeRobotDataset("pear/pick", root=sys.argv[1])
item = ds[0]
print(json.dumps({"episodes": ds.num_episodes, "frames": ds.num_frames, "fps": ds.fps,
                  "features": sorted(ds.features), "tasks": list(ds.meta.tasks.index), "task0": item["task"],
                  "shapes": {k: list(v.shape) for k, v in item.items() if hasattr(v, "shape")},
                  "dtype": str(item["observation.state"].dtype)}))
"""
    proc = subprocess.run([LEROBOT_PY, "-c", probe, str(folder)], capture_output=True, text=True, env=OFFLINE)
    assert proc.returncode == 0, proc.stderr[-3000:]
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    demos = read_demos(h5)
    env = pear.envs.make("pick")
    assert got["episodes"] == len(demos) == 3
    assert got["frames"] == sum(len(d) for d in demos)
    assert got["fps"] == round(1 / env.dt) == 25
    assert set(FEATURES) <= set(got["features"])
    assert got["tasks"] == [env.task] and got["task0"] == env.task
    assert got["shapes"]["observation.state"] == [demos[0].obs["observation"].shape[1]]
    assert got["shapes"]["observation.goal"] == [3] and got["shapes"]["action"] == [4]
    assert got["dtype"] == "torch.float32"  # what policies get, although the columns keep float64


def test_round_trip_hdf5_lerobot_hdf5_is_exact(exported, tmp_path):
    h5, folder = exported
    back = tmp_path / "back.h5"
    proc = pear_cmd("dataset", "convert", str(folder), "--to", "hdf5", "--out", str(back), "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["episodes"] == 3
    assert validate(back).ok and validate(back).info.complete
    assert read_env_args(back) == read_env_args(h5)
    orig, got = read_demos(h5), read_demos(back)
    assert [len(e) for e in got] == [len(e) for e in orig]  # episode boundaries
    for a, b in zip(orig, got):
        for k in OBS_KEYS:
            np.testing.assert_array_equal(a.obs[k], b.obs[k])
            np.testing.assert_array_equal(a.next_obs[k], b.next_obs[k])
        for name in ("actions", "rewards", "dones", "successes", "states"):
            x, y = getattr(a, name), getattr(b, name)
            assert x.dtype == y.dtype, name
            np.testing.assert_array_equal(x, y, err_msg=name)
        assert (a.success, a.split, a.config_index, a.seed) == (b.success, b.split, b.config_index, b.seed)


def test_kill_during_convert_leaves_nothing_at_the_target(exported, tmp_path):
    h5, _ = exported
    big = tmp_path / "big.h5"
    demos = read_demos(h5)
    with DemoWriter(big, read_env_args(h5)) as w:  # enough episodes that the export takes seconds
        for i in range(150):
            w.append(demos[i % len(demos)])
        w.mark_complete()
    target = tmp_path / "big_lerobot"
    proc = subprocess.Popen([sys.executable, "-m", "pear_cli", "dataset", "convert", str(big), "--to", "lerobot",
                             "--out", str(target)], env=OFFLINE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    worker_pid = None
    while time.time() < deadline and worker_pid is None:  # wait until episodes are being written
        for tmp in tmp_path.glob(f".big_lerobot.{proc.pid}.tmp"):
            if (tmp / "meta" / "info.json").exists():
                worker_pid = next(iter(_children(proc.pid)), None)
        time.sleep(0.02)
    assert worker_pid is not None, "the export never started"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    while time.time() < deadline:  # the orphaned worker notices and stops without publishing
        try:
            os.kill(worker_pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    assert not target.exists()
    assert not list(tmp_path.glob(".big_lerobot.*.tmp")), "the worker left its temporary folder"


def _children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (Linux /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def test_convert_errors_are_one_line(exported, tmp_path):
    h5, folder = exported
    proc = pear_cmd("dataset", "convert", str(h5), "--to", "lerobot", "--out", str(folder))
    assert proc.returncode == 2 and "exists" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    proc = pear_cmd("dataset", "convert", str(h5), "--to", "hdf5")
    assert proc.returncode == 2 and "LeRobot dataset folder" in proc.stderr
    proc = pear_cmd("dataset", "convert", str(tmp_path), "--to", "hdf5", "--out", str(tmp_path / "x.h5"))
    assert proc.returncode == 2 and "not a LeRobot dataset" in proc.stderr
    env = {**OFFLINE, "PEAR_LEROBOT_PYTHON": str(tmp_path / "missing" / "python")}
    proc = subprocess.run([sys.executable, "-m", "pear_cli", "dataset", "convert", str(h5), "--to", "lerobot",
                           "--out", str(tmp_path / "new")], capture_output=True, text=True, env=env)
    assert proc.returncode == 2 and "PEAR_LEROBOT_PYTHON" in proc.stderr
    assert not (tmp_path / "new").exists()
