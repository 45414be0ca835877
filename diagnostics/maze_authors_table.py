"""The authors' maze (pear/Maze-v1) at the paper's 473k env steps, as results/README.md shows it: one row per
method with both protocols, its own curve at 150k and 300k, the paper's number and the authors' curve; the
low level's full-episode copy on and off; the level swap. Written from the run folders and the diagnostics'
JSONs, never typed in. Usage:

    python diagnostics/maze_authors_table.py [--runs results/maze-authors]
        [--diagnostics results/diagnostics/maze-authors] [--out results/diagnostics/maze-authors/table.md]

Held-out: the final evaluation on 100 test layouts, which no training episode saw. Train: the authors'
protocol, the deterministic actor on the 100 train layouts after training (``train100_RUN.json`` from
``bash diagnostics/authors_protocol.sh``). At 150k and 300k: the run's own evaluation grid there (30 test
and 10 train layouts).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from pear.learn.run_folder import CONFIG, atomic_write_text, read_json
from pear.workflows.report_runs import Run, load_run, paper_order, paper_success

#: the authors' maze curve (Utsavz/CRISP ``figs/maze_reset_success_rate.png``, the follow-up method's labels),
#: read by eye (about ±0.03) at 150k and at its end, 473k env steps: median over seeds of a running mean of 5
#: deterministic episodes per epoch on training layouts
AUTHORS_CURVE: dict[str, tuple[float, float]] = {
    "pear-irl": (0.45, 0.80), "pear-bc": (0.43, 0.57), "raps": (0.70, 0.87), "hac": (0.18, 0.69),
    "rpl": (0.20, 0.51), "flat": (0.0, 0.0), "bc": (0.0, 0.0), "hier": (0.0, 0.0), "hier-neg": (0.0, 0.0),
    "dac": (0.0, 0.0)}

PAPER_STEPS = 473_000
#: the maze suites' variants besides the full-episode copy (their runs stay out of the copy's arms)
OTHER_VARIANTS = ("preset", "norm_goals")


def cell(values: list[float]) -> str:
    """mean (min–max) ×n; one run: its value ×1; none: –."""
    if not values:
        return "–"
    if len(values) == 1:
        return f"{values[0]:.2f} ×1"
    return f"{np.mean(values):.2f} ({min(values):.2f}–{max(values):.2f}) ×{len(values)}"


def at(run: Run, steps: int, key: str) -> float | None:
    """The run's ``key`` at the first evaluation at or after ``steps`` env steps (None where it has none)."""
    rows = [r for r in run.rows if r["env_steps"] >= steps and r.get(key) is not None]
    return float(rows[0][key]) if rows else None


def final_train100(run: Run) -> float | None:
    """The final row's success on the train layouts where it holds 100 of them (runs made with
    ``final_eval_train_episodes``); None for older runs, which need diagnostics/authors_protocol.sh."""
    last = run.rows[-1]
    if last.get("final") and last.get("train_episodes", 0) >= 100 and last.get("train_success") is not None:
        return float(last["train_success"])
    return None


def train100(diag: Path, run: Run) -> float | None:
    """Success on the 100 train layouts: the run's final row where it holds them, else ``train100_RUN.json``."""
    own = final_train100(run)
    if own is not None:
        return own
    path = diag / f"train100_{run.path.name}.json"
    return float(json.loads(path.read_text())["success"]) if path.exists() else None


def values(runs: list[Run], get) -> list[float]:
    return [v for v in (get(r) for r in runs) if v is not None]


def main_table(runs: list[Run], diag: Path) -> str:
    """Each method at 473k (runs that reached it), both protocols, and its own curve at 150k and 300k."""
    groups: dict[str, list[Run]] = {}
    for r in runs:
        if r.rows[-1]["env_steps"] >= PAPER_STEPS and r.rows[-1].get("final"):
            groups.setdefault(r.algo, []).append(r)
    # the grid's layouts per evaluation: 30 held-out and 10 train in the cpu preset, 50 and 20 in the paper's
    lines = ["| method | held-out test, 100 layouts | train, 100 layouts (the authors' protocol) | ours at 150k: "
             "held-out / train (the grid) | ours at 300k: held-out / train (the grid) | paper | the authors' curve "
             "at 150k / 473k |", "|---|---|---|---|---|---|---|"]
    for label in sorted(groups, key=paper_order):
        g = sorted(groups[label], key=lambda r: r.seed)
        base = label.split("+")[0]
        early = [f"{cell(values(g, lambda r: at(r, s, 'test_success')))} / "
                 f"{cell(values(g, lambda r: at(r, s, 'train_success')))}" for s in (150_000, 300_000)]
        paper = paper_success(g[0].env, label)
        curve = AUTHORS_CURVE.get(base) if label.split("+")[1:] in ([], ["preset=paper"]) else None
        lines.append(f"| {g[0].method} | {cell([r.final() for r in g])} | {cell(values(g, lambda r: train100(diag, r)))} "
                     f"| {early[0]} | {early[1]} | {'–' if paper is None else f'{paper:.2f}'} | "
                     f"{'–' if curve is None else f'≈{curve[0]:.2f} / ≈{curve[1]:.2f}'} |")
    return "\n".join(lines) + "\n"


