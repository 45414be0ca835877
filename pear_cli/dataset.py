"""`pear dataset ...`: inspect and validate demo files."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.table import Table

from pear.errors import DataError
from pear_cli.common import err_console, out_console, print_json

dataset_app = typer.Typer(help="Inspect, validate and convert demonstration datasets.", no_args_is_help=True)


def register(app: typer.Typer) -> None:
    app.add_typer(dataset_app, name="dataset")


@dataset_app.command("info")
def info(
    file: Path = typer.Argument(..., help="Demo file (HDF5) written by `pear collect`."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON instead of a table."),
) -> None:
    """Episodes, steps, success rate of the demos and of the expert, splits, completeness."""
    from pear.data.hdf5 import validate

    report = validate(file)
    if report.errors:
        raise DataError(f"{file}: {report.errors[0]} ({len(report.errors)} problem(s); see `pear dataset validate`)")
    d = report.info.to_dict() | {"notes": report.notes}
    if as_json:
        print_json(d)
        return
    table = Table(title=str(file), show_header=False)
    for key in ("env_id", "episodes", "steps", "mean_length", "demo_success_rate", "attempts", "expert_success_rate",
                "splits", "complete", "uncommitted"):
        v = d[key]
        table.add_row(key, f"{v:.3f}" if isinstance(v, float) else str(v))
    out_console.print(table)
    for note in report.notes:
        err_console.print(f"note: {note}")


@dataset_app.command("validate")
def validate_cmd(
    file: Path = typer.Argument(..., help="Demo file (HDF5) to check."),
    as_json: bool = typer.Option(False, "--json", help="Print the full report as JSON."),
) -> None:
    """Exit 0 only if the file is complete and consistent: structure, shapes, dtypes, no NaN/inf, counters, masks.

    A file left by an interrupted `pear collect` is consistent (every committed episode intact) and passes,
    with a note; resume it with `pear collect ... --resume`.
    """
    from pear.data.hdf5 import validate

    report = validate(file)
    if as_json:
        print_json({"ok": report.ok, "errors": report.errors, "notes": report.notes,
                    "info": report.info.to_dict() if report.info else None})
    else:
        for note in report.notes:
            err_console.print(f"note: {note}")
        if report.ok:
            err_console.print(f"ok: {file}: {report.info.episodes} demos, {report.info.steps} steps")
    if not report.ok:
        raise DataError(f"{file}: {report.errors[0]} ({len(report.errors)} problem(s))")
