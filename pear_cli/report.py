"""`pear report`: success curves over seeds, final-success tables with IQM and CIs, subgoal pictures."""

from __future__ import annotations

from pathlib import Path

import typer

from pear.splits import SPLIT_SIZE
from pear_cli.common import err_console, offscreen_gl, out_console, print_json


def register(app: typer.Typer) -> None:
    app.command("report")(report)


def report(
    runs: list[Path] = typer.Argument(..., help="Run folders, or folders containing run folders (searched recursively)."),
    out: Path = typer.Option(Path("results/reports/latest"), "--out", "-o", help="Folder for figures and tables "
                             "(a new one, or an existing one with --overwrite)."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Write into an existing --out folder: the report's "
                                   "files replace their namesakes, other files there stay."),
    subgoals: bool = typer.Option(False, "--subgoals", help="Also draw each run's proposed subgoals on a test "
                                  "scene, one panel per policy snapshot (hierarchical runs with 3-d goals; needs "
                                  "OSMesa); a run without snapshots draws its checkpoint."),
    index: int = typer.Option(0, "--index", min=0, max=SPLIT_SIZE - 1,
                              help="Test configuration used for --subgoals pictures."),
    snapshot_steps: str = typer.Option("", "--snapshot-steps", metavar="S1,S2,...",
                                       help="Env steps of the --subgoals panels, e.g. 10000,30000,50000 (each the "
                                       "first snapshot at or after it); default: start, middle and end of training."),
    width: int = typer.Option(640, "--width", min=1, max=16384, help="Width of each --subgoals panel in pixels."),
    height: int = typer.Option(480, "--height", min=1, max=16384, help="Height of each --subgoals panel in pixels "
                               "(a 40-pixel title row is added)."),
    catalogue: bool = typer.Option(False, "--catalogue", help="Also rewrite index.html of --out's parent "
                                   "folder: a link to every report there with a one-line summary."),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
) -> None:
    """Plot test success (mean line, min-max band over seeds, final evaluation included) and
    non-stationarity per env, subgoals per demo over training and demo 0's segments, rliable's performance
    profiles and aggregate intervals over envs and one figure per ablation axis; write summary.json /
    summary.md (final success mean, range, IQM with a 95% stratified-bootstrap CI from three seeds, train
    success, the paper's number, minutes per run, probability of improvement), findings.md (at most five
    measured sentences), table_headline.md (the paper's envs x PEAR-IRL, PEAR-BC, the best baseline and
    plain BC), table_cuts.md (every cut of PEAR), table_grid.md (env x method), table_by_env.md (the
    paper's layout: a line per env), table_algo_by_env.md (a line per method, a column per env) and
    index.html, a page with the grid first, every figure by env and where each run came from; with --subgoals, a picture per run of the subgoals its high
    level proposes at the start, middle and end of training (the paper's subgoal-evolution figure). The
    --out folder appears only when complete."""
    offscreen_gl()
    from pear.errors import UsageError
    from pear.workflows.report import build_report
    from pear.workflows.report_stats import markdown_table

    try:
        steps = [int(s) for s in snapshot_steps.split(",")] if snapshot_steps.strip() else None
    except ValueError:
        raise UsageError(f"--snapshot-steps takes comma-separated env steps, got {snapshot_steps!r}") from None
    if steps is not None and any(s < 0 for s in steps):
        raise UsageError(f"--snapshot-steps are env steps (>= 0), got {snapshot_steps!r}")
    pictures = {"index": index, "steps": steps, "width": width, "height": height} if subgoals else None
    result = build_report(runs, out, overwrite=overwrite, subgoals=pictures)
    if catalogue:
        from pear.workflows.report_page import write_catalogue

        result["catalogue"] = str(write_catalogue(out.parent))
    if as_json:
        print_json(result)
        return
    out_console.print(markdown_table(result["summary"]))
    for f in result["figures"] + result["tables"] + [result["page"]] + ([result["catalogue"]] if catalogue else []):
        err_console.print(f"wrote {f}")
