"""`pear report`: plots, tables and a page over run folders: success curves (mean and range over seeds),
final-success tables with rliable's IQM and stratified-bootstrap confidence intervals, performance profiles
over tasks, non-stationarity and subgoals-per-demo curves, ablation figures, subgoal pictures, and
``index.html`` that shows them all. The parts import one way: runs (report_runs), aggregates and tables
(report_stats), figures (report_figures), the page (report_page), and this module, which builds the folder.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Iterable

from pear.outputs import atomic_output, check_output
from pear.workflows.report_figures import (page_colours, plot_ablations, plot_curves, plot_demo_segments, plot_intervals,
                                           plot_profiles, plot_relabel, subgoal_picture)
from pear.workflows.report_page import write_page
from pear.workflows.report_runs import find_runs, group
from pear.workflows.report_stats import (findings, improvement, markdown_table, summary, table_algo_by_env, table_by_env,
                                         table_cuts, table_grid, table_headline, table_relabel, task_aggregates)


#: what each figure of the report shows, and which of the paper's figures it corresponds to
CAPTIONS = {
    "test_success": "Success rate on held-out test configurations over training: mean line and min-max band "
                    "over seeds, the last point the final evaluation, the legend each curve's seeds and end "
                    "value (the paper's \"Success rate comparison\" figure, which also shows mean and range "
                    "over seeds).",
    "nonstationarity": "Mean distance between each subgoal the high level proposed and the achieved goal c steps "
                       "later, on the test configurations, over training, in the env's goal space (metres for the "
                       "maze, the Fetch tasks and the rope's link positions; kitchen: joint and object positions) "
                       "(the paper's \"Non-stationarity metric comparison\" figure).",
    "relabel": "Subgoals per demo in the subgoal dataset D_g at each re-population over training (mean over the "
               "demos; mean line and min-max band over seeds): a line that falls means the low level's critic "
               "finds longer segments reachable as it learns; 1 is one segment per demo.",
    "segments": "Demo 0's achieved goals (its two widest coordinates), cut into segments (one colour each) at the "
                "first, two middle and the last re-population of D_g; crosses mark the subgoals in order.",
    "intervals": "IQM and mean of the final test success over every (seed, env) run per method, with rliable's "
                 "stratified-bootstrap 95% confidence intervals: PEAR's cuts (every method where there are none) "
                 "on the paper's envs where each has three seeds or more.",
    "profiles": "Performance profiles (rliable) of the same methods on the same envs: the fraction of runs, over "
                "every seed and env, whose final test success exceeds tau, with stratified-bootstrap 95% bands; a "
                "curve above another is better on more tasks.",
    "subgoals": "Subgoals the high level proposes on one test configuration at the start, middle and end of "
                "training (the paper's \"Subgoal evolution\" figure): goal red, start yellow, subgoals in the "
                "order proposed (light to dark blue), where the low level got after c steps green; the arm is "
                "hidden.",
}


def build_report(roots: Iterable[str | Path], out_dir: str | Path, *, overwrite: bool = False,
                 subgoals: dict[str, Any] | None = None) -> dict[str, Any]:
    """Everything `pear report` writes: curves, ablation figures, rliable's figures, summary.json (with the run
    folders, relative to the report, so that its tables can be checked against them), summary.md, the findings
    and tables the READMEs embed, index.html and (``subgoals``: the keyword arguments of
    :func:`subgoal_picture` but run and output) a subgoal picture of every run with a checkpoint.

    The folder is one output (pear.outputs): refused if it exists (unless ``overwrite``) or holds one of the
    run folders, built under a temporary name and renamed into place when complete; with ``overwrite`` the
    report's files replace their namesakes in the existing folder, whose other files (other reports, older
    pictures) stay. The paths returned are the final ones."""

    roots = [Path(r) for r in roots]
    out_dir = Path(out_dir)
    check_output(out_dir, overwrite=overwrite, inputs=roots, kind="dir")
    runs = find_runs(roots)
    # one colour per method name for every figure of the page
    colours = page_colours([members[0].method for members in group(runs).values()])
    with atomic_output(out_dir, overwrite=overwrite, inputs=roots, kind="dir", merge=True) as tmp:
        tmp.mkdir()
        # (section, path, caption): a section is an env, or "" for the figures over all envs
        figures: list[tuple[str, Path, str]] = [(e, f, CAPTIONS["test_success"]) for e, f in plot_curves(runs, tmp, colours)]
        if any(r.get("nonstationarity") is not None for run in runs for r in run.rows):
            figures += [(e, f, CAPTIONS["nonstationarity"])
                        for e, f in plot_curves(runs, tmp, colours, "nonstationarity")]
        figures += [(e, f, CAPTIONS["relabel"]) for e, f in plot_relabel(runs, tmp, colours)]
        figures += [(e, f, CAPTIONS["segments"]) for e, f in plot_demo_segments(runs, tmp)]
        for made, caption in ((plot_intervals(runs, tmp, colours), CAPTIONS["intervals"]),
                              (plot_profiles(runs, tmp, colours), CAPTIONS["profiles"])):
            if made is not None:
                figures.append(("", made, caption))
        ablations = plot_ablations(runs, tmp, colours)
        rows, aggregates, better = summary(runs), task_aggregates(runs), improvement(runs)
        folders = [os.path.relpath(r.path, out_dir) for r in runs]
        (tmp / "summary.json").write_text(json.dumps({"rows": rows, "aggregates": aggregates,
                                                      "probability_of_improvement": better, "runs": folders}, indent=2))
        tables = {"summary.md": markdown_table(rows), "table_grid.md": table_grid(rows),
                  "table_by_env.md": table_by_env(rows), "table_algo_by_env.md": table_algo_by_env(rows),
                  "table_headline.md": table_headline(rows), "table_cuts.md": table_cuts(rows),
                  "findings.md": findings(rows)}
        for name, text in tables.items():
            (tmp / name).write_text(text)
        relabel = table_relabel(runs)
        if relabel:
            (tmp / "table_relabel.md").write_text(relabel)
        pictures = []
        if subgoals is not None:
            for r in runs:
                if (r.path / "checkpoint.pt").exists():
                    name = f"subgoals_{r.env}_{r.algo}_s{r.seed}.png"
                    pictures.append(subgoal_picture(r.path, tmp / name, **subgoals))
        write_page(tmp / "index.html", runs, rows, aggregates, figures, ablations, colours,
                   [(Path(p["picture"]), CAPTIONS["subgoals"], p) for p in pictures], title=out_dir.name,
                   run_paths_from=out_dir, improvement=better)
    final = lambda p: str(out_dir / Path(p).name)  # noqa: E731 (the temporary folder is renamed into place)
    for p in pictures:
        p["picture"] = final(p["picture"])
    result = {"runs": len(runs), "summary": rows, "aggregates": aggregates,
              "figures": [final(f) for _, f, _ in figures] + [final(a["path"]) for a in ablations]
                         + [p["picture"] for p in pictures],
              "tables": [final("summary.json")] + [final(name) for name in tables]
                        + ([final("table_relabel.md")] if relabel else []),
              "page": final("index.html")}
    if subgoals is not None:
        result["subgoal_pictures"] = pictures
    return result
