"""`pear bench update` and `pear bench relabel`: learning-side speed ratios (added to the `bench` sub-app)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Optional

import typer
from rich.table import Table

from pear.errors import UsageError
from pear.overrides import parse_sets
from pear_cli.common import out_console, print_json


def register(app: typer.Typer) -> None:
    from pear_cli.bench import bench_app

    register_bench(bench_app)


def register_bench(bench_app: typer.Typer) -> None:
    bench_app.command("update")(bench_update)
    bench_app.command("relabel")(bench_relabel)


def _show(title: str, result: dict, as_json: bool) -> None:
    if as_json:
        print_json(result)
        return
    table = Table(title=title, show_header=False)
    for k, v in result.items():
        table.add_row(k, f"{v:.4g}" if isinstance(v, float) else str(v))
    out_console.print(table)


def bench_update(
    obs_dim: int = typer.Option(40, "--obs-dim", min=1, max=100_000, help="Actor/critic input size (observation + goal)."),
    act_dim: int = typer.Option(4, "--act-dim", min=1, max=10_000, help="Action size."),
    hidden: str = typer.Option("256,256", "--hidden", help="Hidden widths, comma separated."),
    batch: int = typer.Option(256, "--batch", min=1, max=1 << 20, help="Batch size."),
    updates: int = typer.Option(100, "--updates", min=1, help="Gradient steps per repeat."),
    repeats: int = typer.Option(5, "--repeats", min=1, help="Interleaved repeats; medians are reported."),
    threads: int = typer.Option(1, "--threads", min=1, max=1024, help="torch threads for both."),
    bf16: Optional[bool] = typer.Option(None, "--bf16/--no-bf16", help="Also measure ours with bf16 autocast "
                                        "\\[default: where the device has native bf16, as the cpu preset]."),
    device: str = typer.Option("cpu", "--device", help="Where both SACs run: auto, cpu, cuda or cuda:N."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """Gradient updates/s of PEAR's SAC vs Stable-Baselines3's SAC.train(), same sizes, batch and threads."""
    os.environ.setdefault("OMP_NUM_THREADS", str(threads))
    from pear.workflows.benchmarks import bench_update as run

    try:
        widths = tuple(int(h) for h in hidden.split(","))
    except ValueError:
        raise UsageError(f"--hidden expects comma-separated integers, got {hidden!r}") from None
    if not all(1 <= w <= 65536 for w in widths):
        raise UsageError(f"--hidden widths must be in [1, 65536], got {hidden!r}")
    result = run(obs_dim, act_dim, widths, batch, updates, repeats, threads, bf16, device=device)
    _show(f"bench update (medians of {repeats})", result, as_json)


def bench_relabel(
    env: str = typer.Option(..., "--env", help="Environment short name."),
    demos: Optional[Path] = typer.Option(None, "--demos", help="Demo file \\[default: data/<env>_demos.h5]."),
    n_demos: int = typer.Option(100, "--n-demos", min=1, help="Demos to relabel."),
    repeats: int = typer.Option(3, "--repeats", min=1, help="Interleaved repeats; medians are reported."),
    threads: int = typer.Option(1, "--threads", min=1, max=1024, help="torch threads."),
    sets: Optional[list[str]] = typer.Option(None, "--set", help="Config override key=value (e.g. relabel_window=-1)."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """Seconds per D_g re-population: lockstep batched relabeler vs per-candidate loop (same critic)."""
    os.environ.setdefault("OMP_NUM_THREADS", str(threads))
    from pear.workflows.benchmarks import bench_relabel as run

    demos = demos or Path("data") / f"{env}_demos.h5"
    if not demos.exists():
        raise UsageError(f"demo file not found: {demos} (make one with `pear collect --env {env}`)")
    result = run(env, str(demos), n_demos=n_demos, repeats=repeats, threads=threads, sets=parse_sets(sets))
    _show(f"bench relabel {env} (medians of {repeats})", result, as_json)
