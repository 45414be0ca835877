"""Aggregates over runs and the tables made of them: final success per (env, algorithm) over seeds with
rliable's IQM and stratified-bootstrap confidence interval, aggregates over envs, and the markdown tables."""

from __future__ import annotations

from typing import Any

import numpy as np

from pear.workflows.report_runs import PAPER_TRAIN_PROTOCOL, Run, cpu_seconds, group, paper_order, paper_success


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


def summary(runs: list[Run], key: str = "test_success") -> list[dict[str, Any]]:
    """One row per (env, algo): final success mean, min, max, IQM and its 95% bootstrap CI over seeds; the
    same final row's train-split success (the authors' protocol); the paper's number; minutes per run."""
    rows = []
    for (env, algo), members in group(runs).items():
        finals = np.array([r.final(key) for r in members])
        point, lo, hi = iqm_ci(finals)
        train = [r.final("train_success") for r in members if any("train_success" in row for row in r.rows)]
        walls = np.array([r.rows[-1].get("wall_time", np.nan) for r in members], dtype=float)
        rows.append({
            "env": env, "algo": algo, "seeds": [r.seed for r in members], "n": len(members), "metric": key,
            "mean": float(finals.mean()), "min": float(finals.min()), "max": float(finals.max()),
            "iqm": point, "iqm_ci95": [lo, hi],
            "train_mean": float(np.mean(train)) if train else None,
            "train_min": float(np.min(train)) if train else None, "train_max": float(np.max(train)) if train else None,
            "paper": paper_success(env, algo), "paper_protocol": "train" if env in PAPER_TRAIN_PROTOCOL else "test",
            "env_steps": int(max(r.rows[-1].get("env_steps", 0) for r in members)),
            "wall_time_s": float(np.mean(walls)), "wall_time_max_s": float(np.max(walls)),
            "cpu_time_s": _mean_or_none([cpu_seconds(r) for r in members]),
        })
    return rows


def _mean_or_none(values: list[float | None]) -> float | None:
    return float(np.mean(values)) if values and all(v is not None for v in values) else None


def task_aggregates(runs: list[Run], key: str = "test_success") -> list[dict[str, Any]]:
    """Per algorithm with runs on two or more envs: IQM over all (seed, env) final scores with its
    stratified-bootstrap 95% CI (rliable), on the seeds every one of those envs has."""
    by_algo: dict[str, dict[str, dict[int, float]]] = {}
    for (env, algo), members in group(runs).items():
        by_algo.setdefault(algo, {})[env] = {r.seed: r.final(key) for r in members}
    out = []
    for algo, envs in sorted(by_algo.items()):
        seeds = sorted(set.intersection(*(set(v) for v in envs.values())))
        if len(envs) < 2 or not seeds:
            continue
        names = sorted(envs)
        scores = np.array([[envs[e][s] for e in names] for s in seeds])
        point, lo, hi = iqm_ci(scores)
        out.append({"algo": algo, "envs": names, "seeds": seeds, "metric": key, "iqm": point, "iqm_ci95": [lo, hi],
                    "mean": float(scores.mean())})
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


def markdown_table(rows: list[dict[str, Any]]) -> str:
    """The final-success table: test mean (min–max) and IQM over seeds, train mean, the paper's number (†:
    the paper's is train success), env steps and minutes per run (mean; max)."""
    lines = ["| env | algo | seeds | test mean (min–max) | IQM [95% CI] | train mean | paper | env steps | min/run (max) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        paper = _paper_text(r)
        minutes = f"{_num(r.get('wall_time_s', np.nan) / 60, '.1f')} ({_num(r.get('wall_time_max_s', np.nan) / 60, '.1f')})"
        lines.append(f"| {r['env']} | {r['algo']} | {r['n']} | {r['mean']:.2f} ({r['min']:.2f}–{r['max']:.2f}) | "
                     f"{r['iqm']:.2f} [{r['iqm_ci95'][0]:.2f}, {r['iqm_ci95'][1]:.2f}] | {_num(r.get('train_mean'))} | "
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
            parts.append(f"{r['mean']:.2f} ({r['min']:.2f}–{r['max']:.2f}), n={r['n']} | {_num(r.get('train_mean'))} | "
                         f"{_paper_text(r)} | {_num(r.get('wall_time_s', np.nan) / 60, '.1f')}")
        lines.append(f"| {env} | " + " | ".join(parts) + " |")
    return "\n".join(lines) + "\n"


def table_algo_by_env(rows: list[dict[str, Any]]) -> str:
    """The comparison layout, narrow enough for many algorithms: one line per algorithm, one column per
    env, each cell the test mean (min–max) over n seeds and the paper's number in brackets (†: train)."""
    algos, envs, cell = _grid(rows)
    lines = ["| algo | " + " | ".join(envs) + " |", "|---|" + "---|" * len(envs)]
    for a in algos:
        parts = []
        for env in envs:
            r = cell.get((env, a))
            if r is None:
                parts.append("–")
                continue
            spread = f" ({r['min']:.2f}–{r['max']:.2f}) ×{r['n']}" if r["n"] > 1 else " ×1"
            paper = "" if r.get("paper") is None else f" [{_paper_text(r)}]"
            parts.append(f"{r['mean']:.2f}{spread}{paper}")
        lines.append(f"| {a} | " + " | ".join(parts) + " |")
    return "\n".join(lines) + "\n"
