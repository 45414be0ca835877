"""The level-swap diagnostic replaces the level it names and leaves the other one alone."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

from pear.learn.evaluation import rollout
from pear.learn.presets import resolve
from pear.learn.trainer import Trainer

from pointmass import ENV, write_demos

SMALL = {"steps": 150, "eval_every": 150, "eval_episodes": 2, "eval_train_episodes": 1, "final_eval_episodes": 2,
         "repopulate_every": 150, "hidden": (16, 16), "batch_size": 16, "updates_per_episode": 1, "n_demos": 4}


def _level_swap():
    path = Path(__file__).resolve().parents[1] / "diagnostics" / "level_swap.py"
    spec = importlib.util.spec_from_file_location("level_swap", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_goal_subgoals_sends_the_trained_low_level_to_the_episodes_goal(tmp_path):
    level_swap = _level_swap()
    cfg = resolve("pear-irl", ENV, "cpu", {**SMALL, "demos": str(write_demos(tmp_path / "pm.h5", 6))})
    trainer = Trainer(cfg, tmp_path / "run")
    trainer.run()
    env, agent = trainer.eval_env, trainer.agent
    state = level_swap.swap(agent, env, ENV, "goal-subgoals", "test", {})
    assert "act" in vars(agent.high) and "act" not in vars(agent.low)  # only the high level is replaced
    for index in range(3):
        goal = env.reset(options={"split": "test", "index": index})[0]["desired_goal"]
        state["index"] = index
        rollout(env, agent, "test", index, deterministic=True, learn=False)
        subgoals = np.array([s for s, _ in agent.history])
        assert len(subgoals) >= 1
        named = np.clip(goal, agent.spec.goal_low, agent.spec.goal_high)  # as near as a proposal can name it
        np.testing.assert_allclose(subgoals, np.broadcast_to(named, subgoals.shape), atol=1e-5)
