"""The output rule (pear/outputs.py) and the failures the operating system causes, command by command:
existing outputs, outputs that are inputs, two writers at once, a read-only folder, a full disk, a path of
the wrong kind, leftovers of killed writers; and the one-line errors of bad values and damaged run files.

A read-only folder is a read-only tmpfs where the tests run as root (chmod does not stop root) and can
mount one, a folder without write permission otherwise; a full disk is a tiny tmpfs (root only; skipped
elsewhere)."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from pear.errors import Busy, SystemRefused, UsageError
from pear.outputs import OutputLock, atomic_output, check_output, lock_path, remove_stale, temp_path
from pear_cli.app import run

from pointmass import ENV, write_demos
from smoke import TINY, as_sets

SMALL = TINY
SETS = as_sets(SMALL)
ROOT = os.geteuid() == 0
TESTS = str(Path(__file__).parent)


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def one_error(capsys, code_seen: int, code: int, *needles: str) -> str:
    """The command's exit code is ``code`` and stderr is one `error:` line containing each needle."""
    err = capsys.readouterr().err.strip().splitlines()
    assert code_seen == code, err
    assert len(err) == 1 and err[0].startswith("error: "), err
    for needle in needles:
        assert needle in err[0], err[0]
    return err[0]


def leftovers(folder: Path) -> list[str]:
    """Temporaries in a folder tree (a lock file is no leftover: it stays, empty, by design)."""
    return sorted(str(p.relative_to(folder)) for p in folder.rglob(".*") if not p.name.endswith(".lock"))


def _mount(where: Path, options: str) -> Path | None:
    where.mkdir(parents=True, exist_ok=True)
    if not ROOT or shutil.which("mount") is None:
        return None
    ok = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(where)], capture_output=True)
    return where if ok.returncode == 0 else None


@pytest.fixture
def read_only(tmp_path):
    """A folder nothing may be written into (a read-only file system as root)."""
    where = tmp_path / "ro"
    if ROOT:
        if _mount(where, "ro,size=1m") is None:
            pytest.skip("running as root (chmod does not stop writes) and no read-only tmpfs can be mounted")
        yield where
        subprocess.run(["umount", str(where)], capture_output=True)
    else:
        where.mkdir()
        where.chmod(0o555)
        yield where
        where.chmod(0o755)


@pytest.fixture
def full_disk(tmp_path):
    """A file system with 256 KiB: a demo file, a checkpoint, a report do not fit."""
    where = _mount(tmp_path / "full", "size=256k")
    if where is None:
        pytest.skip("a full disk needs a tmpfs mount (root)")
    yield where
    subprocess.run(["umount", str(where)], capture_output=True)


@pytest.fixture(scope="module")
def pm(tmp_path_factory):
    """A point-mass demo file and a tiny trained run on it."""
    root = tmp_path_factory.mktemp("pm")
    demos = write_demos(root / "pm.h5", 8)
    run_dir = root / "run"
    assert run(["train", "--algo", "pear-bc", "--env", ENV, "--demos", str(demos), "--out", str(run_dir), "--json",
                *SETS]) == 0
    return demos, run_dir


@pytest.fixture(scope="module")
def pick(tmp_path_factory):
    path = tmp_path_factory.mktemp("pick") / "pick.h5"
    assert run(["collect", "--env", "pick", "--episodes", "2", "--out", str(path), "--json"]) == 0
    return path


# ---------------------------------------------------------------------------------------- the rule itself
def test_check_output_refuses_existing_outputs_inputs_and_wrong_kinds(tmp_path):
    f, d = tmp_path / "f.txt", tmp_path / "d"
    f.write_text("x")
    d.mkdir()
    (d / "in.h5").write_text("input")
    with pytest.raises(UsageError, match="exists; pass --overwrite"):
        check_output(f)
    check_output(f, overwrite=True)
    with pytest.raises(UsageError, match="is an input"):
        check_output(tmp_path / "." / "f.txt", overwrite=True, inputs=[f])
    with pytest.raises(UsageError, match="holds an input"):
        check_output(d, overwrite=True, inputs=[d / "in.h5"], kind="dir")
    with pytest.raises(SystemRefused, match="is a folder"):
        check_output(d, overwrite=True)
    with pytest.raises(SystemRefused, match="is a file"):
        check_output(f, overwrite=True, kind="dir")
    with pytest.raises(SystemRefused, match="is a file, not a folder"):
        check_output(f / "below.txt")


