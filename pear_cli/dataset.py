"""`pear dataset ...`: inspect, validate and convert demo files."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich.table import Table

from pear.errors import DataError, UsageError
from pear_cli.common import err_console, export_with_progress, out_console, print_json

dataset_app = typer.Typer(help="Inspect, validate and convert demonstration datasets.", no_args_is_help=True)


def register(app: typer.Typer) -> None:
    app.add_typer(dataset_app, name="dataset")


@dataset_app.command("info")
def info(
    file: Path = typer.Argument(..., help="Demo file (HDF5) written by `pear collect`."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON instead of a table."),
) -> None:
    """Episodes, steps, success rate of the demos and of the expert, splits, completeness, how many demos
    repeat the configuration of an earlier one (duplicates: no new scene) and how many had noisy expert actions."""
    from pear.data.hdf5 import describe

    d = describe(file)
    if as_json:
        print_json(d)
        return
    table = Table(title=str(file), show_header=False)
    for key in ("env_id", "episodes", "steps", "mean_length", "demo_success_rate", "attempts", "expert_success_rate",
                "splits", "complete", "uncommitted", "duplicates", "noisy"):
        v = d[key]
        table.add_row(key, f"{v:.3f}" if isinstance(v, float) else str(v))
    out_console.print(table)
    for note in d["notes"]:
        err_console.print(f"note: {note}")


@dataset_app.command("validate")
def validate_cmd(
    file: Path = typer.Argument(..., help="Demo file (HDF5) to check."),
    as_json: bool = typer.Option(False, "--json", help="Print the full report as JSON."),
) -> None:
    """Exit 0 only if the file is consistent: structure, attributes, shapes (also against the env the file
    names, where it is installed), dtypes, no NaN/inf, counters, masks.

    A file left by an interrupted `pear collect` is consistent (every committed episode intact) and passes,
    with a note; resume it with `pear collect ... --resume`. Demos that repeat the configuration of an
    earlier demo are noted. A failing file gets one `error:` line (--json: the full report on stdout).
    """
    from pear.data.hdf5 import validate

    report = validate(file)
    if as_json:
        print_json({"ok": report.ok, "errors": report.errors, "notes": report.notes,
                    "info": report.info.to_dict() if report.info else None})
    elif report.ok:
        for note in report.notes:
            err_console.print(f"note: {note}")
        err_console.print(f"ok: {file}: {report.info.episodes} demos, {report.info.steps} steps")
    if not report.ok:
        raise DataError(f"{file}: {report.errors[0]} ({len(report.errors)} problem(s))")


@dataset_app.command("convert")
def convert(
    src: Path = typer.Argument(..., help="An HDF5 demo file (to lerobot / minari) or a LeRobot dataset folder "
                               "(to hdf5)."),
    to: str = typer.Option(..., "--to", help="Target format: lerobot, minari or hdf5."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Target \\[default: lerobot: FILE_lerobot/ beside the "
                                       "file; minari: MINARI_DATASETS_PATH or ~/.minari/datasets; hdf5: DIR.h5]."),
    dataset_id: Optional[str] = typer.Option(None, "--id", help="LeRobot repo_id \\[default: pear/<env>] or Minari "
                                             "dataset id \\[default: pear/<env>/expert-v0]."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing target."),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON (no progress bar)."),
) -> None:
    """Convert demos: HDF5 -> LeRobot v3.0 or Minari, and LeRobot -> HDF5.

    LeRobot runs in its own Python >= 3.12 venv (scripts/install_lerobot.sh); Minari needs pear-hrl\\[minari].
    The target appears only when complete: an interrupted conversion leaves nothing there.
    """
    from pear.data.formats import EXPORT_FORMATS

    if to not in (*EXPORT_FORMATS, "hdf5"):
        raise UsageError(f"--to must be lerobot, minari or hdf5, got {to!r}")
    if not src.exists():
        raise UsageError(f"no such file or folder: {src}")
    if (to == "hdf5") != src.is_dir():
        raise UsageError(f"--to {to} reads {'a LeRobot dataset folder' if to == 'hdf5' else 'an HDF5 demo file'}, "
                         f"got {src}")
    summary = export_with_progress(src, to, out, overwrite=overwrite, dataset_id=dataset_id, show=not as_json)
    if as_json:
        print_json(summary)
        return
    table = Table(title=f"{src} -> {to}", show_header=False)
    for key, value in summary.items():
        table.add_row(key, str(value))
    out_console.print(table)
