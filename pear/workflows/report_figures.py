"""The report's figures: curves over training (success, non-stationarity, subgoals per demo), demo 0's
segments, ablation figures, performance profiles and the subgoal pictures rendered from a run's snapshots."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from pear.errors import DataError, UsageError
from pear.learn.run_folder import DEMO0_FILE, METRICS, read_json
from pear.workflows.report_runs import (CUT_FIELDS, RELABEL_PREFIX, Run, group, method_name, paper_order, paper_success,
                                       relabel_entries, value_key)
from pear.workflows.report_stats import PEAR_LABELS, aligned, chosen_entries


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _thousands():
    """Axis labels in thousands (50k, 150k): full step counts overlap on a narrow axis."""
    from matplotlib.ticker import FuncFormatter

    return FuncFormatter(lambda x, _: "0" if abs(x) < 0.5 else f"{x / 1000:g}k" if abs(x) >= 1000 else f"{x:g}")


#: the y axis of each curve's metric
YLABELS = {"test_success": "test success rate (held-out configurations)",
           "train_success": "train success rate (training configurations)",
           "nonstationarity": "subgoal distance after c steps",
           "relabel/subgoals_mean": "subgoals per demo in D_g (mean)"}
#: the same, short enough for a small multiple's panel
SHORT_YLABELS = {"test_success": "test success", "train_success": "train success",
                 "nonstationarity": "subgoal distance", "relabel/subgoals_mean": "subgoals per demo"}


#: one fixed colour per method name in every figure of every report: PEAR's cuts, the paper's baselines, plain BC
PALETTE = {"PEAR-IRL · one segment": "#1f77b4", "PEAR-BC · one segment": "#ff7f0e",
           "PEAR-IRL · window c (authors' code)": "#17becf", "PEAR-BC · window c (authors' code)": "#8c564b",
           "PEAR-IRL · adaptive (reach 20)": "#393b79", "PEAR-BC · adaptive (reach 20)": "#e7ba52",
           "RPL": "#2ca02c", "HAC": "#d62728", "RAPS": "#9467bd", "DAC": "#bcbd22", "HIER": "#e377c2",
           "HIER-NEG": "#7b4173", "flat SAC+HER": "#637939", "BC": "#222222"}
#: the reference curve of small multiples and the paper-free bands: no method is drawn in it
REFERENCE_GREY = "#9a9a9a"
#: the most curves one axis holds; more go into small multiples
MAX_CURVES = 6


def extra_colours(n: int) -> list[str]:
    """n colours for the names PALETTE lacks, far apart in hue one after the other (the golden angle), never
    grey, at two lightnesses."""
    from matplotlib.colors import hsv_to_rgb, to_hex

    return [to_hex(hsv_to_rgb(((0.11 + 0.618034 * k) % 1.0, 0.75, 0.85 if k % 2 else 0.6))) for k in range(n)]


def page_colours(names: Sequence[str]) -> dict[str, str]:
    """The colour of every method name of one page: PALETTE's where it has one; each other name, in the order
    given, the candidate of :func:`extra_colours` farthest from every colour already on the page and from the
    reference grey, so none is taken twice and near twins come last; every figure of the page takes these."""
    from matplotlib.colors import to_rgb

    out = {n: PALETTE[n] for n in names if n in PALETTE}
    pool = [c for c in extra_colours(4 * len(names) + 16) if c not in PALETTE.values()]
    rgb = np.array([to_rgb(c) for c in pool])
    taken = np.array([to_rgb(c) for c in [*out.values(), REFERENCE_GREY]])
    free = np.ones(len(pool), dtype=bool)
    for n in dict.fromkeys(names):
        if n not in out:
            gap = np.linalg.norm(rgb[:, None, :] - taken[None, :, :], axis=2).min(axis=1)
            k = int(np.argmax(np.where(free, gap, -1.0)))
            out[n], free[k] = pool[k], False
            taken = np.vstack([taken, rgb[k]])
    return out


def _draw_curve(ax, steps: np.ndarray, vals: np.ndarray, label: str, colour: str, n: int, bold: bool = False) -> None:
    """Mean line and min-max band over seeds; a series of one or two points gets markers (a line of one
    point draws nothing)."""
    mean = vals.mean(0)
    # the end value in the legend: curves that coincide (several methods at 0) stay readable there
    ax.plot(steps, mean, color=colour, lw=2.4 if bold else 1.5, zorder=3 if bold else 2,
            marker="o" if len(steps) < 3 else None, ms=5, label=f"{label} (n={n}, end {mean[-1]:.2f})")
    ax.fill_between(steps, vals.min(0), vals.max(0), color=colour, alpha=0.18, lw=0)


def _style_axis(ax, key: str, steps: Iterable[float] = ()) -> None:
    ax.xaxis.set_major_formatter(_thousands())
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(5))
    steps = list(steps)
    if steps and max(steps) == min(steps):  # one step: an axis around it, not a span of 1e-4 around 0
        ax.set_xlim(min(steps) - 1000, max(steps) + 1000)
    if key.endswith("success"):
        ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)


def _wrap(text: str, width: int = 30) -> str:
    import textwrap

    return "\n".join(textwrap.wrap(text, width, break_on_hyphens=False)) or text


def _plot_groups(groups: list[tuple[str, list[Run]]], key: str, title: str, path: Path, colours: dict[str, str],
                 paper: dict[str, float] | None = None, reference: str | None = None) -> Path | None:
    """One figure: for each (label, runs) the mean curve over seeds and its min-max band in its name's colour
    (``colours``), the paper's number (``paper``: label -> success) a dashed line in the same colour. Up to
    MAX_CURVES curves share one axis, their legend below it; more go into small multiples, one panel per
    label with ``reference`` (the base method; by default the first label) in grey on every other panel."""
    curves = [(label, members, *aligned(members, key)) for label, members in groups]
    curves = [c for c in curves if len(c[2])]
    if not curves:
        return None
    plt = _pyplot()
    paper = paper or {}
    name = {label: members[0].method for label, members, _, _ in curves}
    if len(curves) <= MAX_CURVES:
        fig, ax = plt.subplots(figsize=(6.4, 3.8))
        drawn = set()  # the paper's number once per algorithm, in its first cut's colour
        for label, members, steps, vals in curves:
            _draw_curve(ax, steps, vals, name[label], colours[name[label]], len(members), bold=label in PEAR_LABELS)
            algo = label.split("+")[0]
            if label in paper and algo not in drawn:
                drawn.add(algo)
                ax.axhline(paper[label], color=colours[name[label]], ls="--", lw=1,
                           label=f"{name[label].split(' · ')[0]}: paper {paper[label]:.2f}")
        ax.set_xlabel("environment steps")
        ax.set_ylabel(_wrap(YLABELS.get(key, key), 34))
        ax.set_title(title)
        _style_axis(ax, key, [s for c in curves for s in c[2]])
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, -0.2), frameon=False, ncol=1)
    else:
        cols = 3
        rows = -(-len(curves) // cols)
        fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 2.9 * rows), sharex=True, sharey=True, squeeze=False,
                                 layout="constrained")
        fig.get_layout_engine().set(h_pad=0.15, w_pad=0.08)  # room between a panel's lowest tick and the next one's
        ref = next((c for c in curves if c[0] == reference), curves[0])
        for k, (ax, (label, members, steps, vals)) in enumerate(zip(axes.flat, curves)):
            if label != ref[0]:
                ax.plot(ref[2], ref[3].mean(0), color=REFERENCE_GREY, lw=1.2, marker="o" if len(ref[2]) < 3 else None)
            _draw_curve(ax, steps, vals, name[label], colours[name[label]], len(members))
            if label in paper:
                ax.axhline(paper[label], color=colours[name[label]], ls="--", lw=1)
            ax.set_title(_wrap(f"{name[label]} (n={len(members)}, end {vals.mean(0)[-1]:.2f})", 44), fontsize=8)
            ax.tick_params(labelsize=7)
            if k % cols == 0:
                ax.set_ylabel(SHORT_YLABELS.get(key, key), fontsize=8)
            if k // cols == rows - 1 or k + cols >= len(curves):
                ax.set_xlabel("environment steps", fontsize=8)
                ax.tick_params(labelbottom=True)
            _style_axis(ax, key, [s for c in curves for s in c[2]])
        for ax in list(axes.flat)[len(curves):]:
            ax.set_axis_off()
        fig.suptitle(_wrap(f"{title}: {YLABELS.get(key, key)}; grey: {name[ref[0]]}"
                           + ("; dashed: the paper's number" if paper else ""), 110), fontsize=10)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def reference_label(labels: Sequence[str]) -> str | None:
    """The base method a page compares against: PEAR-IRL as the preset runs it where present, else PEAR-IRL in
    another cut, else the label with the fewest changed fields (the paper's order first)."""
    if not labels:
        return None
    cuts = [a for a in labels if _factors(a)[0] == "pear-irl" and not _factors(a)[2]]
    return min(cuts or labels, key=lambda a: (a.count("+"), paper_order(a)))


def plot_curves(runs: list[Run], out_dir: Path, colours: dict[str, str], key: str = "test_success") -> list[tuple[str, Path]]:
    """One figure per env, (env, path): mean line and min-max band over seeds, each method in its colour,
    the paper's number dashed (success curves)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    by_env: dict[str, list[tuple[str, list[Run]]]] = {}
    for (env, algo), members in group(runs).items():
        by_env.setdefault(env, []).append((algo, members))

    def paper(env: str, labels: list[str]) -> dict[str, float]:
        if key != "test_success":
            return {}
        numbers = {label: paper_success(env, label) for label in labels}
        return {label: v for label, v in numbers.items() if v is not None}

    written = []
    for env, algos in by_env.items():
        labels = [a for a, _ in algos]
        written.append((env, _plot_groups(algos, key, env, out_dir / f"{key.replace('/', '_')}_{env}.png", colours,
                                          paper(env, labels), reference_label(labels))))
    return [(env, w) for env, w in written if w is not None]


def plot_relabel(runs: list[Run], out_dir: Path, colours: dict[str, str]) -> list[tuple[str, Path]]:
    """One figure per env whose runs logged re-populations: mean subgoals per demo over training."""
    logged = [r for r in runs if relabel_entries(r)]
    return plot_curves(logged, out_dir, colours, RELABEL_PREFIX + "subgoals_mean") if logged else []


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
    chosen = chosen_entries(entries)
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(chosen), figsize=(3.2 * len(chosen), 3.6), squeeze=False, layout="constrained")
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
    fig.suptitle(f"{run.env}: {run.method}, seed {run.seed}, demo 0 ({len(ag) - 1} steps) cut into subgoals", fontsize=10)
    fig.savefig(out, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return out


def plot_demo_segments(runs: list[Run], out_dir: Path) -> list[tuple[str, Path]]:
    """One demo-segments picture per (env, algorithm), (env, path): its lowest seed's run."""
    written = []
    for (env, algo), members in sorted(group(runs).items()):
        run = min(members, key=lambda r: r.seed)
        path = demo_segments_picture(run, out_dir / f"demo_segments_{env}_{algo}_s{run.seed}.png")
        if path is not None:
            written.append((env, path))
    return written


#: the factor name of a PEAR method's cut (its relabel fields together)
CUT_FACTOR = "relabeling"


def _factors(label: str) -> tuple[str, list[str], list[str]]:
    """(algo, the label's cut fields, its other changed fields) of a label."""
    algo, *diffs = label.split("+")
    cut = [d for d in diffs if algo.startswith("pear-") and d.split("=", 1)[0] in CUT_FIELDS]
    return algo, cut, [d for d in diffs if d not in cut]


def ablation_axes(runs: list[Run]) -> dict[tuple[str, str, str], list[tuple[str, list[Run]]]]:
    """(env, base, factor) -> the base's runs first (where it ran) and the runs that change only that factor
    from it: one ablation each, kept with two arms or more (one arm is a pair, not an ablation). A factor is a
    changed field, or a PEAR method's cut (:data:`CUT_FACTOR`: its relabel fields together). The base is the
    preset, or the preset with other fields changed (a sweep of q_thresh, all with relabel_normalize=false)."""
    axes: dict[tuple[str, str, str], list[tuple[str, list[Run]]]] = {}
    groups = group(runs)
    for (env, label), members in groups.items():
        algo, cut, rest = _factors(label)
        if cut:
            axes.setdefault((env, "+".join([algo, *rest]), CUT_FACTOR), []).append((label, members))
        for diff in rest:
            base = "+".join([algo, *(d for d in label.split("+")[1:] if d != diff)])
            axes.setdefault((env, base, diff.split("=", 1)[0]), []).append((label, members))
    for (env, base, _), entries in axes.items():
        if (env, base) in groups:
            entries.insert(0, (base, groups[(env, base)]))
    return {key: entries for key, entries in axes.items() if len([e for e in entries if e[0] != key[1]]) >= 2}


def factor_value(label: str, members: list[Run], factor: str) -> str:
    """The value an arm of an ablation sets its factor to: the cut in words, or the field's value."""
    if factor == CUT_FACTOR:
        return members[0].cut
    return next(d.split("=", 1)[1] for d in label.split("+")[1:] if d.split("=", 1)[0] == factor)


def identical_curves(entries: list[tuple[str, list[Run]]], key: str = "test_success") -> list[list[str]]:
    """Groups of method names whose curves are the same point for point on every seed (they draw as one line)."""
    seen: dict[tuple, list[str]] = {}
    for _, members in entries:
        curve = tuple((r.seed, *(tuple(v) for v in r.series(key))) for r in members)
        seen.setdefault(curve, []).append(members[0].method)
    return [names for names in seen.values() if len(names) > 1]


def plot_ablations(runs: list[Run], out_dir: Path, colours: dict[str, str]) -> list[dict[str, Any]]:
    """One figure and one table per ablation (:func:`ablation_axes`): the curves of the base (thick, "base")
    and its arms, each in its name's colour, and beside them the final test success against the factor's
    value (mean and min-max over seeds; the base's range a grey band). Each entry: env, base, factor, path,
    caption and the table's rows (value, method, the summary cell, Δ of the mean from the base's)."""
    from pear.workflows.report_stats import MIN_SEEDS_CI, mean_ci

    out = []
    plt = _pyplot()
    for (env, base, factor), entries in sorted(ablation_axes(runs).items(), key=lambda kv: (paper_order(kv[0][0]),
                                                                                               paper_order(kv[0][1]), kv[0][2])):
        base_entry = [(label, m) for label, m in entries if label == base]
        swept = sorted([(label, m) for label, m in entries if label != base],
                       key=lambda e: value_key(factor_value(e[0], e[1], factor)))
        fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10.5, 4.0), gridspec_kw={"width_ratios": [1.5, 1]},
                                      layout="constrained")
        for label, members in base_entry + swept:
            steps, vals = aligned(members, "test_success")
            if len(steps):
                _draw_curve(ax, steps, vals, members[0].method + (" (base)" if label == base else ""),
                            colours[members[0].method], len(members), bold=label == base)
        # a base that did not run is named as its arms would be, its cut theirs (unless the cut is the factor)
        base_name = (base_entry[0][1][0].method if base_entry else
                     method_name(base, "" if factor == CUT_FACTOR else swept[0][1][0].cut))
        ax.set_xlabel("environment steps")
        ax.set_ylabel("test success")
        ax.set_title(_wrap(f"{env}: {base_name}, {factor}", 70), fontsize=10)
        _style_axis(ax, "test_success", [s for _, m in base_entry + swept for r in m for s in r.series("test_success")[0]])
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.2), frameon=False, ncol=1)
        values = [factor_value(label, m, factor) for label, m in swept]
        finals = [np.array([r.final() for r in members]) for _, members in swept]
        numeric = all(value_key(v)[0] == 0 for v in values)
        xs = [float(v) for v in values] if numeric else list(range(len(values)))
        for x, f, (_, members) in zip(xs, finals, swept):
            ax2.errorbar([x], [f.mean()], yerr=[[f.mean() - f.min()], [f.max() - f.mean()]], fmt="o",
                         color=colours[members[0].method], capsize=3)
        bf = np.array([r.final() for r in base_entry[0][1]]) if base_entry else None
        if bf is not None:
            ax2.axhspan(bf.min() - 0.005, bf.max() + 0.005, color="0.88", zorder=0)
            ax2.axhline(bf.mean(), color=REFERENCE_GREY, lw=1)
        if numeric and len(xs) > 1 and min(xs) > 0 and max(xs) / min(xs) >= 20:
            ax2.set_xscale("log")
        if not numeric:
            ax2.set_xticks(xs, [_wrap(v, 14) for v in values], fontsize=7)
            ax2.set_xlim(-0.5, len(xs) - 0.5)
        ax2.set_xlabel(factor)
        ax2.set_ylabel("final test success")
        ax2.set_ylim(-0.02, 1.02)
        ax2.grid(alpha=0.3)
        path = out_dir / f"ablation_{env}_{base}_{factor}.png"
        fig.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(fig)
        table = []
        for label, members in base_entry + swept:
            f = np.array([r.final() for r in members])
            table.append({"value": factor_value(label, members, factor) if label != base or factor == CUT_FACTOR else "base",
                          "method": members[0].method, "base": label == base, "n": len(f), "mean": float(f.mean()),
                          "min": float(f.min()), "max": float(f.max()),
                          "mean_ci95": list(mean_ci(f)) if len(f) >= MIN_SEEDS_CI else None,
                          "delta": None if bf is None or label == base else float(f.mean() - bf.mean())})
        same = identical_curves(base_entry + swept)
        note = "".join(f" Identical curves (drawn as one line): {' = '.join(names)}." for names in same)
        out.append({"env": env, "base": base, "base_method": base_name, "factor": factor, "path": path, "rows": table,
                    "caption": f"{base_name} on {env} with {factor} changed: test success over training (mean line, "
                               f"min-max band over seeds; the base thick) and the final test success against {factor} "
                               f"(the base's mean and range in grey).{note}"})
    return out


