"""The report's figures: curves over training (success, non-stationarity, subgoals per demo), demo 0's
segments, ablation figures, performance profiles and the subgoal pictures rendered from a run's snapshots."""

from __future__ import annotations

import zlib
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from pear.errors import DataError, UsageError
from pear.learn.run_folder import DEMO0_FILE, METRICS, read_json
from pear.workflows.report_runs import RELABEL_PREFIX, Run, group, paper_success, relabel_entries, value_key
from pear.workflows.report_stats import MIN_SEEDS_CI, PEAR_LABELS, aligned, chosen_entries, score_matrices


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


#: one fixed colour per method in every figure of every report: PEAR's two first, then the paper's baselines
BASE_COLOURS = {"pear-irl": "#1f77b4", "pear-bc": "#ff7f0e", "rpl": "#2ca02c", "hac": "#d62728", "raps": "#9467bd",
                "dac": "#8c564b", "hier": "#e377c2", "hier-neg": "#7f7f7f", "flat": "#bcbd22", "bc": "#17becf"}
#: the colours of every other label (variants, ablation algorithms), chosen by a hash of the label
VARIANT_COLOURS = ("#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173", "#5254a3", "#b5cf6b", "#e7ba52",
                   "#ad494a", "#a55194", "#636363", "#9c9ede", "#cedb9c", "#e7969c", "#de9ed6", "#bd9e39")
#: the most curves one axis holds; more go into small multiples
MAX_CURVES = 6


def method_colour(label: str, taken: Iterable[str] = ()) -> str:
    """The colour of a method's label: fixed for the paper's methods, else from a hash of the label, the
    next free one where another curve of the same axis (``taken``) has it already."""
    if label in BASE_COLOURS:
        return BASE_COLOURS[label]
    taken = set(taken)
    start = zlib.crc32(label.encode())
    for k in range(len(VARIANT_COLOURS)):
        colour = VARIANT_COLOURS[(start + k) % len(VARIANT_COLOURS)]
        if colour not in taken:
            return colour
    return VARIANT_COLOURS[start % len(VARIANT_COLOURS)]


def axis_colours(labels: Sequence[str]) -> dict[str, str]:
    """Colours of the labels drawn on one axis: the fixed ones first, then the others without clashes."""
    out = {label: BASE_COLOURS[label] for label in labels if label in BASE_COLOURS}
    for label in labels:
        if label not in out:
            out[label] = method_colour(label, out.values())
    return out


def _draw_curve(ax, steps: np.ndarray, vals: np.ndarray, label: str, colour: str, n: int) -> None:
    mean = vals.mean(0)
    pear = label in PEAR_LABELS  # PEAR itself stands out: thicker, on top
    # the end value in the legend: curves that coincide (several methods at 0) stay readable there
    ax.plot(steps, mean, color=colour, lw=2.4 if pear else 1.4, zorder=3 if pear else 2,
            label=f"{label} (n={n}, end {mean[-1]:.2f})")
    ax.fill_between(steps, vals.min(0), vals.max(0), color=colour, alpha=0.18, lw=0)


def _style_axis(ax, key: str) -> None:
    ax.xaxis.set_major_formatter(_thousands())
    if key.endswith("success"):
        ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)


