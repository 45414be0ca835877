"""`pear relabel`: the subgoal dataset D_g that a run's current low-level critic gives for a demo file."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from pear.errors import UsageError
from pear.outputs import atomic_output, check_output


def relabel_run(run: Path, demos: Path, out: Path, device: Any = "cpu", overwrite: bool = False) -> dict[str, Any]:
    """Relabel the train-split demos of ``demos`` with the checkpoint of ``run`` (its relabel settings),
    write D_g with the Q values used to ``out``; returns a summary of what was written.

    ``out`` follows pear.outputs: refused if it exists (unless ``overwrite``) or is one of the inputs (the
    demo file, the run folder's files), locked while the work runs, written to a temporary and renamed."""
    from pear.learn.agents import HierarchicalAgent
    from pear.learn.relabel import ScoreRecorder, build_subgoal_data, write_subgoal_file
    from pear.learn.run_folder import CHECKPOINT
    from pear.learn.trainer import load_run

    run, demos, out = Path(run), Path(demos), Path(out)
    if not demos.exists():
        raise UsageError(f"demo file not found: {demos}")
    inputs = [demos, run, *(p for p in run.rglob("*") if p.is_file())] if run.is_dir() else [demos, run]
    check_output(out, overwrite=overwrite, inputs=inputs)
    trainer, cfg = load_run(run, demos_path=str(demos), device=device)
    agent = trainer.agent
    if not isinstance(agent, HierarchicalAgent) or cfg.relabel.mode == "none":
        raise UsageError(f"{run} trains {cfg.algo}, which has no subgoal relabeling")
    with atomic_output(out, overwrite=overwrite, inputs=inputs) as tmp:
        recorder = ScoreRecorder()
        subgoals = agent.subgoal_lists(recorder=recorder)
        dg = build_subgoal_data(agent.demos, subgoals, agent.spec.reward_fn)
        attrs = {"run": str(run), "checkpoint": str(run / CHECKPOINT), "env_steps": trainer.env_steps,
                 "demos": str(demos), "relabel": cfg.relabel.mode, "q_thresh": cfg.relabel.q_thresh,
                 "normalize": cfg.relabel.normalize, "choose": cfg.relabel.choose, "action": cfg.relabel.action,
                 "max_window": agent.window_cap(), "fixed_window": cfg.relabel.window or agent.spec.c}
        write_subgoal_file(tmp, dg, [len(d) for d in agent.demos], recorder, attrs)
    seg = np.concatenate([np.diff(np.concatenate([[0], s])) for s in subgoals])
    return {"out": str(out), "num_demos": len(subgoals), "rows": len(dg), "mean_segment": float(np.mean(seg)),
            "subgoals_per_demo": float(np.mean([len(s) for s in subgoals])), **attrs}
