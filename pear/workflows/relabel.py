"""`pear relabel`: the subgoal dataset D_g that a run's current low-level critic gives for a demo file."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from pear.errors import UsageError
from pear.outputs import atomic_output, check_output


def relabel_run(run: Path, demos: Path, out: Path, device: Any = "cpu", overwrite: bool = False,
                sets: dict[str, Any] | None = None) -> dict[str, Any]:
    """Relabel the train-split demos of ``demos`` with the checkpoint of ``run`` (its relabel settings, or
    those ``sets`` changes: relabel fields only, by flat or dotted name), write D_g with the Q values used to
    ``out``; returns the statistics of the cut (as training logs them) and the settings it used.

    ``out`` follows pear.outputs: refused if it exists (unless ``overwrite``) or is one of the inputs (the
    demo file, the run folder's files), locked while the work runs, written to a temporary and renamed."""
    from pear.learn.agents import HierarchicalAgent
    from pear.learn.config import FIELDS, TrainConfig, check_applies, flatten
    from pear.learn.relabel import ScoreRecorder, build_subgoal_data, write_subgoal_file
    from pear.learn.run_folder import CHECKPOINT
    from pear.learn.trainer import load_run

    run, demos, out = Path(run), Path(demos), Path(out)
    sets = flatten(sets or {})
    foreign = sorted(k for k in sets if FIELDS[k][0] != "relabel")
    if foreign:
        raise UsageError(f"pear relabel --set takes relabel fields only, not {', '.join(foreign)} "
                         "(`pear train --show-config` lists the relabel group)")
    if not demos.exists():
        raise UsageError(f"demo file not found: {demos}")
    inputs = [demos, run, *(p for p in run.rglob("*") if p.is_file())] if run.is_dir() else [demos, run]
    check_output(out, overwrite=overwrite, inputs=inputs)
    trainer, cfg = load_run(run, demos_path=str(demos), device=device)
    agent = trainer.agent
    if sets:
        cfg = agent.cfg = check_applies(TrainConfig.from_dict({**json.loads(cfg.to_json()), **sets}), sets)
    if not isinstance(agent, HierarchicalAgent) or cfg.relabel.mode == "none":
        raise UsageError(f"{run} trains {cfg.algo}, which has no subgoal relabeling")
    with atomic_output(out, overwrite=overwrite, inputs=inputs) as tmp:
        recorder = ScoreRecorder()
        cut = agent.segments(recorder=recorder)
        dg = build_subgoal_data(agent.demos, cut.subgoals, agent.spec.reward_fn)
        attrs = {"run": str(run), "checkpoint": str(run / CHECKPOINT), "env_steps": trainer.env_steps,
                 "demos": str(demos), "relabel": cfg.relabel.mode, "q_thresh": cfg.relabel.q_thresh,
                 "reach": cfg.relabel.reach, "threshold": agent.threshold(),
                 "normalize": cfg.relabel.normalize and cfg.relabel.reach == 0, "choose": cfg.relabel.choose,
                 "action": cfg.relabel.action, "max_window": agent.window_cap(),
                 "fixed_window": cfg.relabel.window or agent.spec.c}
        write_subgoal_file(tmp, dg, [len(d) for d in agent.demos], recorder, attrs)
    return {"out": str(out), "rows": len(dg), **cut.stats(), **attrs}