def _plot_groups(groups: list[tuple[str, list[Run]]], key: str, title: str, path: Path,
                 paper: dict[str, float] | None = None, colours: dict[str, str] | None = None) -> Path | None:
    """One figure: for each (label, runs) the mean curve over seeds and its min-max band, each label in its
    fixed colour (or ``colours``), the paper's number (``paper``: label -> success) a dashed line in the
    same colour. Up to MAX_CURVES curves share one axis; more go into small multiples, one panel per label
    with the first label (the preset, or PEAR) in grey on every panel for reference. The legend sits
    below the axes."""
    curves = [(label, members, *aligned(members, key)) for label, members in groups]
    curves = [c for c in curves if len(c[2])]
    if not curves:
        return None
    plt = _pyplot()
    colours = colours or axis_colours([c[0] for c in curves])
    paper = paper or {}
    if len(curves) <= MAX_CURVES:
        fig, ax = plt.subplots(figsize=(6.4, 3.8))
        for label, members, steps, vals in curves:
            _draw_curve(ax, steps, vals, label, colours[label], len(members))
            if label in paper:
                ax.axhline(paper[label], color=colours[label], ls="--", lw=1, label=f"{label}: paper {paper[label]:.2f}")
        ax.set_xlabel("environment steps")
        ax.set_ylabel(YLABELS.get(key, key))
        ax.set_title(title)
        _style_axis(ax, key)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, -0.2), frameon=False, ncol=2)
    else:
        cols = 4
        rows = -(-len(curves) // cols)
        fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.5 * rows), sharex=True, sharey=True, squeeze=False)
        ref_label, ref_members, ref_steps, ref_vals = curves[0]
        for ax, (label, members, steps, vals) in zip(axes.flat, curves):
            if label != ref_label:
                ax.plot(ref_steps, ref_vals.mean(0), color="0.6", lw=1.2, label=f"{ref_label} (reference)")
            _draw_curve(ax, steps, vals, label, colours[label], len(members))
            if label in paper:
                ax.axhline(paper[label], color=colours[label], ls="--", lw=1)
            ax.set_title(f"{label}\n(n={len(members)}, end {vals.mean(0)[-1]:.2f})", fontsize=8)
            ax.tick_params(labelsize=7)
            _style_axis(ax, key)
        for ax in list(axes.flat)[len(curves):]:
            ax.set_axis_off()
        fig.suptitle(f"{title}: {YLABELS.get(key, key)} over environment steps; grey: {ref_label}", fontsize=10)
        fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def plot_curves(runs: list[Run], out_dir: Path, key: str = "test_success") -> list[tuple[str, Path]]:
    """One figure per env, (env, path): mean line and min-max band over seeds, one fixed colour per method,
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

    written = [(env, _plot_groups(algos, key, env, out_dir / f"{key.replace('/', '_')}_{env}.png",
                                  paper(env, [a for a, _ in algos]))) for env, algos in by_env.items()]
    return [(env, w) for env, w in written if w is not None]


def plot_relabel(runs: list[Run], out_dir: Path) -> list[tuple[str, Path]]:
    """One figure per env whose runs logged re-populations: mean subgoals per demo over training."""
    logged = [r for r in runs if relabel_entries(r)]
    return plot_curves(logged, out_dir, RELABEL_PREFIX + "subgoals_mean") if logged else []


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


def plot_demo_segments(runs: list[Run], out_dir: Path) -> list[tuple[str, Path]]:
    """One demo-segments picture per (env, algorithm), (env, path): its lowest seed's run."""
    written = []
    for (env, algo), members in sorted(group(runs).items()):
        run = min(members, key=lambda r: r.seed)
        path = demo_segments_picture(run, out_dir / f"demo_segments_{env}_{algo}_s{run.seed}.png")
        if path is not None:
            written.append((env, path))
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


def _swept_value(label: str, name: str) -> str:
    return next(d.split("=", 1)[1] for d in label.split("+")[1:] if d.split("=", 1)[0] == name)


def identical_curves(entries: list[tuple[str, list[Run]]], key: str = "test_success") -> list[list[str]]:
    """Groups of labels whose curves are the same point for point on every seed (they draw as one line)."""
    seen: dict[tuple, list[str]] = {}
    for label, members in entries:
        curve = tuple((r.seed, *(tuple(v) for v in r.series(key))) for r in members)
        seen.setdefault(curve, []).append(label)
    return [labels for labels in seen.values() if len(labels) > 1]