def plot_intervals(runs: list[Run], out_dir: Path, colours: dict[str, str], key: str = "test_success") -> Path | None:
    """rliable's aggregate interval plot, laid out by its own helper with room for its labels: IQM and mean over
    every (seed, env) final score of the methods of one comparison (:func:`comparison`), with
    stratified-bootstrap 95% CIs."""
    from rliable import library as rly
    from rliable import metrics, plot_utils

    from pear.workflows.report_stats import comparison

    scores, envs = comparison(runs, key)
    if not scores:
        return None
    np.random.seed(0)
    points, cis = rly.get_interval_estimates(
        scores, lambda x: np.array([metrics.aggregate_iqm(x), metrics.aggregate_mean(x)]), reps=2000)
    plt = _pyplot()
    names = {a: group(runs)[(envs[0], a)][0].method for a in scores}
    labels = list(scores)
    fig, axes = plot_utils.plot_interval_estimates(
        {names[a]: points[a] for a in labels}, {names[a]: cis[a] for a in labels}, metric_names=["IQM", "mean"],
        algorithms=[names[a] for a in labels], colors={names[a]: colours[names[a]] for a in labels},
        xlabel="final test success", subfigure_width=3.6, row_height=0.6, wspace=0.25)
    for text in list(fig.texts):  # the helper's figure-level x label sits on the tick labels of a short figure
        text.remove()
    for ax in axes:
        ax.set_xlabel("final test success", fontsize=12)
        ax.title.set_fontsize(14)
        ax.tick_params(labelsize=11)
    fig.set_size_inches(7.2, max(2.6, 0.6 * len(labels) + 1.4))
    path = out_dir / "aggregate_intervals.png"
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def plot_profiles(runs: list[Run], out_dir: Path, colours: dict[str, str], key: str = "test_success") -> Path | None:
    """rliable's performance profiles of the methods of one comparison (:func:`comparison`): the fraction of
    (seed, env) runs whose final score exceeds tau, with stratified-bootstrap 95% bands."""
    from matplotlib.lines import Line2D
    from rliable import library as rly
    from rliable import plot_utils

    from pear.workflows.report_stats import comparison

    scores, envs = comparison(runs, key)
    if not scores:
        return None
    plt = _pyplot()
    taus = np.linspace(0.0, 1.0, 41)
    np.random.seed(0)
    profiles, cis = rly.create_performance_profile(scores, taus, reps=2000)
    names = {a: group(runs)[(envs[0], a)][0].method for a in scores}
    fig, ax = plt.subplots(figsize=(6, 3.6))
    plot_utils.plot_performance_profiles(profiles, taus, performance_profile_cis=cis, ax=ax,
                                         colors={a: colours[names[a]] for a in scores},
                                         xlabel=r"final test success rate $\tau$",
                                         ylabel=r"fraction of runs with score $> \tau$")
    ax.legend(handles=[Line2D([], [], color=colours[names[a]], lw=2.4 if a in PEAR_LABELS else 1.4,
                              label=f"{names[a]} ({len(v)} seeds × {v.shape[1]} envs)")
                       for a, v in scores.items()], fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0),
              frameon=False)
    ax.set_title(_wrap("performance profiles over " + ", ".join(envs), 60), fontsize=10)
    path = out_dir / "performance_profiles.png"
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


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
            p["pixels"] = {"subgoals": env.project(np.array(p["subgoals"])).tolist() if p["subgoals"] else [],
                           "reached": env.project(np.array(p["reached"])).tolist() if p["reached"] else []}
    finally:
        env.close()
    title_px, legend_px = 40, 36
    fig, axes = plt.subplots(1, len(images), dpi=100, squeeze=False,
                             figsize=(len(images) * width / 100, (height + title_px + legend_px) / 100))
    for ax, image, p in zip(axes[0], images, panels):
        ax.imshow(image)
        # each subgoal numbered in the order proposed and joined to where the low level got c steps later
        pixels = p.pop("pixels")
        for k, (sg, reached) in enumerate(zip(pixels["subgoals"], pixels["reached"]), 1):
            ax.plot([sg[0], reached[0]], [sg[1], reached[1]], color="white", lw=1.0, alpha=0.9)
            ax.annotate(str(k), sg, xytext=(4, -4), textcoords="offset points", fontsize=8, color="black",
                        bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8})
        ax.set_xlim(0, image.shape[1])
        ax.set_ylim(image.shape[0], 0)
        ax.set_axis_off()
        ax.set_title(f"{split} configuration {index}, {p['env_steps']:,} env steps: "
                     f"{'success' if p['success'] else 'failure'} ({len(p['subgoals'])} subgoals)", fontsize=11)
    from matplotlib.patches import Patch
    first, last = subgoal_colours(2)
    legend = [(GOAL_RGBA, "goal"), (START_RGBA, "start"), (first, "first subgoal (1, 2, ... in order)"),
              (last, "last subgoal"), (REACHED_RGBA, "reached after c steps (joined to its subgoal)")]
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
