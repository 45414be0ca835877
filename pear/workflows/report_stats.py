"""Aggregates over runs and the tables made of them: final success per (env, algorithm) over seeds with
rliable's IQM and stratified-bootstrap confidence interval, aggregates over envs, and the markdown tables."""

from __future__ import annotations

from typing import Any

import numpy as np

from pear.workflows.report_runs import (CUT_FIELDS, PAPER_TRAIN_PROTOCOL, Run, cpu_seconds, group, paper_envs, paper_order,
                                       paper_success, relabel_entries, repeats)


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


def mean_ci(values: np.ndarray, reps: int = 2000, seed: int = 0) -> tuple[float, float]:
    """95% CI of the mean of one cell's seeds, by rliable's (stratified, here one-task) percentile bootstrap."""
    from rliable import library as rly
    from rliable import metrics

    np.random.seed(seed)
    _, ci = rly.get_interval_estimates({"x": np.asarray(values, dtype=float).reshape(-1, 1)},
                                       lambda x: np.array([metrics.aggregate_mean(x)]), reps=reps)
    return float(ci["x"][0, 0]), float(ci["x"][1, 0])


#: the fewest seeds an IQM and bootstrap intervals are given for, and a cell may be bold or "best": below it a
#: cell shows its range, in grey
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
        ci = list(mean_ci(finals)) if len(finals) >= MIN_SEEDS_CI else None
        train = [r.final("train_success") for r in members if any("train_success" in row for row in r.rows)]
        walls = np.array([r.rows[-1].get("wall_time", np.nan) for r in members], dtype=float)
        rows.append({
            "env": env, "algo": algo, "method": members[0].method, "seeds": [r.seed for r in members],
            "n": len(members), "metric": key, "mean": float(finals.mean()), "mean_ci95": ci,
            "min": float(finals.min()), "max": float(finals.max()),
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
    """Per algorithm with runs on two or more of the paper's envs at their current versions (:func:`paper_envs`),
    in the paper's order: those envs, the seeds every one of them has, and the (seeds, envs) matrix of final
    scores (rliable's layout)."""
    out = {}
    current = set(paper_envs())
    for algo, envs in sorted(final_scores(runs, key).items(), key=lambda kv: paper_order(kv[0])):
        envs = {e: v for e, v in envs.items() if e in current}
        seeds = sorted(set.intersection(*(set(v) for v in envs.values()))) if len(envs) >= 2 else []
        if not seeds:
            continue
        names = sorted(envs, key=paper_order)
        out[algo] = (names, seeds, np.array([[envs[e][s] for e in names] for s in seeds]))
    return out


def task_aggregates(runs: list[Run], key: str = "test_success") -> list[dict[str, Any]]:
    """Per algorithm with runs on two or more of the paper's current envs: its average (:func:`averages`, the
    one number a page gives per method), and on the seeds every one of those envs has, with MIN_SEEDS_CI such
    seeds or more, the IQM over the (seed, env) runs with its stratified-bootstrap 95% CI (rliable; else None)."""
    out = []
    groups = group(runs)
    for algo, (names, seeds, scores) in score_matrices(runs, key).items():
        point, lo, hi = iqm_ci(scores) if len(seeds) >= MIN_SEEDS_CI else (None, None, None)
        env_means = [np.mean([r.final(key) for r in groups[(e, algo)]]) for e in names]
        out.append({"algo": algo, "method": groups[(names[0], algo)][0].method, "envs": names, "seeds": seeds,
                    "metric": key, "iqm": point, "iqm_ci95": None if point is None else [lo, hi],
                    "mean": float(np.mean(env_means))})
    return out


def comparison(runs: list[Run], key: str = "test_success") -> tuple[dict[str, np.ndarray], list[str]]:
    """The methods of one comparison and their (seeds, envs) score matrices, for the figures over envs: PEAR-IRL
    and PEAR-BC in every cut (every method where there are none), on the paper's current envs where each of
    them has MIN_SEEDS_CI seeds or more, on the seeds all those envs have; ({}, []) with fewer than two envs."""
    by = final_scores(runs, key)
    rows = [{"algo": a} for a in by]
    labels = _pear_cuts(rows) or sorted(by, key=paper_order)
    envs = [e for e in paper_envs() if all(len(by[a].get(e, {})) >= MIN_SEEDS_CI for a in labels)]
    if len(envs) < 2:
        return {}, []
    out = {}
    for a in labels:
        seeds = sorted(set.intersection(*(set(by[a][e]) for e in envs)))
        out[a] = np.array([[by[a][e][s] for e in envs] for s in seeds])
    return out, envs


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
    """A row's mean with its 95% bootstrap CI (three seeds or more), else its range; ×n the seeds."""
    if r.get("mean_ci95"):
        return f"{r['mean']:.2f} [{r['mean_ci95'][0]:.2f}, {r['mean_ci95'][1]:.2f}] ×{r['n']}"
    return f"{r['mean']:.2f}, range {r['min']:.2f}–{r['max']:.2f}, ×{r['n']}" if r["n"] > 1 else f"{r['mean']:.2f} ×1"


def _iqm_text(r: dict[str, Any]) -> str:
    return "–" if r.get("iqm") is None else f"{r['iqm']:.2f} [{r['iqm_ci95'][0]:.2f}, {r['iqm_ci95'][1]:.2f}]"


#: what a cell of the markdown tables holds, said above each of them
CELL_NOTE = ("Final held-out test success: mean [95% bootstrap CI over seeds] ×seeds, (the paper's number; † train "
             "success); with fewer than three seeds, in italics, the range instead of a CI, never bold; bold: the "
             "env's best mean with three seeds or more and every cell whose CI overlaps its. The paper's number "
             "stands beside every cut of PEAR: its text cuts adaptively without a cap, the authors' code, which "
             "made its curves, caps each segment at c steps (window c (authors' code)).")


def md_cell(c: dict[str, Any] | None, paper: bool = True) -> str:
    """One markdown cell of the final-success tables: :func:`spread`, bold or italic as :data:`CELL_NOTE` says,
    then the paper's number in parentheses."""
    if c is None:
        return "–"
    text = spread(c)
    if c.get("best"):
        head, _, tail = text.partition(" ")
        text = f"**{head}** {tail}"
    elif c["n"] < MIN_SEEDS_CI:
        text = f"_{text}_"
    return text + (f" ({_paper_text(c)})" if paper and c.get("paper") is not None else "")


def markdown_table(rows: list[dict[str, Any]]) -> str:
    """The final-success table: test mean [CI] or range and IQM over seeds, train mean, the paper's number (†:
    the paper's is train success), env steps and minutes per run (mean; max)."""
    lines = ["| env | method | seeds | test mean [95% CI] or range | IQM [95% CI] | train mean | paper | env steps | "
             "min/run (max) |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        paper = _paper_text(r)
        minutes = f"{_num(r.get('wall_time_s', np.nan) / 60, '.1f')} ({_num(r.get('wall_time_max_s', np.nan) / 60, '.1f')})"
        lines.append(f"| {r['env']} | {r['method']} | {r['n']} | {spread(r)} | {_iqm_text(r)} | "
                     f"{_num(r.get('train_mean'))} | {paper} | {r['env_steps']:,} | {minutes} |")
    return "\n".join(lines) + "\n"


def table_by_env(rows: list[dict[str, Any]]) -> str:
    """The paper's table layout: one line per env, per method its test cell (:func:`md_cell`), train mean and
    minutes per run; envs and methods in the paper's order."""
    algos, envs, cell = _grid(rows)
    cells = grid(rows)["cells"]
    names = {r["algo"]: r["method"] for r in rows}
    head = "| env | " + " | ".join(f"{names[a]}: test (paper) | train | min/run" for a in algos) + " |"
    lines = [head, "|---|" + "---|---|---|" * len(algos)]
    for env in envs:
        parts = []
        for a in algos:
            r = cell.get((env, a))
            parts.append("– | – | –" if r is None else
                         f"{md_cell(cells[(env, a)])} | {_num(r.get('train_mean'))} | "
                         f"{_num(r.get('wall_time_s', np.nan) / 60, '.1f')}")
        lines.append(f"| {env} | " + " | ".join(parts) + " |")
    return "\n".join(lines) + "\n"


def table_algo_by_env(rows: list[dict[str, Any]]) -> str:
    """The comparison layout, narrow enough for many methods: one line per method, one column per env, each
    cell :func:`md_cell`; on an env whose paper number is train success, also the train mean, the
    like-for-like figure."""
    algos, envs, cell = _grid(rows)
    cells = grid(rows)["cells"]
    names = {r["algo"]: r["method"] for r in rows}
    lines = ["| method | " + " | ".join(envs) + " |", "|---|" + "---|" * len(envs)]
    for a in algos:
        parts = []
        for env in envs:
            r = cells.get((env, a))
            train = f"; train {_num(r.get('train_mean'))}" if r and r.get("paper_protocol") == "train" else ""
            parts.append(md_cell(r) + train if r else "–")
        lines.append(f"| {names[a]} | " + " | ".join(parts) + " |")
    return "\n".join(lines) + "\n"


def averages(rows: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """The one average a page gives per method: the mean of its env means over the paper's envs at their
    current versions (:func:`paper_envs`) that it ran, and which those are; only for a method on two or more
    of them (older versions and env variants are reported apart)."""
    current = paper_envs()
    out = {}
    for a in dict.fromkeys(r["algo"] for r in rows):
        mine = {r["env"]: r["mean"] for r in rows if r["algo"] == a and r["env"] in current}
        if len(mine) >= 2:
            envs = [e for e in current if e in mine]
            out[a] = {"mean": float(np.mean([mine[e] for e in envs])), "envs": envs}
    return out


def _overlap(a: list[float] | None, b: list[float] | None) -> bool:
    return a is not None and b is not None and a[0] <= b[1] and b[0] <= a[1]


def grid(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The env × method grid of a page: per cell the summary row, the difference to the paper's number,
    ``best`` (bold: the env's best mean among cells with MIN_SEEDS_CI seeds or more, and every such cell whose
    95% CI overlaps its) and ``few`` (fewer seeds: grey, never bold); the envs split into the paper's at their
    current versions and the others (older versions, variants); each method's average (:func:`averages`)."""
    algos, envs, cell = _grid(rows)
    cells: dict[tuple[str, str], dict[str, Any]] = {}
    for env in envs:
        present = [cell[(env, a)] for a in algos if (env, a) in cell]
        ranked = [r for r in present if r["n"] >= MIN_SEEDS_CI]
        top = max(ranked, key=lambda r: r["mean"]) if ranked else None
        for r in present:
            diff = None if r.get("paper") is None else r["mean"] - r["paper"]
            best = top is not None and r["n"] >= MIN_SEEDS_CI and (r is top or _overlap(r["mean_ci95"], top["mean_ci95"]))
            cells[(env, r["algo"])] = {**r, "diff": diff, "best": best, "few": r["n"] < MIN_SEEDS_CI}
    current = set(paper_envs())
    return {"algos": algos, "names": {r["algo"]: r["method"] for r in rows}, "envs": envs,
            "current": [e for e in envs if e in current], "others": [e for e in envs if e not in current],
            "cells": cells, "average": (avg := averages(rows)), "paper_envs": paper_envs(),
            "covered": [e for e in paper_envs() if any(e in a["envs"] for a in avg.values())]}


def average_note(g: dict[str, Any]) -> str:
    """Which envs the averages of a grid cover, in words: the paper's at their current versions that have runs
    (a method that ran fewer names its own), and those without any."""
    missing = [e for e in g["paper_envs"] if e not in g["current"]]
    if not g["average"]:
        return "No average: no method ran on two or more of the paper's envs at their current versions"
    return (f"Average over the paper's envs at their current versions: {', '.join(g['covered'])}"
            + (f" ({', '.join(missing)}: no runs of the current version here)" if missing else ""))


def table_grid(rows: list[dict[str, Any]]) -> str:
    """:func:`grid` as markdown: one line per env, one column per method; each cell :func:`md_cell` and the
    subgoals per demo of the last re-population where the runs logged it; then each method's average."""
    g = grid(rows)
    lines = [CELL_NOTE, "", "| env | " + " | ".join(g["names"][a] for a in g["algos"]) + " |",
             "|---|" + "---|" * len(g["algos"])]
    for env in g["current"] + g["others"]:
        parts = []
        for a in g["algos"]:
            c = g["cells"].get((env, a))
            text = md_cell(c)
            if c is not None and c.get("subgoals_per_demo") is not None:
                text += f"; {c['subgoals_per_demo']:.1f} subgoals/demo"
            parts.append(text)
        lines.append(f"| {env} | " + " | ".join(parts) + " |")
    if g["average"]:
        lines.append("| average | " + " | ".join(_average_text(g, a) for a in g["algos"]) + " |")
        lines += ["", f"{average_note(g)}."]
    return "\n".join(lines) + "\n"


def _average_text(g: dict[str, Any], algo: str) -> str:
    """A method's average, with the envs it covers where that is fewer than the paper's."""
    a = g["average"].get(algo)
    if a is None:
        return "–"
    return f"{a['mean']:.2f}" + ("" if a["envs"] == g["covered"] else f" ({', '.join(a['envs'])})")


#: the paper's baselines beside PEAR (plain BC, which the paper has on the rope only, is its own column)
BASELINES = ("rpl", "hac", "raps", "dac", "hier", "hier-neg", "flat")


def _pear_cuts(rows: list[dict[str, Any]]) -> list[str]:
    """The labels that are PEAR-IRL or PEAR-BC with nothing changed but their cut, in the paper's order."""
    return sorted({r["algo"] for r in rows if r["algo"].split("+")[0] in PEAR_LABELS
                   and all(d.split("=", 1)[0] in CUT_FIELDS for d in r["algo"].split("+")[1:])}, key=paper_order)


def table_headline(rows: list[dict[str, Any]]) -> str:
    """The compact table: the paper's envs at their current versions (– where one has no runs yet) × PEAR-IRL
    and PEAR-BC as the preset cuts them, the best of the paper's baselines (named) and plain BC; each cell
    :func:`md_cell`; then each column's average."""
    g = grid(rows)
    cols = [a for a in ("pear-irl", "pear-bc") if a in g["algos"]]
    head = [g["names"][a] + " (paper)" for a in cols] + ["best baseline", "BC (paper)"]
    lines = [CELL_NOTE + " Best baseline: the highest mean of the paper's baselines ("
             + ", ".join(BASELINES) + ").", "", "| env | " + " | ".join(head) + " |", "|---|" + "---|" * len(head)]
    def line(env: str) -> str:
        parts = [md_cell(g["cells"].get((env, a))) for a in cols]
        base = [g["cells"][(env, b)] for b in BASELINES if (env, b) in g["cells"]]
        top = max(base, key=lambda c: (c["mean"], c["n"])) if base else None
        parts.append("–" if top is None else f"{top['method']} {md_cell(top)}")
        parts.append(md_cell(g["cells"].get((env, "bc"))))
        return f"| {env} | " + " | ".join(parts) + " |"

    lines += [line(env) for env in g["paper_envs"]]
    lines.append("| average | " + " | ".join([_average_text(g, a) for a in cols] + ["–", _average_text(g, "bc")]) + " |")
    lines += [line(env) for env in g["others"]]
    lines += ["", f"{average_note(g)}"
              + (f"; below it, apart, the older versions and env variants ({', '.join(g['others'])})." if g["others"] else ".")]
    return "\n".join(lines) + "\n"


def table_cuts(rows: list[dict[str, Any]]) -> str:
    """The second table: every env (older versions and variants too) × every cut of PEAR-IRL and PEAR-BC, one
    line each: test (:func:`md_cell`), train, minutes per run and the subgoals per demo at the last
    re-population."""
    g = grid(rows)
    lines = ["| env | method | test (paper) | train | min/run | subgoals/demo |", "|---|---|---|---|---|---|"]
    for env in g["current"] + g["others"]:
        for a in _pear_cuts(rows):
            c = g["cells"].get((env, a))
            if c is not None:
                lines.append(f"| {env} | {c['method']} | {md_cell(c)} | {_num(c.get('train_mean'))} | "
                             f"{_num(c.get('wall_time_s', np.nan) / 60, '.1f')} | {_num(c.get('subgoals_per_demo'), '.1f')} |")
    return "\n".join(lines) + "\n"


def _listing(items: list[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def findings(rows: list[dict[str, Any]]) -> str:
    """At most five measured sentences, each with its numbers, from the summary rows: which method leads where
    (three seeds or more; fewer-seed cells above it named apart), on the paper's current envs and apart on the
    older versions, PEAR's cuts against each other, and the preset PEAR against the paper (with its share of
    the paper's env steps where it is below)."""
    from pear.learn.presets import PAPER_ENV

    g = grid(rows)
    envs = [e for e in g["paper_envs"] if any((e, a) in g["cells"] for a in g["algos"])]
    out = []

    def leads(env_list: list[str]) -> tuple[dict[str, list[str]], list[str]]:
        """Per method the envs where it has the best mean with three seeds or more; the fewer-seed cells above."""
        leaders: dict[str, list[str]] = {}
        higher = []
        for env in env_list:
            present = [g["cells"][(env, a)] for a in g["algos"] if (env, a) in g["cells"]]
            ranked = [c for c in present if not c["few"]]
            if ranked:
                top = max(ranked, key=lambda c: c["mean"])
                leaders.setdefault(top["method"], []).append(f"{env} ({top['mean']:.2f})")
                higher += [f"{c['method']} on {env} ({c['mean']:.2f} ×{c['n']})" for c in present
                           if c["few"] and c["mean"] > top["mean"]]
        return leaders, higher

    for env_list, head in ((envs, "Best mean with three seeds or more"),
                           (g["others"], "On the older versions and env variants (not in the averages)")):
        leaders, higher = leads(env_list)
        if leaders:
            out.append(f"{head}: " + "; ".join(f"{m} on {_listing(e)}" for m, e in leaders.items())
                       + (f"; higher, with fewer seeds: {_listing(higher)}." if higher else "."))
    compared = []
    for algo in PEAR_LABELS:
        cuts = [a for a in _pear_cuts(rows) if a.split("+")[0] == algo and a in g["average"]]
        common = [e for e in envs if all((e, a) in g["cells"] for a in cuts)]
        if len(cuts) >= 2 and common:
            cut = lambda a: g["names"][a].split(" · ", 1)[1]  # noqa: E731
            compared.append(f"{g['names'][algo].split(' · ')[0]} on {_listing(common)}, "
                            + ", ".join(f"{np.mean([g['cells'][(e, a)]['mean'] for e in common]):.2f} with {cut(a)}"
                                        for a in cuts))
    if compared:
        out.append("By cut of the demos, the mean over the envs where every cut ran: " + "; ".join(compared) + ".")
    for algo in [a for a in PEAR_LABELS if a in g["algos"]]:
        cells = [g["cells"][(e, algo)] for e in envs if (e, algo) in g["cells"] and g["cells"][(e, algo)]["paper"] is not None]
        share = lambda c: f"{100 * c['env_steps'] / PAPER_ENV[c['env']]['steps']:.0f}%"  # noqa: E731
        # where the paper's number is train success, the train mean is the like-for-like one
        ours = lambda c: c["train_mean"] if c["paper_protocol"] == "train" and c["train_mean"] is not None else c["mean"]  # noqa: E731
        said = lambda c: (f"{c['env']} ({'train ' if ours(c) is not c['mean'] else ''}{ours(c):.2f} against "  # noqa: E731
                          f"{_paper_text(c)}")
        below = [f"{said(c)}, at {share(c)} of its env steps)" for c in cells if ours(c) < c["paper"] - 0.1]
        above = [f"{said(c)})" for c in cells if ours(c) > c["paper"] + 0.1]
        if below or above:
            out.append(f"{g['names'][algo]} against the paper: "
                       + "; ".join(p for p in ((f"more than 0.1 below it on {_listing(below)}" if below else ""),
                                               (f"more than 0.1 above it on {_listing(above)}" if above else "")) if p)
                       + ".")
    return "\n".join(f"- {line}" for line in out[:5]) + ("\n" if out else "")


#: the labels whose probability of improving on every other method a report gives
PEAR_LABELS = ("pear-irl", "pear-bc")


def improvement(runs: list[Run], key: str = "test_success", reps: int = 2000) -> list[dict[str, Any]]:
    """rliable's probability of improvement P(X > Y) of each PEAR method X over every other method Y, with
    its stratified-bootstrap 95% CI, over the paper's current envs where both have MIN_SEEDS_CI seeds or more (the seeds each
    has on all of those envs); pairs without such an env are left out."""
    from rliable import library as rly
    from rliable import metrics

    by = final_scores(runs, key)
    current = set(paper_envs())

    def matrix(algo: str, envs: list[str]) -> np.ndarray | None:
        seeds = sorted(set.intersection(*(set(by[algo][e]) for e in envs)))
        return np.array([[by[algo][e][s] for e in envs] for s in seeds]) if len(seeds) >= MIN_SEEDS_CI else None

    out = []
    for x in [a for a in PEAR_LABELS if a in by]:
        for y in sorted(by, key=paper_order):
            if y == x or (y in PEAR_LABELS and PEAR_LABELS.index(y) < PEAR_LABELS.index(x)):  # each pair once
                continue
            envs = sorted((e for e in by[x] if e in by[y] and e in current and len(by[x][e]) >= MIN_SEEDS_CI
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
            lines.append(f"| {env} | {run.method} | {run.seed} | " + " | ".join(cells) + " |")
    if not lines:
        return ""
    head = ["| env | method | seed | first | between | between | last |", "|---|---|---|---|---|---|---|"]
    return "\n".join(head + lines) + "\n"