def plot_ablations(runs: list[Run], out_dir: Path) -> list[tuple[str, Path, str]]:
    """One figure per ablation axis (:func:`ablation_axes`), with its caption: the curves in a graded colour
    in the swept value's order (the base in its method's colour), and beside them the final test success against the
    value (mean and min-max over seeds; the base as a grey band). Identical curves are named in the caption."""
    from matplotlib import colormaps

    out = []
    plt = _pyplot()
    for (env, base, name), entries in sorted(ablation_axes(runs).items()):
        base_entry = [(label, m) for label, m in entries if label == base]
        swept = sorted([(label, m) for label, m in entries if label != base],
                       key=lambda e: value_key(_swept_value(e[0], name)))
        if not swept:
            continue
        shades = colormaps["viridis"](np.linspace(0.0, 0.85, len(swept)))
        colours = {label: matplotlib_hex(c) for (label, _), c in zip(swept, shades)}
        fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10.5, 3.8), gridspec_kw={"width_ratios": [1.5, 1]})
        for label, members in base_entry + swept:
            steps, vals = aligned(members, "test_success")
            if len(steps):
                _draw_curve(ax, steps, vals, label, colours.get(label) or method_colour(label), len(members))
        ax.set_xlabel("environment steps")
        ax.set_ylabel(YLABELS["test_success"])
        ax.set_title(f"{env}: {base}, {name}", fontsize=10)
        _style_axis(ax, "test_success")
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.2), frameon=False, ncol=2)
        values = [_swept_value(label, name) for label, _ in swept]
        finals = [np.array([r.final() for r in members]) for _, members in swept]
        numeric = all(value_key(v)[0] == 0 for v in values)
        xs = [float(v) for v in values] if numeric else list(range(len(values)))
        for x, f, c in zip(xs, finals, shades):
            ax2.errorbar([x], [f.mean()], yerr=[[f.mean() - f.min()], [f.max() - f.mean()]], fmt="o", color=c, capsize=3)
        if base_entry:
            bf = np.array([r.final() for r in base_entry[0][1]])
            ax2.axhspan(bf.min(), bf.max(), color="0.85", zorder=0)
            ax2.axhline(bf.mean(), color="0.4", lw=1)
        if numeric and len(xs) > 1 and min(xs) > 0 and max(xs) / min(xs) >= 20:
            ax2.set_xscale("log")
        if not numeric:
            ax2.set_xticks(xs, values, fontsize=7)
        ax2.set_xlabel(name)
        ax2.set_ylabel("final test success")
        ax2.set_ylim(-0.02, 1.02)
        ax2.grid(alpha=0.3)
        path = out_dir / f"ablation_{env}_{base}_{name}.png"
        fig.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(fig)
        same = identical_curves(base_entry + swept)
        note = "".join(f" Identical curves (drawn as one line): {' = '.join(labels)}." for labels in same)
        out.append((env, path, f"{base} on {env} with {name} changed: test success over training (mean line, min-max "
                          f"band over seeds; colours graded by {name}, the base in its own colour) and the final test "
                          f"success against {name} (the base's mean and range in grey).{note}"))
    return out


def plot_intervals(runs: list[Run], out_dir: Path, key: str = "test_success") -> Path | None:
    """rliable's aggregate interval plot: IQM and mean over every (seed, env) final score per method, with
    stratified-bootstrap 95% CIs, for the methods with MIN_SEEDS_CI seeds on two or more envs."""
    from rliable import library as rly
    from rliable import metrics, plot_utils

    scores = {a: m for a, (_, seeds, m) in score_matrices(runs, key).items() if len(seeds) >= MIN_SEEDS_CI}
    if not scores:
        return None
    np.random.seed(0)
    points, cis = rly.get_interval_estimates(
        scores, lambda x: np.array([metrics.aggregate_iqm(x), metrics.aggregate_mean(x)]), reps=2000)
    plt = _pyplot()
    labels = list(scores)
    fig, axes = plot_utils.plot_interval_estimates(points, cis, metric_names=["IQM", "mean"], algorithms=labels,
                                                  colors=axis_colours(labels), xlabel="final test success",
                                                  subfigure_width=3.4, row_height=0.42)
    fig.suptitle("over envs: " + "; ".join(f"{a} {scores[a].shape[1]} envs x {len(scores[a])} seeds" for a in labels),
                 fontsize=8, y=1.02)
    path = out_dir / "aggregate_intervals.png"
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def matplotlib_hex(rgba: Sequence[float]) -> str:
    from matplotlib.colors import to_hex

    return to_hex(rgba)


def plot_profiles(runs: list[Run], out_dir: Path, key: str = "test_success") -> Path | None:
    """rliable's performance profiles: for each algorithm with runs on two or more envs, the fraction of
    (seed, env) runs whose final score exceeds tau, with stratified-bootstrap 95% bands."""
    from rliable import library as rly
    from rliable import plot_utils

    scores = {a: m for a, (_, _, m) in score_matrices(runs, key).items()}
    if not scores:
        return None
    plt = _pyplot()
    taus = np.linspace(0.0, 1.0, 41)
    np.random.seed(0)
    profiles, cis = rly.create_performance_profile(scores, taus, reps=2000)
    fig, ax = plt.subplots(figsize=(6, 3.6))
    plot_utils.plot_performance_profiles(profiles, taus, performance_profile_cis=cis, ax=ax,
                                         colors=(colours := axis_colours(list(scores))),
                                         xlabel=r"final test success rate $\tau$",
                                         ylabel=r"fraction of runs with score $> \tau$")
    from matplotlib.lines import Line2D
    ax.legend(handles=[Line2D([], [], color=colours[a], lw=2.4 if a in PEAR_LABELS else 1.4,
                              label=f"{a} ({len(v)} seed{'s' * (len(v) > 1)} x {v.shape[1]} envs)")
                       for a, v in scores.items()], fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0),
              frameon=False)
    ax.set_title("performance profiles over all envs")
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