def test_atomic_output_renames_when_done_and_removes_its_temporary_on_failure(tmp_path):
    out = tmp_path / "o.txt"
    with pytest.raises(ZeroDivisionError):
        with atomic_output(out) as tmp:
            tmp.write_text("half")
            1 / 0
    assert not out.exists() and leftovers(tmp_path) == []
    with atomic_output(out) as tmp:
        assert tmp.name.startswith(".o.txt.") and str(os.getpid()) in tmp.name
        tmp.write_text("whole")
    assert out.read_text() == "whole" and leftovers(tmp_path) == []
    folder = tmp_path / "folder"
    for text in ("old", "new"):
        with atomic_output(folder, kind="dir", overwrite=True) as tmp:
            tmp.mkdir()
            (tmp / "a.txt").write_text(text)
    assert (folder / "a.txt").read_text() == "new" and leftovers(tmp_path) == []


def test_a_second_writer_gets_busy_and_a_dead_writers_temporaries_go(tmp_path):
    out = tmp_path / "o.h5"
    with OutputLock(out):
        with pytest.raises(Busy, match="another pear process is writing"):
            with atomic_output(out):
                pass
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    pid = int(dead.stdout)
    stale_file, stale_dir = tmp_path / f".o.h5.{pid}.tmp", tmp_path / ".o.h5.x7f3k.partial"
    stale_file.write_text("left by a kill -9")
    stale_dir.mkdir()
    live = temp_path(out, ".other")  # this process's own: not stale
    live.write_text("mine")
    assert sorted(p.name for p in remove_stale(out)) == sorted([stale_file.name, stale_dir.name])
    assert live.exists() and lock_path(out).name == ".o.h5.lock"


# ------------------------------------------------------------------------------------- clobbered outputs
def test_relabel_never_writes_over_its_inputs_and_needs_overwrite(pm, tmp_path, capsys):
    demos, run_dir = pm
    before = {p: sha(p) for p in [demos, *run_dir.rglob("*.pt"), run_dir / "config.json"]}
    for out in (demos, run_dir / "checkpoint.pt", run_dir / "config.json"):
        for extra in ([], ["--overwrite"]):
            code = run(["relabel", "--run", str(run_dir), "--demos", str(demos), "--out", str(out), *extra])
            one_error(capsys, code, 2, "input")
    assert {p: sha(p) for p in before} == before
    out = tmp_path / "dg.h5"
    assert run(["relabel", "--run", str(run_dir), "--demos", str(demos), "--out", str(out)]) == 0
    first = sha(out)
    one_error(capsys, run(["relabel", "--run", str(run_dir), "--demos", str(demos), "--out", str(out)]), 2, "exists")
    assert sha(out) == first
    assert run(["relabel", "--run", str(run_dir), "--demos", str(demos), "--out", str(out), "--overwrite"]) == 0
    assert leftovers(tmp_path) == []


@pytest.mark.skipif(not any(Path(p, "libOSMesa.so.8").exists() for p in ("/usr/lib/x86_64-linux-gnu", "/usr/lib"))
                    and "DISPLAY" not in os.environ, reason="no OpenGL backend (libosmesa6)")
