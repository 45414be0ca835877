"""Plots, tables and a page over run folders: success curves (mean and range over seeds), final-success
tables with rliable's IQM and stratified-bootstrap confidence intervals, performance profiles over tasks,
non-stationarity curves, ablation figures, subgoal pictures, and ``index.html`` that shows them all.

A run folder is what ``pear train`` writes: ``config.json`` (with ``algo``, ``env``, ``seed``),
``metrics.jsonl`` (one row per point of the evaluation grid, ``env_steps`` and ``test_success`` at least),
``env.json`` (the env options from the demo file) and ``provenance.json`` (revision, versions, machine);
older runs lack the last two.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from pear.errors import DataError, UsageError
from pear.learn.run_folder import CONFIG, DEMO0_FILE, DEMOS_FILE, ENV_FILE, METRICS, PROVENANCE, read_json
from pear.outputs import atomic_output, check_output


@dataclass
class Run:
    path: Path
    env: str
    algo: str
    seed: int
    rows: list[dict[str, Any]]
    #: the entries of provenance.json, one per start ([] for older runs)
    provenance: list[dict[str, Any]] = field(default_factory=list)

    def series(self, key: str) -> tuple[np.ndarray, np.ndarray]:
        """(env steps, values) over the grid and the final evaluation; ``relabel/<stat>`` reads the statistics
        of every re-population of D_g instead (the metrics rows' relabel entries)."""
        if key.startswith(RELABEL_PREFIX):
            entries = relabel_entries(self)
            return (np.array([e["env_steps"] for e in entries], dtype=float),
                    np.array([e[key[len(RELABEL_PREFIX):]] for e in entries], dtype=float))
        rows = [r for r in self.rows if r.get(key) is not None]
        return (np.array([r["env_steps"] for r in rows], dtype=float),
                np.array([r[key] for r in rows], dtype=float))

    def final(self, key: str = "test_success") -> float:
        rows = [r for r in self.rows if key in r]
        if not rows:
            raise DataError(f"{self.path}: no {key!r} in metrics.jsonl")
        finals = [r for r in rows if r.get("final")]
        return float((finals or rows)[-1][key])


RELABEL_PREFIX = "relabel/"


def relabel_entries(run: Run) -> list[dict[str, Any]]:
    """The statistics of each re-population of D_g, in order (runs from before they were logged: [])."""
    return [e for r in run.rows for e in r.get("relabel", [])]


def load_run(path: str | Path) -> Run:
    """Read one run folder (config.json + metrics.jsonl); DataError for a file that is cut, binary, not
    JSON, or whose rows do not hold the numbers a report draws (a NaN or an out-of-range success rate)."""
    path = Path(path)
    cfg_file, met_file = path / CONFIG, path / METRICS
    if not cfg_file.is_file() or not met_file.is_file():
        raise UsageError(f"{path} is not a run folder (needs {CONFIG} and {METRICS})")
    cfg = read_json(cfg_file)
    if not isinstance(cfg, dict):
        raise DataError(f"{cfg_file}: not a config (a JSON object of fields)")
    try:
        text = met_file.read_bytes().decode("utf-8")
        rows = [json.loads(line) for line in text.splitlines() if line.strip()]
    except (ValueError, UnicodeDecodeError) as exc:
        raise DataError(f"{met_file}: unreadable ({' '.join(str(exc).split())})") from None
    if not rows:
        raise DataError(f"{met_file} holds no evaluation rows")
    for i, row in enumerate(rows, 1):
        problem = _row_problem(row)
        if problem:
            raise DataError(f"{met_file} row {i}: {problem}")
    seed = cfg.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise DataError(f"{cfg_file}: seed is {seed!r}, not an integer")
    prov: list[dict[str, Any]] = []
    if (path / PROVENANCE).exists():
        starts = read_json(path / PROVENANCE)
        if not isinstance(starts, dict) or not isinstance(starts.get("starts"), list):
            raise DataError(f"{path / PROVENANCE}: not a provenance record (a JSON object with a starts list)")
        prov = [s for s in starts["starts"] if isinstance(s, dict)]
    label = algo_label(cfg, cfg_file, demo_diffs(path))
    return Run(path, env_label(path, str(cfg.get("env"))), label, seed, rows, prov)


#: the numbers of a metrics row a report reads: (key, lowest, highest, may be null)
_ROW_NUMBERS = (("env_steps", 0, math.inf, False), ("test_success", 0.0, 1.0, False), ("train_success", 0.0, 1.0, True),
                ("nonstationarity", 0.0, math.inf, True), ("wall_time", 0.0, math.inf, True))


def _row_problem(row: Any) -> str | None:
    """What is wrong with one metrics row for a report, or None."""
    if not isinstance(row, dict):
        return f"{row!r} is not a row (a JSON object)"
    for key, lo, hi, nullable in _ROW_NUMBERS:
        if key not in row and key not in ("env_steps", "test_success"):
            continue
        v = row.get(key)
        if v is None and nullable:
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
            return f"{key} is {v!r}, expected a number in [{lo}, {hi}]"
    entries = row.get("relabel", [])
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        return f"relabel is {entries!r}, expected a list of re-population statistics"
    for e in entries:
        for key in ("env_steps", "subgoals_mean", "segment_mean"):
            v = e.get(key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                return f"relabel entry {key} is {v!r}, expected a number >= 0"
    return None


def env_label(path: Path, env: str) -> str:
    """The env name, with the run's env options when it had any (``maze+goal_mode=fixed``), so that runs
    on different variants of one env are never pooled as seeds of the same curve."""
    env_file = path / ENV_FILE
    if not env_file.exists():
        return env
    recorded = read_json(env_file)
    kwargs = recorded.get("env_kwargs") or {} if isinstance(recorded, dict) else None
    if not isinstance(kwargs, dict):
        raise DataError(f"{env_file}: no env_kwargs object")
    return "+".join([env, *(f"{k}={v}" for k, v in sorted(kwargs.items()))])


#: config fields that do not change what is learned, so seeds pool across them (bf16 autocast: docs/learning.md);
#: every other field that differs from the preset names a variant
NOT_VARIANT = frozenset({"seed", "demos", "threads", "bf16", "eval_every", "eval_episodes", "eval_train_episodes",
                         "final_eval_episodes", "snapshots", "eval_async"})


def demo_diffs(path: Path) -> list[str]:
    """How the run's demos differ from a plain expert collection (``noisy_share=0.25,std=0.3``), read from
    its ``demos.json``; [] without one. The file's path is no variant: the same demos lie elsewhere on
    another machine."""
    demos_file = path / DEMOS_FILE
    if not demos_file.exists():
        return []
    args = read_json(demos_file)
    args = args.get("env_args") if isinstance(args, dict) else None
    if not isinstance(args, dict):
        raise DataError(f"{demos_file}: no env_args object (the demo file's collection settings)")
    from pear.learn.config import spelled

    share = args.get("noisy_share")
    return [f"noisy_share={spelled(share)},std={spelled(args.get('noise_std'))}"] if share else []


def algo_label(cfg: dict[str, Any], source: Path | str = CONFIG, extra: Iterable[str] = ()) -> str:
    """The algo name, with the config fields that differ from its preset (``pear-irl+il_high=bc``, flat
    names) and ``extra`` differences (the demos'), so that a tuned or ablated run is never pooled with the
    preset's seeds. A config whose values fail their fields' types, choices or ranges is bad data
    (DataError naming ``source``)."""
    from pear.learn.config import TrainConfig, spelled  # lazy: the learning core imports torch
    from pear.learn.presets import resolve

    algo = str(cfg.get("algo"))
    try:
        # a field missing from a run's config did not exist when it ran: it ran at the field's default (the
        # behaviour before the field), whatever the preset sets now, as loading the config also reads it
        run = TrainConfig.from_dict(cfg).flat()
    except UsageError as exc:
        raise DataError(f"{source}: {exc}") from None
    try:
        base = resolve(algo, run["env"], run["preset"]).flat()
    except UsageError:  # an env the presets do not know (a custom env, a variant name): the plain algo
        return "+".join([algo, *extra])
    diffs = sorted([f"{k}={spelled(run[k])}" for k in run if k not in NOT_VARIANT and run[k] != base[k]] + list(extra))
    if run["preset"] != TrainConfig.preset:  # another preset's run is a variant of the default preset's, never its seed
        diffs.insert(0, f"preset={run['preset']}")
    return "+".join([algo, *diffs])


def find_runs(roots: Iterable[str | Path]) -> list[Run]:
    """Run folders at or below the given paths (each holding metrics.jsonl)."""
    runs: list[Run] = []
    for root in roots:
        root = Path(root)
        if not root.exists():
            raise UsageError(f"no such folder: {root}")
        folders = [root] if (root / METRICS).exists() else sorted(p.parent for p in root.rglob(METRICS))
        runs.extend(load_run(f) for f in folders)
    if not runs:
        raise UsageError(f"no run folders found (folders with {CONFIG} and {METRICS})")
    return runs


#: end-of-training success of the paper's own curves, read by eye (about +-0.03) from the authors' plots
#: (SPEC §6); "≈0" entered as 0. Bin and kitchen are train success (the authors had no test rollouts there)
PAPER_SUCCESS: dict[str, dict[str, float]] = {
    "maze": {"pear-irl": 0.84, "pear-bc": 0.57, "rpl": 0.51, "hac": 0.69, "raps": 0.82,
             "dac": 0.0, "hier": 0.0, "hier-neg": 0.0, "flat": 0.0},
    "pick": {"pear-irl": 0.92, "pear-bc": 0.16, "rpl": 0.03, "hac": 0.0, "raps": 0.0,
             "dac": 0.0, "hier": 0.0, "hier-neg": 0.0, "flat": 0.0},
    "bin": {"pear-irl": 0.79, "pear-bc": 0.15, "rpl": 0.02, "hac": 0.0, "raps": 0.0,
            "dac": 0.0, "hier": 0.0, "hier-neg": 0.0, "flat": 0.0},
    "hollow": {"pear-irl": 0.61, "pear-bc": 0.70, "rpl": 0.21, "hac": 0.01, "raps": 0.0,
               "dac": 0.0, "hier": 0.0, "hier-neg": 0.0, "flat": 0.0},
    "rope": {"pear-irl": 0.32, "pear-bc": 0.33, "rpl": 0.03, "hac": 0.02,
             "dac": 0.02, "hier": 0.02, "hier-neg": 0.02, "flat": 0.02, "bc": 0.15},
    "kitchen": {"pear-irl": 0.63, "pear-bc": 0.67, "rpl": 0.11, "hac": 0.0, "raps": 0.0,
                "dac": 0.0, "hier": 0.0, "hier-neg": 0.0, "flat": 0.0},
}
#: the envs whose paper numbers are train success (the authors had no held-out rollouts there)
PAPER_TRAIN_PROTOCOL = frozenset({"bin", "kitchen"})


def paper_success(env: str, algo: str) -> float | None:
    """The paper's number for a summary row: only the preset itself on the env as the paper ran it (a
    variant label such as ``maze+obs_mode=ego`` or ``pear-irl+steps=1000`` has none; ``pear-irl+preset=paper``,
    the paper's own settings, has the paper's)."""
    return PAPER_SUCCESS.get(env, {}).get(algo.removesuffix("+preset=paper"))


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


def paper_order(name: str) -> tuple[int, str]:
    """Sort key of an env or algorithm label: the paper's order (maze, pick, bin, hollow, rope, kitchen;
    PEAR-IRL, PEAR-BC, then the baselines), then by name."""
    from pear.learn.algos import ALGOS

    order = [*PAPER_SUCCESS, *ALGOS]
    base = name.split("+")[0]
    return (order.index(base) if base in order else len(order), name)


def group(runs: list[Run]) -> dict[tuple[str, str], list[Run]]:
    out: dict[tuple[str, str], list[Run]] = {}
    for r in runs:
        out.setdefault((r.env, r.algo), []).append(r)
    keys = sorted(out, key=lambda k: (paper_order(k[0]), paper_order(k[1])))
    return {k: sorted(out[k], key=lambda r: r.seed) for k in keys}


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


def cpu_seconds(run: Run) -> float | None:
    """CPU seconds of a run over all its starts (trainer and evaluation children), from provenance.json;
    None where a start did not record them."""
    values = [s.get("cpu_seconds") for s in run.provenance]
    return float(sum(values)) if values and all(v is not None for v in values) else None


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


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _thousands():
    """Axis labels in thousands (50k, 150k): full step counts overlap on a narrow axis."""
    from matplotlib.ticker import FuncFormatter

    return FuncFormatter(lambda x, _: f"{x / 1000:g}k" if x else "0")


#: the y axis of each curve's metric
YLABELS = {"test_success": "test success rate (held-out configurations)",
           "train_success": "train success rate (training configurations)",
           "nonstationarity": "subgoal distance after c steps",
           "relabel/subgoals_mean": "subgoals per demo in D_g (mean)"}


def _plot_groups(groups: list[tuple[str, list[Run]]], key: str, title: str, path: Path) -> Path | None:
    """One figure: for each (label, runs) the mean curve over seeds and its min-max band."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.6))
    drawn = 0
    for i, (label, members) in enumerate(groups):
        steps, vals = aligned(members, key)
        if not len(steps):
            continue
        # ten colours, then the next line style: ablation figures can hold many variants
        style = ("-", "--", ":", "-.")[(i // 10) % 4]
        # the end value in the legend: curves that coincide (several methods at 0) stay readable there
        mean = vals.mean(0)
        line, = ax.plot(steps, mean, color=f"C{i % 10}", linestyle=style,
                        label=f"{label} (n={len(members)}, end {mean[-1]:.2f})")
        ax.fill_between(steps, vals.min(0), vals.max(0), color=line.get_color(), alpha=0.2)
        drawn += 1
    if not drawn:
        plt.close(fig)
        return None
    ax.set_xlabel("environment steps")
    ax.xaxis.set_major_formatter(_thousands())
    ax.set_ylabel(YLABELS.get(key, key))
    ax.set_title(title)
    if key.endswith("success"):
        ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    # below the axes: with many variants a legend inside would cover the curves
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.18), frameon=False, ncol=2)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def plot_curves(runs: list[Run], out_dir: Path, key: str = "test_success") -> list[Path]:
    """One figure per env: mean line and min-max band over seeds, one colour and line style per algorithm."""
    out_dir.mkdir(parents=True, exist_ok=True)
    by_env: dict[str, list[tuple[str, list[Run]]]] = {}
    for (env, algo), members in group(runs).items():
        by_env.setdefault(env, []).append((algo, members))
    written = [_plot_groups(algos, key, env, out_dir / f"{key.replace('/', '_')}_{env}.png")
               for env, algos in by_env.items()]
    return [w for w in written if w is not None]


def plot_relabel(runs: list[Run], out_dir: Path) -> list[Path]:
    """One figure per env whose runs logged re-populations: mean subgoals per demo over training."""
    logged = [r for r in runs if relabel_entries(r)]
    return plot_curves(logged, out_dir, RELABEL_PREFIX + "subgoals_mean") if logged else []


def _chosen_entries(entries: list[dict[str, Any]], n: int = 4) -> list[dict[str, Any]]:
    """The first and last re-population and n-2 evenly between (all of them when there are n or fewer)."""
    if len(entries) <= n:
        return entries
    return [entries[round(i)] for i in np.linspace(0, len(entries) - 1, n)]


def demo_segments_picture(run: Run, out: Path) -> Path | None:
    """Demo 0's achieved goals (its two widest coordinates) and desired goal, with the subgoals D_g cut it into at the first,
    two middle and the last re-population, numbered in order; None for a run without demo0.json or
    relabel statistics."""
    entries = [e for e in relabel_entries(run) if isinstance(e.get("demo0_subgoals"), list)]
    if not entries or not (run.path / DEMO0_FILE).is_file():
        return None
    demo = read_json(run.path / DEMO0_FILE)
    ag = np.asarray(demo.get("achieved_goal") if isinstance(demo, dict) else None, dtype=float)
    if ag.ndim != 2 or len(ag) < 2 or not np.isfinite(ag).all():
        raise DataError(f"{run.path / DEMO0_FILE}: achieved_goal is not a (T, d) array of numbers")
    if any(not all(isinstance(i, int) and 0 <= i < len(ag) for i in e["demo0_subgoals"]) for e in entries):
        raise DataError(f"{run.path / METRICS}: a relabel entry cuts demo 0 at a state it does not have")
    goal = np.asarray(demo["desired_goal"], dtype=float) if "desired_goal" in demo else None
    if goal is not None and goal.shape != ag.shape[1:]:
        raise DataError(f"{run.path / DEMO0_FILE}: desired_goal has shape {goal.shape}, the achieved goals {ag.shape[1:]}")
    axes_idx = np.argsort(-np.ptp(ag, axis=0))[:2] if ag.shape[1] >= 2 else np.array([0, 0])
    chosen = _chosen_entries(entries)
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(chosen), figsize=(3.2 * len(chosen), 3.4), squeeze=False)
    x, y = ag[:, axes_idx[0]], ag[:, axes_idx[1]]
    for ax, e in zip(axes[0], chosen):
        cuts = e["demo0_subgoals"]
        start = 0
        for k, end in enumerate(cuts):  # each segment its own colour, from its first state to its subgoal
            ax.plot(x[start:end + 1], y[start:end + 1], "-o", ms=2, lw=1.2, color=f"C{k % 10}")
            start = end
        ax.plot(x[0], y[0], "s", color="gold", ms=8, mec="k", label="start")
        if goal is not None:
            ax.plot(goal[axes_idx[0]], goal[axes_idx[1]], "*", color="red", ms=11, mec="k", label="goal")
        for k, i in enumerate(cuts, 1):
            ax.annotate(str(k), (x[i], y[i]), fontsize=8, xytext=(3, 3), textcoords="offset points")
        ax.plot(x[cuts], y[cuts], "x", color="k", ms=6, label="subgoal")
        ax.set_title(f"{int(e['env_steps']):,} env steps: {len(cuts)} subgoal{'s' * (len(cuts) != 1)}", fontsize=9)
        ax.set_xlabel(f"achieved goal [{axes_idx[0]}]", fontsize=8)
        ax.set_ylabel(f"achieved goal [{axes_idx[1]}]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.2), frameon=False, ncol=3)
    fig.suptitle(f"{run.env}: {run.algo} seed {run.seed}, demo 0 ({len(ag) - 1} steps) cut into subgoals", fontsize=10)
    fig.savefig(out, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return out


def plot_demo_segments(runs: list[Run], out_dir: Path) -> list[Path]:
    """One demo-segments picture per (env, algorithm): its lowest seed's run."""
    written = []
    for (env, algo), members in sorted(group(runs).items()):
        run = min(members, key=lambda r: r.seed)
        path = demo_segments_picture(run, out_dir / f"demo_segments_{env}_{algo}_s{run.seed}.png")
        if path is not None:
            written.append(path)
    return written


def ablation_axes(runs: list[Run]) -> dict[tuple[str, str, str], list[tuple[str, list[Run]]]]:
    """(env, base, field) -> the base's runs and the runs that change only that field from it, by value: one
    ablation figure each. The base is the preset, or the preset with other fields changed where at least two
    runs share those changes and differ in the field (a sweep of q_thresh, all with relabel_normalize=false)."""
    axes: dict[tuple[str, str, str], list[tuple[str, list[Run]]]] = {}
    groups = group(runs)
    for (env, label), members in groups.items():
        algo, *diffs = label.split("+")
        for i, diff in enumerate(diffs):
            base = "+".join([algo, *diffs[:i], *diffs[i + 1:]])
            axes.setdefault((env, base, diff.split("=", 1)[0]), []).append((label, members))
    for (env, base, _), entries in axes.items():
        if (env, base) in groups:
            entries.insert(0, (base, groups[(env, base)]))
    return {key: entries for key, entries in axes.items() if "+" not in key[1] or len(entries) >= 2}


def plot_ablations(runs: list[Run], out_dir: Path) -> list[tuple[Path, str]]:
    """One figure per ablation axis (:func:`ablation_axes`), with its caption."""
    out = []
    for (env, base, name), entries in sorted(ablation_axes(runs).items()):
        path = _plot_groups(entries, "test_success", f"{env}: {base}, {name}", out_dir / f"ablation_{env}_{base}_{name}.png")
        if path is not None:
            out.append((path, f"{base} on {env} with {name} changed, test success over training (mean line, min-max "
                              f"band over seeds); the first curve is the preset where its runs are included."))
    return out


def plot_profiles(runs: list[Run], out_dir: Path, key: str = "test_success") -> Path | None:
    """rliable's performance profiles: for each algorithm with runs on two or more envs, the fraction of
    (seed, env) runs whose final score exceeds tau, with stratified-bootstrap 95% bands."""
    from rliable import library as rly
    from rliable import plot_utils

    scores = {a["algo"]: np.array([[{r.seed: r.final(key) for r in group(runs)[(e, a["algo"])]}[s] for e in a["envs"]]
                                   for s in a["seeds"]]) for a in task_aggregates(runs, key)}
    if not scores:
        return None
    plt = _pyplot()
    taus = np.linspace(0.0, 1.0, 41)
    np.random.seed(0)
    profiles, cis = rly.create_performance_profile(scores, taus, reps=2000)
    fig, ax = plt.subplots(figsize=(6, 3.6))
    plot_utils.plot_performance_profiles(profiles, taus, performance_profile_cis=cis, ax=ax,
                                         colors={a: f"C{i % 10}" for i, a in enumerate(scores)},
                                         xlabel=r"final test success rate $\tau$",
                                         ylabel=r"fraction of runs with score $> \tau$")
    from matplotlib.lines import Line2D
    ax.legend(handles=[Line2D([], [], color=f"C{i % 10}", label=f"{a} ({len(v)} seed{'s' * (len(v) > 1)} x {v.shape[1]} envs)")
                       for i, (a, v) in enumerate(scores.items())], fontsize=8, loc="upper right")
    ax.set_title("performance profiles over all envs")
    path = out_dir / "performance_profiles.png"
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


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
    "profiles": "Performance profiles (rliable): the fraction of runs, over every seed and env, whose final test "
                "success exceeds tau, with stratified-bootstrap 95% bands; a curve above another is better "
                "on more tasks.",
    "subgoals": "Subgoals the high level proposes on one test configuration at the start, middle and end of "
                "training (the paper's \"Subgoal evolution\" figure): goal red, start yellow, subgoals in the "
                "order proposed (light to dark blue), where the low level got after c steps green; the arm is "
                "hidden.",
}


def build_report(roots: Iterable[str | Path], out_dir: str | Path, *, overwrite: bool = False,
                 subgoals: dict[str, Any] | None = None) -> dict[str, Any]:
    """Everything `pear report` writes: curves, ablation figures, performance profiles, summary.json,
    summary.md, index.html and (``subgoals``: the keyword arguments of :func:`subgoal_picture` but run and
    output) a subgoal picture of every run with a checkpoint.

    The folder is one output (pear.outputs): refused if it exists (unless ``overwrite``) or holds one of the
    run folders, built under a temporary name and renamed into place when complete; with ``overwrite`` the
    report's files replace their namesakes in the existing folder, whose other files (other reports, older
    pictures) stay. The paths returned are the final ones."""
    from pear.workflows.report_page import write_page

    roots = [Path(r) for r in roots]
    out_dir = Path(out_dir)
    check_output(out_dir, overwrite=overwrite, inputs=roots, kind="dir")
    runs = find_runs(roots)
    with atomic_output(out_dir, overwrite=overwrite, inputs=roots, kind="dir", merge=True) as tmp:
        tmp.mkdir()
        figures: list[tuple[Path, str]] = [(f, CAPTIONS["test_success"]) for f in plot_curves(runs, tmp)]
        if any(r.get("nonstationarity") is not None for run in runs for r in run.rows):
            figures += [(f, CAPTIONS["nonstationarity"]) for f in plot_curves(runs, tmp, "nonstationarity")]
        figures += [(f, CAPTIONS["relabel"]) for f in plot_relabel(runs, tmp)]
        figures += [(f, CAPTIONS["segments"]) for f in plot_demo_segments(runs, tmp)]
        profile = plot_profiles(runs, tmp)
        if profile is not None:
            figures.append((profile, CAPTIONS["profiles"]))
        ablations = plot_ablations(runs, tmp)
        rows, aggregates = summary(runs), task_aggregates(runs)
        (tmp / "summary.json").write_text(json.dumps({"rows": rows, "aggregates": aggregates}, indent=2))
        (tmp / "summary.md").write_text(markdown_table(rows))
        (tmp / "table_by_env.md").write_text(table_by_env(rows))
        (tmp / "table_algo_by_env.md").write_text(table_algo_by_env(rows))
        pictures = []
        if subgoals is not None:
            for r in runs:
                if (r.path / "checkpoint.pt").exists():
                    name = f"subgoals_{r.env}_{r.algo}_s{r.seed}.png"
                    pictures.append(subgoal_picture(r.path, tmp / name, **subgoals))
        write_page(tmp / "index.html", runs, rows, aggregates, figures, ablations,
                   [(Path(p["picture"]), CAPTIONS["subgoals"], p) for p in pictures], title=out_dir.name,
                   run_paths_from=out_dir)
    final = lambda p: str(out_dir / Path(p).name)  # noqa: E731 (the temporary folder is renamed into place)
    for p in pictures:
        p["picture"] = final(p["picture"])
    result = {"runs": len(runs), "summary": rows, "aggregates": aggregates,
              "figures": [final(f) for f, _ in figures + ablations] + [p["picture"] for p in pictures],
              "tables": [final("summary.json"), final("summary.md"), final("table_by_env.md"),
                         final("table_algo_by_env.md")],
              "page": final("index.html")}
    if subgoals is not None:
        result["subgoal_pictures"] = pictures
    return result


def choose_snapshots(available: Sequence[int], requested: Sequence[int] | None = None) -> list[int]:
    """Env steps of the snapshots to draw. By default the start, middle and end of training: the first
    snapshot after step 0 (step 0 is the untrained policy), the one nearest the middle and the last. A
    requested step S picks the first snapshot at or after S: the evaluation of grid point S, which runs at
    the first episode boundary at or after S."""
    avail = sorted(available)
    if not avail:
        raise DataError("no policy snapshots to choose from")
    if requested is None:
        pool = [s for s in avail if s > 0] or avail
        middle = (pool[0] + pool[-1]) / 2
        picks = [pool[0], min(pool, key=lambda s: abs(s - middle)), pool[-1]]
    else:
        picks = []
        for step in requested:
            later = [s for s in avail if s >= step]
            if not later:
                raise UsageError(f"no snapshot at or after step {step}; snapshots span steps {avail[0]}..{avail[-1]}")
            picks.append(later[0])
    return list(dict.fromkeys(picks))


#: marker colours of the subgoal pictures (the env draws the goal in red itself)
GOAL_RGBA = (1.0, 0.1, 0.1, 0.8)
START_RGBA = (1.0, 0.85, 0.1, 0.45)
REACHED_RGBA = (0.1, 0.8, 0.2, 0.9)


def subgoal_colours(n: int) -> list[tuple[float, float, float, float]]:
    """n blues from light (the first subgoal of the episode) to dark (the last)."""
    from matplotlib import colormaps

    return [tuple(colormaps["Blues"](float(t))) for t in np.linspace(0.35, 1.0, max(n, 1))][:n]


def subgoal_picture(run_dir: str | Path, out: str | Path, *, split: str = "test", index: int = 0,
                    width: int = 640, height: int = 480, steps: Sequence[int] | None = None) -> dict[str, Any]:
    """The paper's subgoal-evolution figure: a row of panels, one per chosen policy snapshot (:func:`choose_snapshots`; a run
    without snapshots, from before they existed or with ``snapshots=false``, draws its checkpoint), each
    the scene of configuration (split, index) at its start, without the arm, with the goal (red), the start
    (yellow), every subgoal the high level proposed in that snapshot's deterministic episode (blues, light
    to dark in the order proposed) and the point the low level reached c steps later (green), titled with
    the env steps and the episode's outcome, with a legend. Needs a hierarchical run with 3-d
    goals (maze, pick, bin, hollow) and an OpenGL backend (MUJOCO_GL=osmesa on a CPU machine)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import pear.envs
    from pear.learn.evaluation import rollout
    from pear.learn.run_folder import list_snapshots, load_snapshot
    from pear.learn.trainer import load_run

    trainer, cfg = load_run(run_dir)
    agent = trainer.agent
    if getattr(agent, "history", None) is None:
        raise UsageError(f"{run_dir}: algo {cfg.algo} has no high level, so there are no subgoals to draw")
    snaps = dict(list_snapshots(run_dir))
    chosen = ([(s, snaps[s]) for s in choose_snapshots(snaps, steps)] if snaps
              else [(trainer.env_steps, None)])
    panels = []
    for env_steps, path in chosen:
        if path is not None:
            agent.load_policy_state(load_snapshot(path)["policy"])
        success, nonstationarity, _ = rollout(trainer.eval_env, agent, split, index, deterministic=True, learn=False)
        pairs = list(agent.history)
        if pairs and np.shape(pairs[0][0]) != (3,):
            raise UsageError(f"{run_dir}: subgoals of env {cfg.env} are not 3-d positions; no picture")
        panels.append({"env_steps": env_steps, "source": str(path) if path is not None else "checkpoint",
                       "success": success, "nonstationarity": nonstationarity,
                       "subgoals": [sg.tolist() for sg, _ in pairs], "reached": [r.tolist() for _, r in pairs]})
    env = pear.envs.make(cfg.env, **{**trainer.env_kwargs, "render_mode": "rgb_array", "width": width, "height": height})
    env.render_hide_arm = True
    images = []
    try:
        for p in panels:
            obs, _ = env.reset(options={"split": split, "index": index})
            order = subgoal_colours(len(p["subgoals"]))
            # the start is where the achieved goal is (the gripper, the block): a larger, translucent sphere around it
            env.render_markers = ([(obs["achieved_goal"], START_RGBA, 0.035)]
                                  + [(sg, rgba) for sg, rgba in zip(p["subgoals"], order)]
                                  + [(reached, REACHED_RGBA) for reached in p["reached"]])
            images.append(env.render())
    finally:
        env.close()
    title_px, legend_px = 40, 36
    fig, axes = plt.subplots(1, len(images), dpi=100, squeeze=False,
                             figsize=(len(images) * width / 100, (height + title_px + legend_px) / 100))
    for ax, image, p in zip(axes[0], images, panels):
        ax.imshow(image)
        ax.set_axis_off()
        ax.set_title(f"{p['env_steps']:,} env steps: {'success' if p['success'] else 'failure'} "
                     f"({len(p['subgoals'])} subgoals)", fontsize=11)
    from matplotlib.patches import Patch
    first, last = subgoal_colours(2)
    legend = [(GOAL_RGBA, "goal"), (START_RGBA, "start"), (first, "first subgoal"), (last, "last subgoal"),
              (REACHED_RGBA, "reached after c steps")]
    fig.legend(handles=[Patch(color=c[:3], label=t) for c, t in legend], loc="lower center", ncol=len(legend),
               frameon=False, fontsize=10)
    total = height + title_px + legend_px
    fig.subplots_adjust(left=0, right=1, bottom=legend_px / total, top=(height + legend_px) / total, wspace=0.02)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return {"picture": str(out), "run": str(run_dir), "env": cfg.env, "algo": cfg.algo, "split": split,
            "index": index, "panels": panels}
