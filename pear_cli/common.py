"""Small helpers shared by the CLI modules: stderr console, progress bars, JSON output, --set parsing."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import (BarColumn, MofNCompleteColumn, Progress, ProgressColumn, Task, TextColumn,
                           TimeElapsedColumn, TimeRemainingColumn)
from rich.text import Text


DEVICE_HELP = ("Where the networks run: auto (CUDA when torch sees a GPU, else the CPU), cpu, cuda or cuda:N; "
               "the envs step on the CPU.")
#: progress bars and tables for people go to stderr, so that stdout stays clean for --json pipelines
err_console = Console(stderr=True)
out_console = Console()


class RateColumn(ProgressColumn):
    """Units per second of a task that names its ``unit`` (e.g. env steps), from rich's recent samples."""

    def render(self, task: Task) -> Text:
        unit = task.fields.get("unit")
        if not unit or not task.speed:
            return Text("")
        return Text(f"{task.speed:,.0f} {unit}/s", style="progress.data.speed")


def progress_bar(disable: bool = False) -> Progress:
    """A rich progress bar on stderr (transient; disabled for --json, when asked, and where stderr is no
    terminal: there it would only leave an empty line before an error line): done of total, a note (e.g. the
    last test success), the rate, elapsed time and the estimated time left."""
    return Progress(
        TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[note]}"),
        RateColumn(), TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(), console=err_console,
        transient=True, disable=disable or not err_console.is_terminal,
    )


def print_json(obj: Any) -> None:
    """One JSON document on stdout."""
    sys.stdout.write(json.dumps(obj, indent=2, default=_jsonable) + "\n")


def _jsonable(x: Any) -> Any:
    if hasattr(x, "tolist"):
        return x.tolist()
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")


def offscreen_gl() -> None:
    """Default to OSMesa (CPU) rendering when there is no display; must run before mujoco is imported."""
    if "DISPLAY" not in os.environ:
        os.environ.setdefault("MUJOCO_GL", "osmesa")
        os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])


def export_with_progress(src: Path, fmt: str, out: Path | None = None, *, overwrite: bool = False,
                         dataset_id: str | None = None, show: bool = True) -> dict:
    """:func:`pear.data.formats.export` with a progress bar over episodes (``show``)."""
    from pear.data.formats import default_export_out, export

    with progress_bar(disable=not show) as bar:
        task = bar.add_task(f"{fmt}: {out or default_export_out(src, fmt)}", total=None, note="")
        return export(src, fmt, out, overwrite=overwrite, dataset_id=dataset_id,
                      progress=lambda done, total: bar.update(task, completed=done, total=total, note="episodes"))
