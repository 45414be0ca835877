"""`pear relabel`: dump the subgoal dataset D_g a run's current low-level critic gives for a demo file."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from pear.overrides import parse_sets
from pear_cli.common import DEVICE_HELP, out_console, print_json


def register(app: typer.Typer) -> None:
    app.command("relabel")(relabel)


def relabel(
    run: Path = typer.Option(..., "--run", help="Run folder written by `pear train` (hierarchical algorithms)."),
    demos: Path = typer.Option(..., "--demos", help="Demo HDF5 file (train split is relabeled)."),
    out: Path = typer.Option(..., "--out", "-o", help="Output D_g HDF5 file (never one of the inputs)."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing output file."),
    device: str = typer.Option("auto", "--device", help=DEVICE_HELP),
    sets: Optional[list[str]] = typer.Option(None, "--set", help="Change a relabel setting for this cut, KEY=VALUE (e.g. "
                                   "relabel=adaptive, relabel_reach=10, relabel_window=-1); repeatable."),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
) -> None:
    """Relabel demos with the run's checkpoint (its relabel settings, or --set's) and write D_g with the Q
    values used; prints subgoals per demo, mean segment length and why segments ended."""
    from pear.learn.device import resolve_device
    from pear.workflows.relabel import relabel_run

    summary = relabel_run(run, demos, out, device=resolve_device(device), overwrite=overwrite,
                          sets=parse_sets(sets))
    if as_json:
        print_json(summary)
    else:
        for k, v in summary.items():
            out_console.print(f"{k}: {v}")