def full_episode(r: Run) -> bool:
    """Whether the run's low level took the full-episode copy (the authors' code)."""
    return bool(read_json(r.path / CONFIG).get("replay", {}).get("low_full_episode", False))


def switch_table(runs: list[Run], diag: Path, steps: int = 150_000) -> str:
    """PEAR-IRL with the low level's full-episode copy against without, at ``steps``. At 150k the on arm is
    the 150k runs and the off arm the 473k runs' first 150k (the same config but for the loop's end): success
    at 150k and the mean of the grid up to it (30 held-out layouts an evaluation), train on 10. At 473k both
    arms are 473k runs: the final held-out evaluation (100 layouts), the grid's mean over the whole run, and
    the authors' protocol (100 train layouts)."""
    final = steps >= PAPER_STEPS
    # the cpu preset's PEAR-IRL: not pear-irl-no-margin, nor a run of the maze's other variants
    irl = [r for r in runs if r.algo.split("+")[0] == "pear-irl"
           and not any(f"+{field}=" in r.algo for field in OTHER_VARIANTS)]
    arms = {"on (the authors' code)": [r for r in irl if full_episode(r)
                                       and (r.rows[-1]["env_steps"] >= PAPER_STEPS) == final],
            "off (segments and subgoal rows only)": [r for r in irl if not full_episode(r)
                                                     and r.rows[-1]["env_steps"] >= PAPER_STEPS]}
    k = f"{steps // 1000}k"
    head = (f"held-out at {k} (100) | mean held-out over the whole run's grid | train at {k} (100, the authors' "
            "protocol)") if final else f"held-out at {k} | mean held-out over the grid to {k} | train at {k} (10)"
    lines = [f"| low level's full-episode copy | {head} | seeds |",
             "|---|---|---|---|---|"]
    for name, g in arms.items():
        g = sorted(g, key=lambda r: r.seed)
        grid = [float(np.mean([row["test_success"] for row in r.rows if row["env_steps"] <= steps + 100])) for r in g]
        test = [r.final() for r in g] if final else values(g, lambda r: at(r, steps, "test_success"))
        train = values(g, lambda r: train100(diag, r)) if final else values(g, lambda r: at(r, steps, "train_success"))
        lines.append(f"| {name} | {cell(test)} | {cell(grid)} | {cell(train)} | "
                     f"{', '.join(str(r.seed) for r in g) or '–'} |")
    return "\n".join(lines) + "\n"


def swap_table(diag: Path) -> str:
    """The level swap's modes per run (success, and in brackets the share of subgoals the low level reached)."""
    modes = ("agent", "expert-subgoals", "goal-subgoals", "expert")
    lines = [f"| run | {' | '.join(modes)} |", "|---" * (len(modes) + 1) + "|"]
    for path in sorted(diag.glob("level_swap_*.json")):
        run = path.stem.removeprefix("level_swap_")
        results = {}
        for p in (path, diag / f"goal_subgoals_{run}.json"):
            if p.exists():
                results.update({r["mode"]: r for r in json.loads(p.read_text())["results"]})

        def show(m: str) -> str:
            r = results.get(m)
            if r is None:
                return "–"
            reached = r.get("subgoal_reached")
            return f"{r['success']:.2f}" + ("" if reached is None else f" ({reached:.2f})")
        lines.append(f"| {run} | {' | '.join(show(m) for m in modes)} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=Path, nargs="+", default=[Path("results/maze-authors"), Path("results/maze-goal-norm")],
                        help="folders of gathered run folders (the maze's suites)")
    parser.add_argument("--diagnostics", type=Path, default=Path("results/diagnostics/maze-authors"),
                        help="train100_RUN.json, level_swap_RUN.json and goal_subgoals_RUN.json")
    parser.add_argument("--out", type=Path, default=None, help="write the tables here (default: print them)")
    parser.add_argument("--lacking-train100", nargs="+", metavar="RUN", default=None,
                        help="print instead which of these runs (folders of --runs) lack 100 train layouts in "
                             "their final row")
    args = parser.parse_args()
    if args.lacking_train100 is not None:
        where = {p.parent.name: p.parent for d in args.runs for p in d.glob(f"*/{CONFIG}")}
        print("".join(f"{name}\n" for name in args.lacking_train100
                      if final_train100(load_run(where.get(name, args.runs[0] / name))) is None), end="")
        return
    runs = [load_run(p.parent) for d in args.runs for p in sorted(d.glob(f"*/{CONFIG}"))]
    text = (main_table(runs, args.diagnostics) + "\nThe low level's full-episode copy, PEAR-IRL at 150k:\n\n"
            + switch_table(runs, args.diagnostics) + "\nAnd at 473k:\n\n"
            + switch_table(runs, args.diagnostics, PAPER_STEPS) + "\nLevel swap, 30 held-out layouts at 473k:\n\n" + swap_table(args.diagnostics))
    if args.out is None:
        print(text, end="")
    else:
        atomic_write_text(args.out, text)


if __name__ == "__main__":
    main()
