"""Aggregates over runs and the tables made of them: final success per (env, algorithm) over seeds with
rliable's IQM and stratified-bootstrap confidence interval, aggregates over envs, and the markdown tables."""

from __future__ import annotations

from typing import Any

import numpy as np

from pear.workflows.report_runs import (PAPER_TRAIN_PROTOCOL, Run, cpu_seconds, group, paper_order, paper_success,
                                       relabel_entries, repeats)


def iqm(values: np.ndarray) -> float:
    """Interquartile mean of runs' scores: the mean of the middle 50% (rliable's aggregate)."""
    from rliable import metrics

    return float(metrics.aggregate_iqm(np.asarray(values, dtype=float).reshape(-1, 1)))


def iqm_ci(scores: np.ndarray, reps: int = 2000, seed: int = 0) -> tuple[float, float, float]:
    """(IQM, 95% CI low, high) of a (runs, tasks) score matrix, by rliable's stratified bootstrap (runs
    resampled within each task)."""
    from rliable import library as rly
    from rliable import metrics

    scores = np.asarray(scores, dtype=float)
    scores = scores.reshape(-1, 1) if scores.ndim == 1 else scores
    np.random.seed(seed)  # rliable draws from numpy's global generator: the same CI on every report
    point, ci = rly.get_interval_estimates({"x": scores}, lambda x: np.array([metrics.aggregate_iqm(x)]), reps=reps)
    return float(point["x"][0]), float(ci["x"][0, 0]), float(ci["x"][1, 0])


#: the fewest seeds an IQM and its bootstrap interval are given for: below it they repeat mean (min–max)
MIN_SEEDS_CI = 3


def summary(runs: list[Run], key: str = "test_success") -> list[dict[str, Any]]:
    """One row per (env, algo): final success mean, min, max over seeds, with IQM and its 95% bootstrap CI
    where there are MIN_SEEDS_CI seeds or more (else None); the same final row's train-split success (the
    authors' protocol); the paper's number; minutes per run; the folders that repeat a counted config and
    seed (``repeats``: counted once)."""
    rows = []
    again = repeats(runs)
    for (env, algo), members in group(runs).items():
        finals = np.array([r.final(key) for r in members])
        point, lo, hi = iqm_ci(finals) if len(finals) >= MIN_SEEDS_CI else (None, None, None)
        train = [r.final("train_success") for r in members if any("train_success" in row for row in r.rows)]
        walls = np.array([r.rows[-1].get("wall_time", np.nan) for r in members], dtype=float)
        rows.append({
            "env": env, "algo": algo, "seeds": [r.seed for r in members], "n": len(members), "metric": key,
            "mean": float(finals.mean()), "min": float(finals.min()), "max": float(finals.max()),
            "iqm": point, "iqm_ci95": None if point is None else [lo, hi],
            "repeats": [str(path) for _, _, path in again.get((env, algo), [])],
            "subgoals_per_demo": _mean_or_none([_last_subgoals(r) for r in members]),
            "train_mean": float(np.mean(train)) if train else None,
            "train_min": float(np.min(train)) if train else None, "train_max": float(np.max(train)) if train else None,
            "paper": paper_success(env, algo), "paper_protocol": "train" if env in PAPER_TRAIN_PROTOCOL else "test",
            "env_steps": int(max(r.rows[-1].get("env_steps", 0) for r in members)),
            "wall_time_s": float(np.mean(walls)), "wall_time_max_s": float(np.max(walls)),
            "cpu_time_s": _mean_or_none([cpu_seconds(r) for r in members]),
        })
    return rows


def _last_subgoals(run: Run) -> float | None:
    """Mean subgoals per demo at the run's last re-population of D_g (None for runs that did not log it)."""
    entries = relabel_entries(run)
    return float(entries[-1]["subgoals_mean"]) if entries else None


def _mean_or_none(values: list[float | None]) -> float | None:
    return float(np.mean(values)) if values and all(v is not None for v in values) else None


def final_scores(runs: list[Run], key: str = "test_success") -> dict[str, dict[str, dict[int, float]]]:
    """algo -> env -> seed -> final score, each config and seed once (:func:`group`)."""
    by_algo: dict[str, dict[str, dict[int, float]]] = {}
    for (env, algo), members in group(runs).items():
        by_algo.setdefault(algo, {})[env] = {r.seed: r.final(key) for r in members}
    return by_algo


