"""`pear relabel`: the subgoal dataset D_g that a run's current low-level critic gives for a demo file."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from pear.errors import UsageError


def relabel_run(run: Path, demos: Path, out: Path, device: Any = "cpu") -> dict[str, Any]:
    """Relabel the train-split demos of ``demos`` with the checkpoint of ``run`` (its relabel settings),
    write D_g with the Q values used to ``out``; returns a summary of what was written."""
    from pear.learn.agents import HierarchicalAgent
    from pear.learn.relabel import ScoreRecorder, build_subgoal_data, write_subgoal_file
    from pear.learn.run_folder import CHECKPOINT
    from pear.learn.trainer import load_run

    if not demos.exists():
        raise UsageError(f"demo file not found: {demos}")
    trainer, cfg = load_run(run, demos_path=str(demos), device=device)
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
    seg = np.concatenate([np.diff(np.concatenate([[0], s])) for s in subgoals])
    return {"out": str(out), "num_demos": len(subgoals), "rows": len(dg), "mean_segment": float(np.mean(seg)),
            "subgoals_per_demo": float(np.mean([len(s) for s in subgoals])), **attrs}
