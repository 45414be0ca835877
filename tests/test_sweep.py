"""`pear sweep`: idempotent jobs with completion markers, resume after a kill, local and Ray launchers.

The job runner is checked on tiny generic commands; the grid (2 envs x 2 algos x 2 seeds) runs the real
`pear train` at smoke size with the local launcher, killed once and resumed. The Ray launcher runs the
same grid in test_sweep_ray.py.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from filelock import FileLock

from pear.workflows.collect import collect
from pear.errors import UsageError
from pear.workflows.sweep import LOCK, MARKER, Job, job_state, parse_seeds, run_job, run_local, train_jobs

ENVS, ALGOS, SEEDS = ("pick", "bin"), ("pear-bc", "pear-irl"), (0, 1)
SMOKE = ["--steps", "50", "--set", "eval_episodes=1", "--set", "eval_train_episodes=1", "--set",
         "final_eval_episodes=1", "--set", "final_eval_train_episodes=1", "--set", "updates_per_episode=2", "--set", "batch_size=32"]
ENV = {**os.environ, "OMP_NUM_THREADS": "1"}


# ------------------------------------------------------------------ the job runner on generic commands
def _job(tmp_path, code, name="j", spec=None):
    return Job(name, str(tmp_path / name), ("-c", code, str(tmp_path / name)), spec or {"n": name}, ("--again",))


def test_a_finished_job_is_marked_and_skipped(tmp_path):
    job = _job(tmp_path, "import sys, pathlib; p = pathlib.Path(sys.argv[1], 'count'); "
                         "p.write_text(str(int(p.read_text()) + 1 if p.exists() else 1))")
    assert job_state(job) == "new"
    assert run_job(job).status == "ran"
    assert job_state(job) == "done" and (Path(job.run_dir) / MARKER).exists()
    assert run_job(job).status == "skipped"
    assert (Path(job.run_dir) / "count").read_text() == "1"
    other = Job(job.name, job.run_dir, job.args, {"n": "something else"})
    with pytest.raises(UsageError, match="another job"):
        job_state(other)


def test_a_failed_job_is_retried_with_its_resume_arguments(tmp_path):
    code = "import sys, pathlib; pathlib.Path(sys.argv[1], 'args').write_text(' '.join(sys.argv[2:])); " \
           "sys.exit(0 if '--again' in sys.argv else 5)"
    job = _job(tmp_path, code)
    r = run_job(job)
    assert (r.status, r.rc) == ("failed", 5) and job_state(job) == "partial"
    assert run_job(job).status == "resumed"
    assert (Path(job.run_dir) / "args").read_text() == "--again" and job_state(job) == "done"


def test_a_job_locked_by_another_process_is_busy(tmp_path):
    job = _job(tmp_path, "pass")
    Path(job.run_dir).mkdir()
    with FileLock(Path(job.run_dir) / LOCK):
        assert run_job(job).status == "busy"
    assert run_job(job).status == "ran"


def test_a_job_whose_trainer_still_runs_is_busy(tmp_path):
    """The orphan of a killed sweep holds its run folder's own lock (pear.outputs, as `pear train` does):
    the next sweep does not start a second trainer into the same folder."""
    from pear.outputs import OutputLock

    job = _job(tmp_path, "pass")
    Path(job.run_dir).mkdir()
    with OutputLock(job.run_dir):
        assert run_job(job).status == "busy"
    assert run_job(job).status == "ran"


def test_local_pool_runs_jobs_in_parallel(tmp_path):
    jobs = [_job(tmp_path, "import time; time.sleep(0.5)", name=f"j{i}") for i in range(4)]
    t0 = time.perf_counter()
    results = run_local(jobs, workers=4)
    assert [r.status for r in results] == ["ran"] * 4
    assert time.perf_counter() - t0 < 1.8  # four 0.5 s jobs, not one after another


def test_grid_and_seed_parsing(tmp_path):
    jobs = train_jobs(["maze", "pick"], ["pear-bc"], [0, 1], tmp_path, steps=10, demos="d/{env}.h5", sets=["a=1"])
    assert [j.name for j in jobs] == ["pear-bc-maze-s0", "pear-bc-maze-s1", "pear-bc-pick-s0", "pear-bc-pick-s1"]
    args = list(jobs[2].args)
    assert args[:3] == ["-m", "pear_cli", "train"] and args[args.index("--demos") + 1] == "d/pick.h5"
    assert args[args.index("--out") + 1] == str(tmp_path.resolve() / "pear-bc-pick-s0") and "--resume" not in args
    assert parse_seeds("0-2,7") == [0, 1, 2, 7]
    with pytest.raises(UsageError):
        parse_seeds("a")
    with pytest.raises(UsageError, match="duplicate"):
        train_jobs(["maze"], ["pear-bc"], [0, 0], tmp_path)


# ------------------------------------------------------------------ the real grid with `pear train`
@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    root = tmp_path_factory.mktemp("sweep_demos")
    for env in ENVS:
        assert collect(env, 2, root / f"{env}.h5", seed=0).kept == 2
    return str(root / "{env}.h5")


def sweep_cmd(out, demos, *extra):
    return [sys.executable, "-m", "pear_cli", "sweep", "--envs", ",".join(ENVS), "--algos", ",".join(ALGOS),
            "--seeds", ",".join(map(str, SEEDS)), "--demos", demos, "--out", str(out), "--json", *SMOKE, *extra]


def run_sweep(out, demos, *extra, env=ENV):
    proc = subprocess.run(sweep_cmd(out, demos, *extra), capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout)


def assert_grid_done(out, summary):
    assert summary["jobs"] == 8
    for r in summary["results"]:
        run = Path(r["run_dir"])
        assert (run / MARKER).exists() and (run / "metrics.jsonl").exists() and (run / "config.json").exists()
        assert r["metrics"].get("final") is True and r["metrics"]["env_steps"] >= 50
    assert sorted(p.name for p in Path(out).iterdir() if not p.name.startswith(".")) == sorted(
        f"{a}-{e}-s{s}" for e in ENVS for a in ALGOS for s in SEEDS)  # beside them: the run folders' locks


def _mtimes(out):
    return {p: p.stat().st_mtime_ns for p in Path(out).rglob("*") if p.is_file()}


@pytest.mark.slow
def test_local_sweep_resumes_after_a_kill_and_then_does_no_work(demos, tmp_path):
    out = tmp_path / "runs"
    proc = subprocess.Popen(sweep_cmd(out, demos, "--workers", "2"), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, env=ENV)
    deadline = time.time() + 240
    while time.time() < deadline and len(list(out.glob(f"*/{MARKER}"))) < 2:
        time.sleep(0.1)
    proc.send_signal(signal.SIGTERM)  # as a scheduler or Ctrl-C would: running jobs stop, keep checkpoints
    assert proc.wait(timeout=60) == 130
    finished = len(list(out.glob(f"*/{MARKER}")))
    assert 2 <= finished < 8
    summary = run_sweep(out, demos, "--workers", "2")
    counts = summary["counts"]
    assert counts["skipped"] == finished and counts["failed"] == 0
    assert counts["ran"] + counts["resumed"] == 8 - finished and counts["resumed"] >= 1
    assert_grid_done(out, summary)
    before = _mtimes(out)
    again = run_sweep(out, demos)
    assert again["counts"]["skipped"] == 8 and again["counts"]["ran"] == again["counts"]["resumed"] == 0
    assert _mtimes(out) == before  # no job touched its folder
