"""Grids of training runs (`pear sweep`): idempotent jobs, each a subprocess with its own run folder.

A :class:`Job` is a Python command line (run as ``python ARGS...`` with the worker's interpreter), a run
folder and a ``spec`` that identifies it. The sweep never imports the trainer: a training job is
``python -m pear_cli train ... --out RUN`` and the sweep reads only the run folder afterwards.

- **Done** = the run folder holds ``sweep_done.json``, written atomically by the sweep after the command
  exited 0. It records the spec, so a folder made by a different job is refused instead of being skipped.
- **Interrupted** = the folder exists without the marker: the job is rerun with its ``resume_args``
  (``--resume``, which continues the trainer's last checkpoint).
- **Busy** = another process holds the folder's lock: a sweep holds a job's lock (``.sweep.lock`` in the
  run folder, a ``filelock`` lock) for as long as its command runs, and ``pear train`` holds the run
  folder's own lock while it trains (pear.outputs), so a job orphaned by a killed sweep, still training,
  is never run twice at once: the next sweep finds it busy.

Before the first job, :func:`check_jobs` checks the whole grid (envs, algos, the resolved config of every
job, the demo files), so a typo fails at once instead of after the other jobs have trained.

Launchers: :func:`run_local` (a pool of worker threads, each driving one job process at a time) and
:func:`run_ray` (the same jobs as Ray tasks on an existing cluster, or a local one; ``pear[ray]``).
Run folders must be on a file system that every Ray node sees.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

from filelock import FileLock, Timeout

from pear.errors import DataError, Interrupted, SystemRefused, UsageError
from pear.learn.run_folder import METRICS, read_json, recorded_env
from pear.outputs import is_busy, is_temporary, write_text
from pear.overrides import parse_sets

MARKER = "sweep_done.json"
LOG = "sweep.log"
LOCK = ".sweep.lock"
INTERRUPTED = "sweep interrupted; finished jobs are marked done, rerun the same command to resume"


@dataclass(frozen=True)
class Prepare:
    """A file a job needs, and the command (``python *args``) that makes it where it is missing."""

    path: str
    args: tuple[str, ...]


@dataclass(frozen=True)
class Job:
    """One unit of work: ``python *args`` in ``cwd``, writing into ``run_dir``, once the files of
    ``prepare`` exist (each made by the first job that needs it, under a lock beside it)."""

    name: str
    run_dir: str
    args: tuple[str, ...]
    spec: dict[str, Any] = field(default_factory=dict, hash=False)
    resume_args: tuple[str, ...] = ("--resume",)
    cwd: str = ""
    prepare: tuple[Prepare, ...] = ()


@dataclass
class JobResult:
    name: str
    run_dir: str
    spec: dict[str, Any]
    status: str  # ran | resumed | skipped | failed | busy | harvested | not started (past --until)
    rc: int | None = None
    wall_s: float = 0.0
    metrics: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def job_state(job: Job) -> str:
    """``done``, ``partial`` (interrupted) or ``new``; UsageError if the folder belongs to another job."""
    run = Path(job.run_dir)
    marker = run / MARKER
    if run.exists() and not run.is_dir():
        raise SystemRefused(f"{run} is a file; the sweep needs a run folder there")
    if marker.exists():
        try:
            recorded = json.loads(marker.read_bytes().decode("utf-8"))
            recorded = recorded.get("spec") if isinstance(recorded, dict) else recorded
        except (ValueError, UnicodeDecodeError):
            raise DataError(f"{marker} is unreadable; delete it to run the job again") from None
        if recorded != job.spec:
            raise UsageError(f"{run} was made by another job ({recorded}), not {job.spec}; choose another --out")
        return "done"
    return "partial" if run.exists() and any(p.name != LOCK and not is_temporary(p.name) for p in run.iterdir()) \
        else "new"


def last_metrics(run_dir: str | os.PathLike) -> dict[str, Any]:
    """The last row of the run folder's ``metrics.jsonl`` ({} if there is none)."""
    path = Path(run_dir) / METRICS
    try:
        lines = [line for line in path.read_bytes().decode("utf-8").splitlines() if line.strip()]
        row = json.loads(lines[-1]) if lines else {}
    except (OSError, ValueError, UnicodeDecodeError):  # missing, cut or binary: the summary shows nothing
        return {}
    return row if isinstance(row, dict) else {}


_LIVE: set[subprocess.Popen] = set()
_LIVE_LOCK = threading.Lock()


