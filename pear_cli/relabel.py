"""`pear relabel`: dump the subgoal dataset D_g a run's current low-level critic gives for a demo file."""

from __future__ import annotations

from pathlib import Path

import typer

from pear.errors import UsageError
from pear_cli.common import out_console, print_json


def register(app: typer.Typer) -> None:
    app.command("relabel")(relabel)


def relabel(
    run: Path = typer.Option(..., "--run", help="Run folder written by `pear train` (hierarchical algorithms)."),
    demos: Path = typer.Option(..., "--demos", help="Demo HDF5 file (train split is relabeled)."),
    out: Path = typer.Option(..., "--out", "-o", help="Output D_g HDF5 file."),
    as_json: bool = typer.Option(False, "--json", help="Print a JSON summary."),
) -> None:
    """Relabel demos with the run's checkpoint (its relabel settings) and write D_g with the Q values used."""
    import numpy as np

    from pear.learn.agents import HierarchicalAgent
    from pear.learn.relabel import ScoreRecorder, build_subgoal_data, write_subgoal_file
    from pear.learn.run_folder import CHECKPOINT
    from pear.learn.trainer import load_run

    if not demos.exists():
        raise UsageError(f"demo file not found: {demos}")
    trainer, cfg = load_run(run, demos_path=str(demos))
    agent = trainer.agent
    if not isinstance(agent, HierarchicalAgent) or cfg.relabel.mode == "none":
        raise UsageError(f"{run} trains {cfg.algo}, which has no subgoal relabeling")
    recorder = ScoreRecorder()
    subgoals = agent.subgoal_lists(recorder=recorder)
    dg = build_subgoal_data(agent.demos, subgoals, agent.spec.reward_fn)
    attrs = {"run": str(run), "checkpoint": str(run / CHECKPOINT), "env_steps": trainer.env_steps,
             "demos": str(demos), "relabel": cfg.relabel.mode, "q_thresh": cfg.relabel.q_thresh,
             "normalize": cfg.relabel.normalize, "choose": cfg.relabel.choose, "action": cfg.relabel.action,
             "max_window": agent.window_cap(), "fixed_window": cfg.relabel.window or agent.spec.c}
    write_subgoal_file(out, dg, [len(d) for d in agent.demos], recorder, attrs)
    seg = [np.diff(np.concatenate([[0], s])) for s in subgoals]
    summary = {"out": str(out), "num_demos": len(subgoals), "rows": len(dg),
               "mean_segment": float(np.mean(np.concatenate(seg))), "subgoals_per_demo": float(np.mean([len(s) for s in subgoals])),
               **attrs}
    if as_json:
        print_json(summary)
    else:
        for k, v in summary.items():
            out_console.print(f"{k}: {v}")
