"""`pear report`: success curves over seeds, final-success tables with IQM and CIs, subgoal pictures."""

from __future__ import annotations

from pathlib import Path

import typer

from pear_cli.common import err_console, out_console, print_json


def register(app: typer.Typer) -> None:
    app.command("report")(report)


def report(
    runs: list[Path] = typer.Argument(..., help="Run folders, or folders containing run folders (searched recursively)."),
    out: Path = typer.Option(Path("results/report"), "--out", "-o", help="Folder for figures and tables."),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
) -> None:
    """Plot test success (mean line, min-max band over seeds) and non-stationarity per env; write
    summary.json / summary.md with final success mean, range and IQM with a 95% bootstrap CI."""
    from pear.report import build_report, markdown_table

    result = build_report(runs, out)
    if as_json:
        print_json(result)
        return
    out_console.print(markdown_table(result["summary"]))
    for f in result["figures"] + result["tables"]:
        err_console.print(f"wrote {f}")
