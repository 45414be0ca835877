"""`pear sweep`: a grid of `pear train` runs, locally or on a Ray cluster; rerunning it only does what is left."""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path
from typing import Optional

import typer
from rich.table import Table

from pear.errors import PearError, UsageError
from pear_cli.common import err_console, out_console, print_json, progress_bar


def register(app: typer.Typer) -> None:
    app.command("sweep")(sweep)


def _names(text: str, what: str) -> list[str]:
    items = [x.strip() for x in text.split(",") if x.strip()]
    if not items:
        raise UsageError(f"--{what} is empty")
    return items


def sweep(
    envs: Optional[str] = typer.Option(None, "--envs", help="Comma-separated environments, e.g. maze,pick (a grid)."),
    algos: Optional[str] = typer.Option(None, "--algos", help="Comma-separated algorithms, e.g. pear-bc,pear-irl (a grid)."),
    seeds: str = typer.Option("0", "--seeds", help="Seeds of a grid: 0,1,2 or a range 0-4."),
    suite: Optional[Path] = typer.Option(None, "--suite", help="A suite file (TOML, e.g. suites/paper-table.toml): "
                                         "its jobs instead of a grid; --out defaults to runs/<suite>."),
    preset: str = typer.Option("cpu", "--preset", help="Size preset of a grid's `pear train` runs: cpu or paper."),
    steps: Optional[int] = typer.Option(None, "--steps", min=1, help="Env steps per grid run \\[default: the preset's]."),
    demos: Optional[str] = typer.Option(None, "--demos", help="Demo file per env of a grid; {env} is replaced, e.g. "
                                        "data/{env}_demos.h5 \\[default: train's default]."),
    sets: Optional[list[str]] = typer.Option(None, "--set", help="Config override key=value for every grid run "
                                             "(repeatable)."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Folder of the run folders \\[default: runs/sweep, "
                                       "or runs/<suite>]."),
    data: Path = typer.Option(Path("data"), "--data", help="Folder of a suite's demo files (collected there by the "
                              "first job that needs one)."),
    threads: Optional[int] = typer.Option(None, "--threads", min=1, help="Torch threads per job (--set threads=N) "
                                          "\\[default: the preset's]."),
    until: Optional[str] = typer.Option(None, "--until", help="Start no job after this time, local: '2026-12-24 08:10', or 08:10 "
                                        "(its next occurrence); running jobs finish."),
    harvest_to: Optional[Path] = typer.Option(None, "--harvest", help="Copy each finished run's small files "
                                              "(config, env, metrics, provenance, demos) into DIR/<run>/."),
    launcher: str = typer.Option("local", "--launcher", help="local (a pool of processes) or ray."),
    ray_address: Optional[str] = typer.Option(None, "--ray-address", help="Ray cluster to use \\[default: RAY_ADDRESS, "
                                              "else a local Ray instance]."),
    workers: Optional[int] = typer.Option(None, "--workers", "-j", min=1, help="Jobs at a time \\[default: CPU count; "
                                          "ray: all at once, as the cluster allows]."),
    list_jobs: bool = typer.Option(False, "--list", help="Print the jobs (name and command) and exit."),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON (no progress bar)."),
) -> None:
    """Run a grid (every --envs x --algos x --seeds) or a --suite file's jobs, each one `pear train` with its
    own run folder under --out.

    A finished job leaves `sweep_done.json` in its folder and is skipped next time; an interrupted one
    is continued with `pear train --resume`; one whose trainer still runs in another process is busy.
    Each job's output goes to `<run>/sweep.log`. Every job (env, algo, resolved config, demo file) is
    checked before the first starts. Exit code 1 if any job failed.
    """
    from pear.workflows.suites import suite_jobs
    from pear.workflows.sweep import (JobResult, check_jobs, harvest, harvested, parse_seeds, parse_until, run_local,
                                      run_ray, train_jobs)

    if launcher not in ("local", "ray"):
        raise UsageError(f"--launcher must be local or ray, got {launcher!r}")
    if ray_address and launcher != "ray":
        raise UsageError("--ray-address needs --launcher ray")
    deadline = parse_until(until) if until else None
    if suite is not None:
        if envs or algos or sets or demos or steps:
            raise UsageError("--suite names its own jobs: leave out --envs, --algos, --set, --demos and --steps")
        out = out or Path("runs") / suite.stem
        jobs = suite_jobs(suite, out, data=data, threads=threads)
    else:
        if not envs or not algos:
            raise UsageError("give --envs and --algos (a grid), or --suite FILE")
        out = out or Path("runs/sweep")
        jobs = train_jobs(_names(envs, "envs"), _names(algos, "algos"), parse_seeds(seeds), out, preset=preset,
                          steps=steps, demos=demos, sets=sets or (), threads=threads)
    if list_jobs:
        rows = [{"name": j.name, "run_dir": j.run_dir, "command": ["python", *j.args]} for j in jobs]
        if as_json:
            print_json(rows)
        else:
            for r in rows:
                out_console.print(f"{r['name']}: {' '.join(r['command'])}", soft_wrap=True, highlight=False)
        return
    check_jobs(jobs)
    with progress_bar(disable=as_json) as bar:
        task = bar.add_task(f"sweep {len(jobs)} jobs ({launcher})", total=len(jobs), note="")
        counts: dict[str, int] = {}
        started: dict[str, float] = {}
        walls: list[float] = []
        lock = threading.Lock()
        pool = workers or os.cpu_count() or 1

        def note() -> str:
            running, left = len(started), len(jobs) - sum(counts.values()) - len(started)
            eta = ""
            if walls and (running or left):  # the mean finished job's wall time, over the jobs at a time
                eta = f", ETA {time.strftime('%H:%M', time.localtime(time.time() + sum(walls) / len(walls) * (left + running) / pool))}"
            return (" ".join(f"{k} {v}" for k, v in sorted(counts.items()))
                    + f" | running {running}, left {max(left, 0)}{eta}")

        def on_start(job) -> None:
            with lock:
                started[job.name] = time.time()
                bar.update(task, note=note())

        def on_result(r) -> None:
            with lock:
                t0 = started.pop(r.name, None)
                if t0 is not None and r.status in ("ran", "resumed"):
                    walls.append(time.time() - t0)
                counts[r.status] = counts.get(r.status, 0) + 1
                if harvest_to is not None:
                    harvest(r, harvest_to)
                bar.update(task, advance=1, note=note())
            if r.status == "failed" and not as_json:
                err_console.print(f"failed: {r.name} (exit {r.rc}); see {Path(r.run_dir) / 'sweep.log'}")

        gathered = [j for j in jobs if harvest_to is not None and harvested(j, harvest_to)]
        for j in gathered:  # finished and gathered before (perhaps on another machine): nothing to run
            on_result(JobResult(j.name, j.run_dir, j.spec, "harvested", 0))
        todo = [j for j in jobs if j not in gathered]
        if launcher == "local":
            ran = run_local(todo, pool, on_result, until=deadline, on_start=on_start)
        else:
            ran = run_ray(todo, ray_address, workers, on_result, until=deadline, on_start=on_start)
        by_name = {r.name: r for r in ran}
        results = [by_name.get(j.name) or JobResult(j.name, j.run_dir, j.spec, "harvested", 0) for j in jobs]
    summary = {s: sum(r.status == s for r in results)
               for s in ("ran", "resumed", "skipped", "harvested", "failed", "busy", "not started")}
    if as_json:
        print_json({"out": str(out), "launcher": launcher, "jobs": len(results), "counts": summary,
                    "results": [r.to_dict() for r in results]})
    else:
        table = Table(title=f"sweep {out}: " + ", ".join(f"{v} {k}" for k, v in summary.items() if v))
        for col in ("run", "status", "wall s", "env steps", "test success"):
            table.add_column(col, justify="left" if col in ("run", "status") else "right")
        for r in results:
            m = r.metrics
            ts = m.get("test_success")
            table.add_row(r.name, r.status, f"{r.wall_s:.1f}" if r.wall_s else "", str(m.get("env_steps", "")),
                          f"{ts:.2f}" if isinstance(ts, (int, float)) else "")
        out_console.print(table)
    if summary["failed"]:
        raise PearError(f"{summary['failed']} of {len(results)} jobs failed; rerun the same command to retry them")
    if summary["busy"]:
        raise PearError(f"{summary['busy']} job(s) are running in another process; rerun later to collect them")