def score_matrices(runs: list[Run], key: str = "test_success") -> dict[str, tuple[list[str], list[int], np.ndarray]]:
    """Per algorithm with runs on two or more envs, in the paper's order: its envs, the seeds every one of them
    has, and the (seeds, envs) matrix of final scores (rliable's layout)."""
    out = {}
    for algo, envs in sorted(final_scores(runs, key).items(), key=lambda kv: paper_order(kv[0])):
        seeds = sorted(set.intersection(*(set(v) for v in envs.values())))
        if len(envs) < 2 or not seeds:
            continue
        names = sorted(envs, key=paper_order)
        out[algo] = (names, seeds, np.array([[envs[e][s] for e in names] for s in seeds]))
    return out


def task_aggregates(runs: list[Run], key: str = "test_success") -> list[dict[str, Any]]:
    """Per algorithm with runs on two or more envs: the mean over all (seed, env) final scores, on the seeds
    every one of those envs has, and with MIN_SEEDS_CI such seeds or more the IQM with its
    stratified-bootstrap 95% CI (rliable; else None)."""
    out = []
    for algo, (names, seeds, scores) in score_matrices(runs, key).items():
        point, lo, hi = iqm_ci(scores) if len(seeds) >= MIN_SEEDS_CI else (None, None, None)
        out.append({"algo": algo, "envs": names, "seeds": seeds, "metric": key, "iqm": point,
                    "iqm_ci95": None if point is None else [lo, hi], "mean": float(scores.mean())})
    return out


def aligned(members: list[Run], key: str) -> tuple[np.ndarray, np.ndarray]:
    """Curves of several seeds on their common step grid: (steps, values[seed, step])."""
    series = [m.series(key) for m in members]
    common = sorted(set.intersection(*(set(s[0].tolist()) for s in series))) if series else []
    if not common:
        return np.array([]), np.zeros((len(series), 0))
    steps = np.array(common)
    vals = np.stack([np.interp(steps, x, y) for x, y in series])
    return steps, vals


def _num(v: float | None, fmt: str = ".2f") -> str:
    return "–" if v is None or not np.isfinite(v) else format(v, fmt)


def _paper_text(r: dict[str, Any]) -> str:
    """A row's paper number, † where the paper's is train success; – where the paper has none."""
    return _num(r.get("paper")) + (" †" if r.get("paper") is not None and r.get("paper_protocol") == "train" else "")


def _grid(rows: list[dict[str, Any]]) -> tuple[list[str], list[str], dict[tuple[str, str], dict[str, Any]]]:
    """The algorithms and envs of the summary rows in the paper's order, and each (env, algo) row."""
    algos = sorted(dict.fromkeys(r["algo"] for r in rows), key=paper_order)
    envs = sorted(dict.fromkeys(r["env"] for r in rows), key=paper_order)
    return algos, envs, {(r["env"], r["algo"]): r for r in rows}


def spread(r: dict[str, Any]) -> str:
    """A row's mean with its range over seeds, or ×1 for a single seed (a range of one is no range)."""
    return f"{r['mean']:.2f} ({r['min']:.2f}–{r['max']:.2f}) ×{r['n']}" if r["n"] > 1 else f"{r['mean']:.2f} ×1"


def _iqm_text(r: dict[str, Any]) -> str:
    return "–" if r.get("iqm") is None else f"{r['iqm']:.2f} [{r['iqm_ci95'][0]:.2f}, {r['iqm_ci95'][1]:.2f}]"