def run_job(job: Job) -> JobResult:
    """Run one job to completion unless it is done or busy; write the marker when it exits 0."""
    if job_state(job) == "done":
        return JobResult(job.name, job.run_dir, job.spec, "skipped", 0, metrics=last_metrics(job.run_dir))
    run = Path(job.run_dir)
    run.mkdir(parents=True, exist_ok=True)
    lock = FileLock(run / LOCK, timeout=0)
    try:
        lock.acquire()
    except Timeout:
        return JobResult(job.name, job.run_dir, job.spec, "busy")
    try:
        state = job_state(job)  # again under the lock: another sweep may have finished it meanwhile
        if state == "done":
            return JobResult(job.name, job.run_dir, job.spec, "skipped", 0, metrics=last_metrics(job.run_dir))
        if is_busy(run):  # a trainer of this folder still runs: the orphan of a killed sweep
            return JobResult(job.name, job.run_dir, job.spec, "busy")
        resumed = state == "partial"
        argv = [sys.executable, *job.args, *(job.resume_args if resumed else ())]
        t0 = time.perf_counter()
        with open(run / LOG, "ab") as log:
            for prep in job.prepare:
                if not _prepared(prep, job.cwd, log):
                    return JobResult(job.name, job.run_dir, job.spec, "failed", 1, time.perf_counter() - t0)
            log.write(f"\n$ {' '.join(argv)}\n".encode())
            log.flush()
            proc = subprocess.Popen(argv, cwd=job.cwd or None, stdout=log, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL)
            with _LIVE_LOCK:
                _LIVE.add(proc)
            try:
                rc = proc.wait()
            except BaseException:  # interrupted (a cancelled Ray task gets KeyboardInterrupt): stop the job
                proc.terminate()
                proc.wait()
                raise
            finally:
                with _LIVE_LOCK:
                    _LIVE.discard(proc)
        wall = time.perf_counter() - t0
        if rc == 0:
            write_text(run / MARKER, json.dumps({"spec": job.spec, "args": list(job.args), "wall_s": wall,
                                                 "finished": time.strftime("%Y-%m-%dT%H:%M:%S")}, indent=1))
        elif rc == SystemRefused.exit_code and is_busy(run):  # another trainer took the folder meanwhile
            return JobResult(job.name, job.run_dir, job.spec, "busy", rc, wall)
    finally:
        lock.release()
    status = ("resumed" if resumed else "ran") if rc == 0 else "failed"
    return JobResult(job.name, job.run_dir, job.spec, status, rc, wall, last_metrics(job.run_dir))


