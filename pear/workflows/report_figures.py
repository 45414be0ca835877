"""The report's figures: curves over training (success, non-stationarity, subgoals per demo), demo 0's
segments, ablation figures, performance profiles and the subgoal pictures rendered from a run's snapshots."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from pear.errors import DataError, UsageError
from pear.learn.run_folder import DEMO0_FILE, METRICS, read_json
from pear.workflows.report_runs import RELABEL_PREFIX, Run, group, relabel_entries
from pear.workflows.report_stats import aligned, task_aggregates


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