def markdown_table(rows: list[dict[str, Any]]) -> str:
    """The final-success table: test mean (min–max) and IQM over seeds, train mean, the paper's number (†:
    the paper's is train success), env steps and minutes per run (mean; max)."""
    lines = ["| env | algo | seeds | test mean (min–max) | IQM [95% CI] | train mean | paper | env steps | min/run (max) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        paper = _paper_text(r)
        minutes = f"{_num(r.get('wall_time_s', np.nan) / 60, '.1f')} ({_num(r.get('wall_time_max_s', np.nan) / 60, '.1f')})"
        lines.append(f"| {r['env']} | {r['algo']} | {r['n']} | {spread(r)} | {_iqm_text(r)} | {_num(r.get('train_mean'))} | "
                     f"{paper} | {r['env_steps']:,} | {minutes} |")
    return "\n".join(lines) + "\n"


def table_by_env(rows: list[dict[str, Any]]) -> str:
    """The paper's table layout: one line per env, per algorithm its test mean (min–max), train mean, the
    paper's number (†: train success) and minutes per run; envs and algorithms in the paper's order."""
    algos, envs, cell = _grid(rows)
    head = "| env | " + " | ".join(f"{a}: test mean (min–max) | train | paper | min/run" for a in algos) + " |"
    lines = [head, "|---|" + "---|---|---|---|" * len(algos)]
    for env in envs:
        parts = []
        for a in algos:
            r = cell.get((env, a))
            if r is None:
                parts.append("– | – | – | –")
                continue
            parts.append(f"{spread(r)} | {_num(r.get('train_mean'))} | "
                         f"{_paper_text(r)} | {_num(r.get('wall_time_s', np.nan) / 60, '.1f')}")
        lines.append(f"| {env} | " + " | ".join(parts) + " |")
    return "\n".join(lines) + "\n"


def table_algo_by_env(rows: list[dict[str, Any]]) -> str:
    """The comparison layout, narrow enough for many algorithms: one line per algorithm, one column per
    env, each cell the test mean (min–max) over n seeds and the paper's number in brackets (†: train); on
    an env whose paper number is train success, also the train mean, the like-for-like figure."""
    algos, envs, cell = _grid(rows)
    lines = ["| algo | " + " | ".join(envs) + " |", "|---|" + "---|" * len(envs)]
    for a in algos:
        parts = []
        for env in envs:
            r = cell.get((env, a))
            if r is None:
                parts.append("–")
                continue
            paper = "" if r.get("paper") is None else f" [{_paper_text(r)}]"
            train = f"; train {_num(r.get('train_mean'))}" if r.get("paper_protocol") == "train" else ""
            parts.append(f"{spread(r)}{train}{paper}")
        lines.append(f"| {a} | " + " | ".join(parts) + " |")
    return "\n".join(lines) + "\n"


def grid(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The env × method grid of a page: per cell the summary row, the difference to the paper's number and
    whether its range over seeds overlaps the best cell's of that env (``best``: bold); an average row over
    the envs every method run on more than one env ran (None where no env has them all; a method run on one
    env only has no average)."""
    algos, envs, cell = _grid(rows)
    cells: dict[tuple[str, str], dict[str, Any]] = {}
    for env in envs:
        present = [cell[(env, a)] for a in algos if (env, a) in cell]
        top = max(present, key=lambda r: r["mean"])
        for r in present:
            diff = None if r.get("paper") is None else r["mean"] - r["paper"]
            cells[(env, r["algo"])] = {**r, "diff": diff, "best": r["max"] >= top["min"]}
    # a method run on one env only (a diagnostic) must not shrink the average to that env: it gets none
    broad = [a for a in algos if sum((e, a) in cell for e in envs) > 1] or algos
    common = [e for e in envs if all((e, a) in cell for a in broad)]
    average = None
    if common and len(algos) > 1:
        average = {"envs": common, "mean": {a: float(np.mean([cell[(e, a)]["mean"] for e in common]))
                                            if all((e, a) in cell for e in common) else None for a in algos}}
    return {"algos": algos, "envs": envs, "cells": cells, "average": average}


def table_grid(rows: list[dict[str, Any]]) -> str:
    """:func:`grid` as markdown: one line per env, one column per method; each cell the test mean (min–max)
    ×seeds, the paper's number and the difference, and the subgoals per demo of the last re-population where
    the runs logged it; bold where the range overlaps the env's best."""
    g = grid(rows)
    lines = ["| env | " + " | ".join(g["algos"]) + " |", "|---|" + "---|" * len(g["algos"])]
    for env in g["envs"]:
        parts = []
        for a in g["algos"]:
            c = g["cells"].get((env, a))
            if c is None:
                parts.append("–")
                continue
            text = spread(c) + ("" if c.get("paper") is None else f"; paper {_paper_text(c)} ({c['diff']:+.2f})")
            if c.get("subgoals_per_demo") is not None:
                text += f"; {c['subgoals_per_demo']:.1f} subgoals/demo"
            parts.append(f"**{text}**" if c["best"] else text)
        lines.append(f"| {env} | " + " | ".join(parts) + " |")
    if g["average"]:
        lines.append(f"| average ({', '.join(g['average']['envs'])}) | "
                     + " | ".join("–" if g["average"]["mean"][a] is None else f"{g['average']['mean'][a]:.2f}"
                                  for a in g["algos"]) + " |")
    return "\n".join(lines) + "\n"


#: the labels whose probability of improving on every other method a report gives
PEAR_LABELS = ("pear-irl", "pear-bc")


def improvement(runs: list[Run], key: str = "test_success", reps: int = 2000) -> list[dict[str, Any]]:
    """rliable's probability of improvement P(X > Y) of each PEAR method X over every other method Y, with
    its stratified-bootstrap 95% CI, over the envs where both have MIN_SEEDS_CI seeds or more (the seeds each
    has on all of those envs); pairs without such an env are left out."""
    from rliable import library as rly
    from rliable import metrics

    by = final_scores(runs, key)

    def matrix(algo: str, envs: list[str]) -> np.ndarray | None:
        seeds = sorted(set.intersection(*(set(by[algo][e]) for e in envs)))
        return np.array([[by[algo][e][s] for e in envs] for s in seeds]) if len(seeds) >= MIN_SEEDS_CI else None

    out = []
    for x in [a for a in PEAR_LABELS if a in by]:
        for y in sorted(by, key=paper_order):
            if y == x or (y in PEAR_LABELS and PEAR_LABELS.index(y) < PEAR_LABELS.index(x)):  # each pair once
                continue
            envs = sorted((e for e in by[x] if e in by[y] and len(by[x][e]) >= MIN_SEEDS_CI
                           and len(by[y][e]) >= MIN_SEEDS_CI), key=paper_order)
            mx, my = (matrix(x, envs), matrix(y, envs)) if envs else (None, None)
            if mx is None or my is None:
                continue
            np.random.seed(0)
            point, ci = rly.get_interval_estimates({"p": (mx, my)}, lambda a, b: np.array([metrics.probability_of_improvement(a, b)]),
                                                   reps=reps)
            out.append({"x": x, "y": y, "envs": envs, "seeds_x": len(mx), "seeds_y": len(my),
                        "probability": float(point["p"][0]), "ci95": [float(ci["p"][0, 0]), float(ci["p"][1, 0])]})
    return out


def chosen_entries(entries: list[dict[str, Any]], n: int = 4) -> list[dict[str, Any]]:
    """The first and last re-population of D_g and n-2 evenly between (all of them when there are n or fewer)."""
    if len(entries) <= n:
        return entries
    return [entries[round(i)] for i in np.linspace(0, len(entries) - 1, n)]


def table_relabel(runs: list[Run]) -> str:
    """What the relabeler did in each run that logged it: at its first, two middle and last re-population,
    subgoals per demo (mean, min-max), mean segment length and the share of segments the threshold ended
    (the rest ended at the demo's end or the cap); "" when no run logged it."""
    lines = []
    for (env, algo), members in group(runs).items():
        for run in members:
            entries = chosen_entries(relabel_entries(run))
            if not entries:
                continue
            cells = [f"{int(e['env_steps']):,}: {e['subgoals_mean']:.1f} ({e['subgoals_min']}–{e['subgoals_max']}), "
                     f"{e['segment_mean']:.0f} steps, {100 * e['ended_threshold']:.0f}%" for e in entries]
            cells += ["–"] * (4 - len(cells))  # fewer re-populations (fixed and single modes cut the demos once)
            lines.append(f"| {env} | {algo} | {run.seed} | " + " | ".join(cells) + " |")
    if not lines:
        return ""
    head = ["| env | method | seed | first | between | between | last |", "|---|---|---|---|---|---|---|"]
    return "\n".join(head + lines) + "\n"