def _prepared(prep: Prepare, cwd: str, log) -> bool:
    """Make ``prep.path`` unless it exists (another job may be making it: wait for its lock); False if the
    command failed (its output is in the job's log)."""
    path = Path(cwd or ".", prep.path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with FileLock(str(path) + ".lock"):
        if path.exists():
            return True
        log.write(f"\n$ {' '.join([sys.executable, *prep.args])}\n".encode())
        log.flush()
        return subprocess.run([sys.executable, *prep.args], cwd=cwd or None, stdout=log, stderr=subprocess.STDOUT,
                              stdin=subprocess.DEVNULL).returncode == 0 and path.exists()


def _stop_live() -> None:
    """Terminate the job processes this process started (on Ctrl-C / SIGTERM)."""
    with _LIVE_LOCK:
        procs = list(_LIVE)
    for p in procs:
        p.terminate()
    for p in procs:
        try:
            p.wait(timeout=30)
        except subprocess.TimeoutExpired:
            p.kill()


Callback = Callable[[JobResult], None]


def _before(until: float | None, job: Job, on_start: Callable[[Job], None] | None) -> JobResult | None:
    """A job past ``until`` (epoch seconds) is not started: its result says so; else ``on_start`` is told."""
    if until is not None and time.time() >= until and job_state(job) != "done":
        return JobResult(job.name, job.run_dir, job.spec, "not started")
    if on_start:
        on_start(job)
    return None


def run_local(jobs: Sequence[Job], workers: int, on_result: Callback | None = None, *, until: float | None = None,
              on_start: Callable[[Job], None] | None = None) -> list[JobResult]:
    """Run jobs on ``workers`` parallel job processes, starting none after ``until`` (epoch seconds);
    results in the order of ``jobs``."""
    results: dict[str, JobResult] = {}
    pool = ThreadPoolExecutor(max_workers=max(1, workers))
    futures = {pool.submit(lambda j=j: _before(until, j, on_start) or run_job(j)): j for j in jobs}
    try:
        pending = set(futures)
        while pending:
            done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            for f in done:
                r = f.result()
                results[r.name] = r
                if on_result:
                    on_result(r)
    except KeyboardInterrupt:
        pool.shutdown(wait=False, cancel_futures=True)
        _stop_live()
        raise Interrupted(INTERRUPTED) from None
    pool.shutdown()
    return [results[j.name] for j in jobs]


def run_ray(jobs: Sequence[Job], address: str | None, workers: int | None,
            on_result: Callback | None = None, *, until: float | None = None,
            on_start: Callable[[Job], None] | None = None) -> list[JobResult]:
    """Run jobs as Ray tasks (one CPU each), at most ``workers`` at a time, starting none after ``until``.

    ``address`` (or ``RAY_ADDRESS``) names an existing cluster; with neither, a local Ray instance is
    started for the sweep and shut down after it.
    """
    try:
        import ray
    except ImportError:
        raise UsageError("the ray launcher needs Ray: pip install 'pear-hrl[ray]'") from None
    if address or os.environ.get("RAY_ADDRESS"):
        ray.init(address=address, log_to_driver=False)
    else:
        ray.init(num_cpus=workers or os.cpu_count(), include_dashboard=False, log_to_driver=False)
    task = ray.remote(num_cpus=1, max_retries=0)(run_job)
    results: dict[str, JobResult] = {}
    queue = list(jobs)
    limit = workers or len(queue) or 1
    running: dict[Any, Job] = {}
    try:
        while queue or running:
            while queue and len(running) < limit:
                job = queue.pop(0)
                skipped = _before(until, job, on_start)
                if skipped is not None:
                    results[job.name] = skipped
                    if on_result:
                        on_result(skipped)
                    continue
                running[task.remote(job)] = job
            done, _ = ray.wait(list(running), num_returns=1, timeout=0.5)
            for ref in done:
                running.pop(ref)
                r = ray.get(ref)
                results[r.name] = r
                if on_result:
                    on_result(r)
    except KeyboardInterrupt:
        for ref in running:
            ray.cancel(ref)  # not force: the task's KeyboardInterrupt stops its job process
        raise Interrupted(INTERRUPTED) from None
    finally:
        ray.shutdown()
    return [results[j.name] for j in jobs]


def train_jobs(envs: Iterable[str], algos: Iterable[str], seeds: Iterable[int], root: str | os.PathLike, *,
               preset: str = "cpu", steps: int | None = None, demos: str | None = None,
               sets: Sequence[str] = (), threads: int | None = None) -> list[Job]:
    """The grid envs x algos x seeds as ``pear train`` jobs, one run folder each under ``root``; ``threads``
    adds --set threads=N (the speed, not the run: no part of a job's spec).

    ``demos`` may contain ``{env}`` (e.g. ``data/{env}_demos.h5``); relative paths are taken from the
    current folder, which is also the jobs' working folder.
    """
    root = Path(root).resolve()
    cwd = str(Path.cwd())
    jobs = []
    for env in envs:
        for algo in algos:
            for seed in seeds:
                name = f"{algo}-{_safe(env)}-s{seed}"  # the run-folder naming of results/: <algo>-<env>-s<seed>
                run_dir = root / name
                spec: dict[str, Any] = {"env": env, "algo": algo, "seed": seed, "preset": preset, "steps": steps,
                                        "demos": demos.format(env=env) if demos else None, "sets": list(sets)}
                args = ["-m", "pear_cli", "train", "--algo", algo, "--env", env, "--seed", str(seed),
                        "--preset", preset, "--out", str(run_dir)]
                if steps is not None:
                    args += ["--steps", str(steps)]
                if spec["demos"]:
                    args += ["--demos", spec["demos"]]
                for s in [*sets, *([f"threads={threads}"] if threads else [])]:
                    args += ["--set", s]
                jobs.append(Job(name, str(run_dir), tuple(args), spec, ("--resume",), cwd))
    if len({j.name for j in jobs}) != len(jobs):
        raise UsageError("the grid has duplicate entries (repeated env, algo or seed)")
    return jobs


def check_jobs(jobs: Sequence[Job]) -> None:
    """Check the whole grid before any job runs: every env and algo exists, every job's config resolves
    (every --set value of its spec in its range), every demo file is valid, of its env and has what the algo
    needs. UsageError or DataError naming the first problem."""
    import pear.envs
    from pear.learn.demo_files import check_demo_file
    from pear.learn.presets import resolve

    checked: set[tuple[str, str, str]] = set()
    for job in jobs:
        spec = job.spec
        env = str(spec["env"])
        if ":" in env:
            pear.envs.env_class(env)
        else:
            pear.envs.resolve(env)
        values = {**parse_sets(spec.get("sets", ())), "seed": spec["seed"]}
        if spec.get("steps") is not None:
            values["steps"] = spec["steps"]
        demos = spec.get("demos") or values.get("demos")
        if not demos and Path("data", f"{env}_demos.h5").exists():  # `pear train`'s default
            demos = str(Path("data", f"{env}_demos.h5"))
        if demos:
            values["demos"] = str(demos)
        try:
            cfg = resolve(str(spec["algo"]), env, str(spec["preset"]), values)
        except UsageError as exc:
            raise UsageError(f"job {job.name}: {exc}") from None
        key = (cfg.demos, env, cfg.algo)
        made_by_job = any(Path(job.cwd or ".", p.path) == Path(job.cwd or ".", cfg.demos) for p in job.prepare)
        if made_by_job and not Path(job.cwd or ".", cfg.demos).exists():
            continue  # collected by the first job that needs it; its env is the suite's demos table's
        if key not in checked:
            checked.add(key)
            try:
                check_demo_file(cfg)
            except (UsageError, DataError) as exc:
                raise type(exc)(f"job {job.name}: {exc}") from None


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "._" else "_" for ch in name)


