"""`pear sweep`: a grid of `pear train` runs, locally or on a Ray cluster; rerunning it only does what is left."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Optional

import typer
from rich.table import Table

from pear.errors import PearError, UsageError
from pear_cli.common import err_console, out_console, parse_sets, print_json, progress_bar


def register(app: typer.Typer) -> None:
    app.command("sweep")(sweep)


def _names(text: str, what: str) -> list[str]:
    items = [x.strip() for x in text.split(",") if x.strip()]
    if not items:
        raise UsageError(f"--{what} is empty")
    return items


def sweep(
    envs: str = typer.Option(..., "--envs", help="Comma-separated environments, e.g. maze,pick."),
    algos: str = typer.Option(..., "--algos", help="Comma-separated algorithms, e.g. pear-bc,pear-irl."),
    seeds: str = typer.Option("0", "--seeds", help="Seeds: 0,1,2 or a range 0-4."),
    preset: str = typer.Option("cpu", "--preset", help="Size preset passed to every `pear train`: cpu or paper."),
    steps: Optional[int] = typer.Option(None, "--steps", min=1, help="Env steps per run \\[default: the preset's]."),
    demos: Optional[str] = typer.Option(None, "--demos", help="Demo file per env; {env} is replaced, e.g. "
                                        "data/{env}_demos.h5 \\[default: train's default]."),
    sets: Optional[list[str]] = typer.Option(None, "--set", help="Config override key=value for every run "
                                             "(repeatable)."),
    out: Path = typer.Option(Path("runs/sweep"), "--out", "-o", help="Folder of the run folders."),
    launcher: str = typer.Option("local", "--launcher", help="local (a pool of processes) or ray."),
    ray_address: Optional[str] = typer.Option(None, "--ray-address", help="Ray cluster to use \\[default: RAY_ADDRESS, "
                                              "else a local Ray instance]."),
    workers: Optional[int] = typer.Option(None, "--workers", "-j", min=1, help="Jobs at a time \\[default: CPU count; "
                                          "ray: all at once, as the cluster allows]."),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON (no progress bar)."),
) -> None:
    """Run every (env, algo, seed) as one `pear train` job with its own run folder under --out.

    A finished job leaves `sweep_done.json` in its folder and is skipped next time; an interrupted one
    is continued with `pear train --resume`. Each job's output goes to `<run>/sweep.log`. The whole grid
    (envs, algos, every job's resolved config, the demo files) is checked before the first job starts.
    Exit code 1 if any job failed.
    """
    from pear.workflows.sweep import check_jobs, parse_seeds, run_local, run_ray, train_jobs

    if launcher not in ("local", "ray"):
        raise UsageError(f"--launcher must be local or ray, got {launcher!r}")
    if ray_address and launcher != "ray":
        raise UsageError("--ray-address needs --launcher ray")
    jobs = train_jobs(_names(envs, "envs"), _names(algos, "algos"), parse_seeds(seeds), out, preset=preset,
                      steps=steps, demos=demos, sets=sets or ())
    check_jobs(jobs, parse_sets(sets))
    with progress_bar(disable=as_json) as bar:
        task = bar.add_task(f"sweep {len(jobs)} jobs ({launcher})", total=len(jobs), note="")
        counts: dict[str, int] = {}

        def on_result(r) -> None:
            counts[r.status] = counts.get(r.status, 0) + 1
            bar.update(task, advance=1, note=" ".join(f"{k} {v}" for k, v in sorted(counts.items())))
            if r.status == "failed" and not as_json:
                err_console.print(f"failed: {r.name} (exit {r.rc}); see {Path(r.run_dir) / 'sweep.log'}")

        if launcher == "local":
            results = run_local(jobs, workers or os.cpu_count() or 1, on_result)
        else:
            results = run_ray(jobs, ray_address, workers, on_result)
    summary = {s: sum(r.status == s for r in results) for s in ("ran", "resumed", "skipped", "failed", "busy")}
    if as_json:
        print_json({"out": str(out), "launcher": launcher, "jobs": len(results), "counts": summary,
                    "results": [r.to_dict() for r in results]})
    else:
        table = Table(title=f"sweep {out}: " + ", ".join(f"{v} {k}" for k, v in summary.items() if v))
        for col in ("env", "algo", "seed", "status", "wall s", "env steps", "test success"):
            table.add_column(col, justify="right" if col in ("seed", "wall s", "env steps", "test success") else "left")
        for r in results:
            m = r.metrics
            ts = m.get("test_success")
            table.add_row(str(r.spec["env"]), str(r.spec["algo"]), str(r.spec["seed"]), r.status,
                          f"{r.wall_s:.1f}" if r.wall_s else "", str(m.get("env_steps", "")),
                          f"{ts:.2f}" if isinstance(ts, (int, float)) else "")
        out_console.print(table)
    if summary["failed"]:
        raise PearError(f"{summary['failed']} of {len(results)} jobs failed; rerun the same command to retry them")
    if summary["busy"]:
        raise PearError(f"{summary['busy']} job(s) are running in another process; rerun later to collect them")