def test_render_keeps_an_existing_picture_unless_overwrite(tmp_path, capsys):
    out = tmp_path / "p.png"
    out.write_bytes(b"an earlier picture")
    one_error(capsys, run(["render", "--env", "pick", "--out", str(out), "--width", "32", "--height", "24"]), 2,
              "exists")
    assert out.read_bytes() == b"an earlier picture"
    assert run(["render", "--env", "pick", "--out", str(out), "--width", "32", "--height", "24", "--overwrite"]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and leftovers(tmp_path) == []


def _collect_argv(out: Path, n: int, *extra: str) -> list[str]:
    return ["collect", "--env", "maze", "--episodes", str(n), "--out", str(out), "--json", *extra]


def test_collect_refuses_an_existing_export_before_it_collects(tmp_path, capsys, monkeypatch):
    pytest.importorskip("minari")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "datasets"))
    assert run(_collect_argv(tmp_path / "a.h5", 1, "--format", "hdf5,minari")) == 0
    capsys.readouterr()
    one_error(capsys, run(_collect_argv(tmp_path / "b.h5", 1, "--format", "minari")), 2, "expert-v0 exists")
    assert not (tmp_path / "b.h5").exists()


def test_two_collects_at_once_the_second_gets_one_line_and_the_first_keeps_its_demos(tmp_path, capsys):
    out = tmp_path / "c.h5"
    proc = subprocess.Popen([sys.executable, "-m", "pear_cli", *_collect_argv(out, 10)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, env={**os.environ, "OMP_NUM_THREADS": "1"})
    deadline = time.time() + 60
    while time.time() < deadline and not out.exists():
        time.sleep(0.02)
    assert out.exists() and proc.poll() is None, "the first collection ended too soon"
    one_error(capsys, run(_collect_argv(out, 2, "--overwrite")), 4, "another pear process is writing", str(out))
    one_error(capsys, run(_collect_argv(out, 2, "--resume")), 4, "another pear process")
    assert proc.wait(timeout=120) == 0, proc.stderr.read()
    assert run(["dataset", "info", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["episodes"] == 10


def test_collect_overwrite_replaces_the_file_only_when_the_new_one_is_complete(tmp_path, capsys, monkeypatch):
    import pear.workflows.collect as wc

    out = tmp_path / "c.h5"
    assert run(_collect_argv(out, 2)) == 0
    before = sha(out)
    real = wc.rollout
    calls = []

    def dies_on_the_second(*a, **kw):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*a, **kw)

    monkeypatch.setattr(wc, "rollout", dies_on_the_second)
    one_error(capsys, run(_collect_argv(out, 3, "--overwrite")), 130, "is as it was")
    assert sha(out) == before and leftovers(tmp_path) == []
    monkeypatch.setattr(wc, "rollout", real)
    assert run(_collect_argv(out, 3, "--overwrite")) == 0
    assert json.loads(capsys.readouterr().out)["kept"] == 3


def test_a_second_train_into_a_folder_being_trained_gets_one_line(pm, tmp_path, capsys):
    demos, _ = pm
    run_dir = tmp_path / "r"
    argv = ["train", "--algo", "pear-bc", "--env", ENV, "--demos", str(demos), "--out", str(run_dir), "--json",
            *SETS, "--set", "steps=3000", "--set", "eval_every=1000", "--set", "updates_per_episode=20"]
    env = {**os.environ, "PYTHONPATH": TESTS, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "pear_cli", *argv], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 90
        while time.time() < deadline and not (run_dir / "checkpoint.pt").exists():
            time.sleep(0.05)
        assert proc.poll() is None, "the first run ended before the second started"
        one_error(capsys, run(argv + ["--resume"]), 4, "another pear process is writing", str(run_dir))
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert run(argv + ["--resume", "--set", "steps=1000"]) == 2  # free again (not the same config: one line)
    capsys.readouterr()


# ------------------------------------------------------------------------------- what the system refuses
def test_every_writer_into_a_read_only_folder_is_one_line(pm, pick, read_only, capsys):
    demos, run_dir = pm
    commands = [
        _collect_argv(read_only / "c.h5", 1),
        ["train", "--algo", "pear-bc", "--env", ENV, "--demos", str(demos), "--out", str(read_only / "run"), *SETS],
        ["relabel", "--run", str(run_dir), "--demos", str(demos), "--out", str(read_only / "dg.h5")],
        ["report", str(run_dir), "--out", str(read_only / "report")],
        ["render", "--env", "pick", "--out", str(read_only / "p.png"), "--width", "16", "--height", "16"],
        ["dataset", "convert", str(pick), "--to", "minari", "--out", str(read_only / "datasets")],
    ]
    for argv in commands:
        err = one_error(capsys, run(argv), 4, str(read_only))
        assert "read-only" in err or "permission denied" in err, err
    assert list(read_only.iterdir()) == []


def test_a_full_disk_is_one_line_and_leaves_no_temporary(pm, full_disk, capsys):
    demos, run_dir = pm
    ballast = full_disk / "ballast"
    ballast.write_bytes(b"\0" * (200 << 10))  # what is left is less than a checkpoint
    one_error(capsys, run(["train", "--algo", "pear-bc", "--env", ENV, "--demos", str(demos), "--out",
                           str(full_disk / "run"), "--json", *SETS]), 4, "no space left on device")
    assert leftovers(full_disk) == [] and not (full_disk / "run" / "checkpoint.pt").exists()
    one_error(capsys, run(["report", str(run_dir), "--out", str(full_disk / "report")]), 4, "no space left")
    # the adaptive cut's D_g, its critic scores included, is larger than what is left (one segment's is not)
    one_error(capsys, run(["relabel", "--run", str(run_dir), "--demos", str(demos), "--out",
                           str(full_disk / "dg.h5"), "--set", "relabel=adaptive"]), 4, "no space left")
    one_error(capsys, run(_collect_argv(full_disk / "c.h5", 1)), 4, "no space left", str(full_disk / "c.h5"))
    assert leftovers(full_disk) == [] and not (full_disk / "report").exists() and not (full_disk / "dg.h5").exists()


def test_a_failed_checkpoint_save_removes_its_temporary(tmp_path, monkeypatch):
    """torch.save on a full disk raises RuntimeError ("file write failed"): the writer removes the temporary
    and raises one PearError naming the file."""
    import torch

    from pear.learn import run_folder

    def half_written(obj, path):
        Path(path).write_bytes(b"torn")
        raise RuntimeError("[enforce fail at inline_container.cc] . PytorchStreamWriter failed writing file data/0: "
                           "file write failed")

    monkeypatch.setattr(torch, "save", half_written)
    monkeypatch.setattr(os, "statvfs", lambda p: type("S", (), {"f_bavail": 3, "f_frsize": 4096})())
    with pytest.raises(SystemRefused, match="checkpoint.pt: no space left on device"):
        run_folder.atomic_save({"x": 1}, tmp_path / "checkpoint.pt")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kind", ["folder_for_file", "file_for_folder", "below_a_file"])
def test_a_path_of_the_wrong_kind_is_one_line(pm, pick, tmp_path, kind, capsys):
    demos, run_dir = pm
    folder, plain = tmp_path / "folder", tmp_path / "plain.txt"
    folder.mkdir()
    plain.write_text("x")
    relabel = ["relabel", "--run", str(run_dir), "--demos", str(demos), "--overwrite", "--out"]
    train = ["train", "--algo", "pear-bc", "--env", ENV, "--demos", str(demos), *SETS, "--out"]
    report = ["report", str(run_dir), "--overwrite", "--out"]
    minari = ["dataset", "convert", str(pick), "--to", "minari", "--out"]
    commands = {
        "folder_for_file": [_collect_argv(folder, 1, "--overwrite"), relabel + [str(folder)],
                            ["dataset", "info", str(folder)], ["dataset", "validate", str(folder)]],
        "file_for_folder": [train + [str(plain)], report + [str(plain)], minari + [str(plain)]],
        "below_a_file": [_collect_argv(plain / "c.h5", 1), relabel + [str(plain / "dg.h5")], train + [str(plain / "r")],
                         report + [str(plain / "rep")]],
    }[kind]
    for argv in commands:
        one_error(capsys, run(argv), 4, str(folder if kind == "folder_for_file" else plain))
    assert plain.read_text() == "x" and list(folder.iterdir()) == []


def test_a_killed_export_leaves_temporaries_that_the_next_one_removes(tmp_path, capsys):
    """A kill -9 cannot clean up: the next export to the same target does (Minari's temporary root)."""
    pytest.importorskip("minari")
    src = tmp_path / "m.h5"
    assert run(_collect_argv(src, 1)) == 0
    root = tmp_path / "datasets"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    stale = [tmp_path / f".datasets.{int(dead.stdout)}.tmp", tmp_path / ".datasets.abc123.partial"]
    for p in stale:
        (p / "pear").mkdir(parents=True)
    assert run(["dataset", "convert", str(src), "--to", "minari", "--out", str(root), "--id", "pear/maze/t-v0"]) == 0
    assert not any(p.exists() for p in stale) and leftovers(tmp_path) == []


# ----------------------------------------------------------------------------- bad values, one line each
@pytest.mark.parametrize("argv", [
    ["train", "--algo", "pear-bc", "--env", ENV, "--steps", "-100"],
    ["train", "--algo", "pear-bc", "--env", ENV, "--seed", "-1"],
    ["train", "--algo", "pear-bc", "--env", ENV, "--set", "lr=-1"],
    ["train", "--algo", "pear-bc", "--env", ENV, "--set", "lr=nan"],
    ["train", "--algo", "pear-bc", "--env", ENV, "--set", "batch_size=0"],
    ["train", "--algo", "pear-bc", "--env", ENV, "--set", "threads=0"],
    ["train", "--algo", "pear-bc", "--env", ENV, "--set", "gamma=1"],
    ["train", "--algo", "pear-bc", "--env", ENV, "--set", "hidden=64,0"],
    ["train", "--algo", "pear-bc", "--env", ENV, "--set", "eval_episodes=101"],
    ["collect", "--env", "maze", "--set", "bogus=1", "--episodes", "1"],
    ["collect", "--env", "maze", "--set", "render_mode=human", "--episodes", "1"],
    ["collect", "--env", "pick", "--set", "delta=nan", "--episodes", "1"],
    ["collect", "--env", "maze", "--episodes", "200"],
    ["collect", "--env", "maze", "--episodes", "1", "--seed", "-1"],
    ["render", "--env", "pick", "--out", "x.png", "--index", "100"],
    ["render", "--env", "pick", "--out", "x.png", "--width", "5000"],
    ["render", "--env", "pick", "--out", "x.png", "--split", "holdout"],
    ["bench", "update", "--updates", "0"],
    ["bench", "update", "--hidden", "-1,2"],
    ["bench", "env", "--env", "maze", "--steps", "0"],
    ["eval", "--run", "r", "--episodes", "0"],
    ["report", "r", "--index", "-1"],
    ["sweep", "--envs", "pick", "--algos", "pear-bc", "--workers", "0"],
])
def test_nonsense_values_are_one_line_before_any_work(argv, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    one_error(capsys, run(argv), 2)
    assert not (tmp_path / "runs").exists() and not (tmp_path / "data").exists()


def test_convert_refuses_a_malformed_dataset_id(pick, tmp_path, capsys):
    for fmt in ("minari", "lerobot"):
        one_error(capsys, run(["dataset", "convert", str(pick), "--to", fmt, "--out", str(tmp_path / fmt), "--id",
                               "bad id!!"]), 2, "not a", "dataset id")
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_sweep_checks_the_whole_grid_before_the_first_job(pm, tmp_path, capsys, monkeypatch):
    demos, _ = pm
    import pear.workflows.sweep as sweep

    monkeypatch.setattr(sweep, "run_job", lambda job: pytest.fail(f"{job.name} ran before the grid was checked"))
    base = ["sweep", "--algos", "pear-bc", "--seeds", "0,1", "--out", str(tmp_path / "sw"), "--demos", str(demos),
            *SETS]
    one_error(capsys, run(base + ["--envs", f"{ENV},mzae"]), 2, "unknown env 'mzae'")
    one_error(capsys, run(base + ["--envs", ENV, "--set", "lr=-1"]), 2, "lr")
    one_error(capsys, run(base[:2] + ["pear-bc,nope"] + base[3:] + ["--envs", ENV]), 2, "nope")
    one_error(capsys, run(base[:-len(SETS)] + ["--envs", "pick"]), 2, "holds demos of tests/PointMass, but env pick")
    assert not (tmp_path / "sw").exists()


# --------------------------------------------------------------------------------- damaged data, exit 3
def test_demos_cut_to_19_of_20_dimensions_fail_validate_train_and_relabel(pick, pm, tmp_path, capsys):
    cut = tmp_path / "cut.h5"
    shutil.copy2(pick, cut)
    with h5py.File(cut, "r+") as f:
        for name in f["data"]:
            for grp in ("obs", "next_obs"):
                a = f["data"][name][grp]["observation"][()]
                del f["data"][name][grp]["observation"]
                f["data"][name][grp].create_dataset("observation", data=a[:, :19])
    one_error(capsys, run(["dataset", "validate", str(cut)]), 3, "19 columns", "observation has 20")
    one_error(capsys, run(["train", "--algo", "pear-bc", "--env", "pick", "--demos", str(cut), "--out",
                           str(tmp_path / "r"), *SETS]), 3)
    assert not (tmp_path / "r").exists()
    demos, run_dir = pm  # a file without an env name: the run's env tells its shapes
    short = tmp_path / "short.h5"
    shutil.copy2(demos, short)
    with h5py.File(short, "r+") as f:
        for name in f["data"]:
            for grp in ("obs", "next_obs"):
                a = f["data"][name][grp]["observation"][()]
                del f["data"][name][grp]["observation"]
                f["data"][name][grp].create_dataset("observation", data=a[:, :2])
    one_error(capsys, run(["relabel", "--run", str(run_dir), "--demos", str(short), "--out", str(tmp_path / "dg.h5")]),
              3, "observation has size (2,)", "(3,)")
    assert not (tmp_path / "dg.h5").exists()


def test_collect_resume_refuses_a_file_with_a_nan(tmp_path, capsys):
    out = tmp_path / "c.h5"
    assert run(_collect_argv(out, 1)) == 0
    with h5py.File(out, "r+") as f:
        f["data/demo_0/obs/observation"][3, 0] = np.nan
    before = sha(out)
    one_error(capsys, run(_collect_argv(out, 2, "--resume")), 3, "cannot resume", "NaN")
    assert sha(out) == before


@pytest.mark.parametrize("damage, code, needle", [
    ("config_cut", 3, "config.json"), ("config_binary", 3, "config.json"), ("config_range", 3, "batch_size"),
    ("metrics_binary", 3, "metrics.jsonl"), ("metrics_nan", 3, "test_success"),
])
def test_damaged_run_files_are_bad_data(pm, tmp_path, damage, code, needle, capsys):
    demos, src = pm
    run_dir = tmp_path / "run"
    shutil.copytree(src, run_dir)
    cfg, met = run_dir / "config.json", run_dir / "metrics.jsonl"
    if damage == "config_cut":
        cfg.write_text(cfg.read_text()[: len(cfg.read_text()) // 2])
    elif damage == "config_binary":
        cfg.write_bytes(bytes(range(256)))
    elif damage == "config_range":
        cfg.write_text(cfg.read_text().replace('"batch_size": 16', '"batch_size": -3'))
    elif damage == "metrics_binary":
        met.write_bytes(b"\xff\xfe" + bytes(range(200)))
    else:
        rows = [json.loads(x) for x in met.read_text().splitlines()]
        rows[-1]["test_success"] = float("nan")
        met.write_text("".join(json.dumps(r) + "\n" for r in rows))
    commands = [["report", str(run_dir), "--out", str(tmp_path / "rep")]]
    if damage.startswith("config"):
        commands += [["eval", "--run", str(run_dir), "--episodes", "2"],
                     ["relabel", "--run", str(run_dir), "--demos", str(demos), "--out", str(tmp_path / "dg.h5")]]
    for argv in commands:
        one_error(capsys, run(argv), code, needle)
    assert not (tmp_path / "rep").exists() and not (tmp_path / "dg.h5").exists()


# ------------------------------------------------------------------------------------ silent duplicates
def test_retries_go_to_configurations_without_a_demo(tmp_path, monkeypatch):
    """The expert fails on some configurations: the retries (past the first pass over the split) never
    repeat a configuration that has a demo, and a resumed collection continues the same plan."""
    import pear.envs
    import pear.workflows.collect as wc
    from pear.data.hdf5 import OBS_KEYS, Episode, read_demos, validate

    shapes = pear.envs.facts("rope")
    failing = {3, 17, 42, 64, 88}

    def rollout(env, expert, *, split, index, seed, noise=None):  # no simulation: an episode of the env's shapes
        n = 2
        zeros = lambda key: np.zeros((n, *shapes[key]))  # noqa: E731
        return Episode(obs={k: zeros(k) for k in OBS_KEYS}, next_obs={k: zeros(k) for k in OBS_KEYS},
                       actions=np.zeros((n, *shapes["action"]), np.float32), rewards=-np.ones(n),
                       dones=np.array([0, 1], np.uint8), successes=np.zeros(n, np.uint8), states=zeros("state"),
                       success=not (index in failing and seed % 3), split=split, config_index=index, seed=seed)

    monkeypatch.setattr(wc, "rollout", rollout)
    out = tmp_path / "r.h5"
    first = wc.collect("rope", 100, out, max_attempts=110)
    resumed = wc.collect("rope", 100, out, max_attempts=300, resume=True)
    indices = [ep.config_index for ep in read_demos(out)]
    assert first.kept < 100 <= first.attempts and resumed.kept == 100
    assert sorted(indices) == list(range(100)) and validate(out).info.duplicates == 0


def test_info_and_validate_report_repeated_configurations(tmp_path, capsys, make_episode):
    from pear.data.hdf5 import DemoWriter

    path = tmp_path / "d.h5"
    with DemoWriter(path, {"env_id": "toy"}) as w:
        for i, index in enumerate([4, 9, 4, 4, 11]):
            ep = make_episode(seed=i)
            ep.config_index = index
            w.append(ep)
    assert run(["dataset", "info", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["duplicates"] == 2
    assert run(["dataset", "validate", str(path)]) == 0
    assert "2 demo(s) repeat the configuration of an earlier demo" in capsys.readouterr().err


def test_more_episodes_than_configurations_is_refused(tmp_path, capsys):
    from pear.workflows.collect import collect

    with pytest.raises(UsageError, match="a split has 100 configurations"):
        collect("maze", 101, tmp_path / "x.h5")
    assert not (tmp_path / "x.h5").exists()


def test_report_into_an_existing_folder_needs_overwrite_and_keeps_its_other_files(pm, tmp_path, capsys):
    _, run_dir = pm
    out = tmp_path / "report"
    assert run(["report", str(run_dir), "--out", str(out), "--json"]) == 0
    capsys.readouterr()
    (out / "notes.md").write_text("a page of mine")
    (out / "summary.md").write_text("stale")
    one_error(capsys, run(["report", str(run_dir), "--out", str(out)]), 2, "exists")
    assert (out / "summary.md").read_text() == "stale"
    assert run(["report", str(run_dir), "--out", str(out), "--overwrite", "--json"]) == 0
    assert (out / "notes.md").read_text() == "a page of mine" and (out / "summary.md").read_text() != "stale"
    assert leftovers(tmp_path) == []