def parse_until(text: str) -> float:
    """``08:10`` (today, or tomorrow once past) or ``2026-12-24 08:10``, local time -> epoch seconds."""
    import datetime as dt

    text = text.strip()
    for fmt in ("%Y-%m-%d %H:%M", "%Y-%m-%dT%H:%M", "%H:%M"):
        try:
            when = dt.datetime.strptime(text, fmt)
        except ValueError:
            continue
        if fmt == "%H:%M":
            now = dt.datetime.now()
            when = now.replace(hour=when.hour, minute=when.minute, second=0, microsecond=0)
            if when < now - dt.timedelta(minutes=1):
                when += dt.timedelta(days=1)
        return when.timestamp()
    raise UsageError(f"--until takes a time like 08:10 or '2026-12-24 08:10', got {text!r}")


def parse_seeds(text: str) -> list[int]:
    """``"0,1,2"`` or ``"0-4"`` (inclusive) or a mix, e.g. ``"0-2,7"``."""
    seeds: list[int] = []
    try:
        for part in filter(None, (p.strip() for p in text.split(","))):
            lo, sep, hi = part.partition("-")
            seeds.extend(range(int(lo), int(hi) + 1) if sep and lo else [int(part)])
    except ValueError:
        raise UsageError(f"--seeds expects integers like 0,1,2 or 0-4, got {text!r}") from None
    if not seeds:
        raise UsageError("--seeds is empty")
    return seeds


#: the small files of a finished run a sweep gathers (``harvest``): what a report and its provenance need
HARVEST = ("config.json", "env.json", "metrics.jsonl", "provenance.json", "demos.json", "demo0.json")


def harvested(job: Job, dest_root: str | os.PathLike) -> bool:
    """Whether ``dest_root/<job name>/`` holds a finished run (its metrics end with the final evaluation):
    a sweep on a fresh machine, whose run folders are gone, skips it. A finished run of another version of
    the job's env (a short name that has moved to a newer version since) is a UsageError, never a skip."""
    rows = Path(dest_root) / job.name / METRICS
    if not (rows.is_file() and last_metrics(rows.parent).get("final")):
        return False
    env = job.spec.get("env")
    if env is not None:
        from pear.envs import resolve as resolve_env

        config = read_json(rows.parent / "config.json")
        ran = recorded_env(rows.parent, str(config.get("env", env))) if isinstance(config, dict) else env
        if ran != env:
            raise UsageError(f"{rows.parent} holds a finished run of {ran} ({resolve_env(ran).env_id}), but job "
                             f"{job.name} trains env {env} ({resolve_env(env).env_id}): name the version in the "
                             f"suite (env = \"{ran}\") to keep that run")
    return True


def harvest(result: JobResult, dest_root: str | os.PathLike) -> Path | None:
    """Copy a finished job's small files into ``dest_root/<job name>/`` (written under a temporary name and
    renamed, so a folder there is always whole); None for a job that has not finished."""
    import shutil

    if result.status not in ("ran", "resumed", "skipped"):
        return None
    dest = Path(dest_root) / result.name
    if (dest / METRICS).exists():
        return dest
    tmp = dest.with_name(f".{dest.name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for name in HARVEST:
        if (Path(result.run_dir) / name).is_file():
            shutil.copy2(Path(result.run_dir) / name, tmp / name)
    tmp.rename(dest)
    return dest
