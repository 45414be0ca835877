"""Which level of a hierarchical run fails on held-out configurations? Any env with a scripted expert.

For a run folder (checkpoint) and N configurations of a split, with the deterministic actor, four ways to
act, each reported as success rate and as the share of segments whose subgoal the low level reached
(within the env's delta after its c steps):

- ``agent``: the trained pair, as `pear eval` runs it.
- ``expert-subgoals``: the high level replaced by the expert's own trajectory on the same configuration
  (segment k's subgoal is the achieved goal the expert had after (k+1)·c steps, the subgoals a fixed
  window of c would cut from its demo): the trained low level alone, given subgoals it can reach.
- ``goal-subgoals``: the high level replaced by the episode's own goal (every segment's subgoal is the
  desired goal, clipped to the subgoal box as any proposal is; what a single-segment relabeler teaches
  the high level to propose): the trained low level sent straight to the goal, against ``agent``, whose
  intermediate subgoals it must hit on the way.
- ``expert-low`` (pick and rope, whose experts act toward any goal): the low level replaced by the expert
  acting toward the proposed subgoal: the trained high level alone.
- ``expert``: the expert alone (its success on these configurations, the ceiling of imitation).

If ``expert-subgoals`` succeeds where ``agent`` fails, the high level's subgoals are what fails; if it
fails too, the low level does. Usage:

    python diagnostics/level_swap.py runs/pear-irl-bin-s0 --episodes 30 [--split test] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np
import torch

import pear.envs
from pear.experts import make_expert
from pear.learn.evaluation import rollout
from pear.learn.trainer import load_run

#: the modes that replace one level of the trained pair
SWAPS = ("expert-subgoals", "goal-subgoals", "expert-low")
#: tasks (every version) whose expert reaches whatever goal it is given, so it can stand in for the low level
GOAL_FOLLOWING = ("pick", "rope")


def expert_episode(env, name: str, split: str, index: int) -> tuple[bool, np.ndarray]:
    """(success, achieved goals after each step) of the expert on one configuration."""
    expert = make_expert(name)
    obs, _ = env.reset(options={"split": split, "index": index})
    expert.reset(env, obs)
    ags = [obs["achieved_goal"].copy()]
    for _ in range(env.horizon):
        obs, _, _, _, _ = env.step(expert.act(obs))
        ags.append(obs["achieved_goal"].copy())
    return bool(env.success(obs["achieved_goal"], obs["desired_goal"])), np.asarray(ags)


def swap(agent, env, name: str, mode: str, split: str, env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """Replace the agent's high or low level for ``mode``; returns the swap's state, whose ``index`` the
    caller sets to the configuration of the next episode (the expert replays the same one)."""
    c = agent.spec.c
    state: dict[str, Any] = {}
    reset, act = agent.reset, agent.act
    expert_env = pear.envs.make(name, **env_kwargs) if mode == "expert-subgoals" else None

    def reset_with(obs):
        state["k"], state["obs"] = 0, obs
        if mode == "expert-subgoals":
            _, state["ags"] = expert_episode(expert_env, name, split, state["index"])
        if mode == "expert-low":
            state["expert"] = make_expert(name)
            state["expert"].reset(env, obs)
        reset(obs)

    def act_with(obs, deterministic):
        state["obs"] = obs
        return act(obs, deterministic)

    agent.reset, agent.act = reset_with, act_with
    if mode == "expert-subgoals":
        def high(obs, goal, deterministic):
            ags = state["ags"]
            state["k"] += 1
            return agent.to_unit(ags[min(state["k"] * c, len(ags) - 1)], state["obs"]["achieved_goal"])
        agent.high.act = high
    if mode == "goal-subgoals":
        agent.high.act = lambda obs, goal, deterministic: agent.to_unit(state["obs"]["desired_goal"],
                                                                         state["obs"]["achieved_goal"])
    if mode == "expert-low":
        def low(obs, subgoal, deterministic):
            expert = state["expert"]
            if hasattr(expert, "goal"):
                expert.goal = np.asarray(subgoal, dtype=np.float64)
            return expert.act({**state["obs"], "desired_goal": np.asarray(subgoal)})
        agent.low.act = low
    return state


def measure(run: str, mode: str, split: str, episodes: int) -> dict[str, Any]:
    trainer, cfg = load_run(run)
    env, agent = trainer.eval_env, trainer.agent
    if not hasattr(agent, "history"):
        raise SystemExit(f"{run}: needs a hierarchical run")
    name = pear.envs.resolve(cfg.env).name
    if mode == "expert-low" and pear.envs.family(name) not in GOAL_FOLLOWING:
        return {"mode": mode, "skipped": f"the {name} expert does not act toward an arbitrary subgoal"}
    state = swap(agent, env, name, mode, split, trainer.env_kwargs) if mode in SWAPS else {}
    succ, reach, failed = [], [], []
    for index in range(episodes):
        if mode == "expert":
            ok, _ = expert_episode(env, name, split, index)
        else:
            state["index"] = index
            ok, _, _ = rollout(env, agent, split, index, deterministic=True, learn=False)
            sub, got = map(np.asarray, zip(*agent.history))
            reach.append(float(np.mean(env.goal_distance(got, sub) <= env.delta)))
        succ.append(ok)
        if not ok:
            failed.append(index)
    return {"mode": mode, "split": split, "episodes": episodes, "success": float(np.mean(succ)),
            "subgoal_reached": float(np.mean(reach)) if reach else None, "failed": failed}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", help="run folder of a hierarchical run (with its checkpoint)")
    p.add_argument("--episodes", type=int, default=30, help="configurations of the split")
    p.add_argument("--split", default="test", choices=("train", "valid", "test"))
    p.add_argument("--modes", default="agent,expert-subgoals,expert-low,expert", help="comma-separated")
    p.add_argument("--json", help="also write the results to this JSON file")
    args = p.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    results = [measure(args.run, m, args.split, args.episodes) for m in args.modes.split(",")]
    for r in results:
        if "skipped" in r:
            print(f"{r['mode']:>16}: skipped ({r['skipped']})")
        else:
            reached = "" if r["subgoal_reached"] is None else f", subgoal reached {r['subgoal_reached']:.2f}"
            print(f"{r['mode']:>16}: success {r['success']:.2f}{reached} ({args.split}, {r['episodes']} configurations)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"run": args.run, "results": results}, f, indent=1)


if __name__ == "__main__":
    main()
