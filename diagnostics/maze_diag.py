"""Where does a hierarchical maze run fail on held-out layouts? (results/README.md, maze findings)

For a run folder (checkpoint) and N configurations of the train and test splits, with the deterministic
actor: success rate, how often the low level reaches its subgoal (within the env's delta after its c
steps), the share of proposed subgoals inside the walls' footprint (the gripper cannot stand there), how
far each lies from where the gripper stood when it was proposed, where failed episodes end (the goal's
room or another) and how far their last subgoal lies from the goal, and success when the goal's room is
next to the start's (one gate to pass) or diagonal to it (two gates). ``--high planner`` replaces the trained high
level by the expert's RRT planner (the subgoal is the point ``--reach`` metres along a path planned from
where the gripper stands): success then measures the trained low level alone. ``--low planner`` replaces
the low level instead (the expert's go-to controller along a path planned to each proposed subgoal):
success then measures the trained high level alone. For failed episodes it also reports whether they
deadlocked: from which high-level step on the gripper stays within 1 cm of where it ends, whether it
ends against a wall (footprint within 5 mm of one) and whether the straight line to its last subgoal
crosses a wall. ``--stochastic high`` / ``low`` lets that level act with its sampled (online) actor, the
other one staying deterministic: whether noise alone gets the pair out of such deadlocks. Usage:

    python diagnostics/maze_diag.py runs/pear-bc-maze-v0-s0 --episodes 20 [--high planner --reach 0.3] [--low planner]
                              [--stochastic high|low]
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from pear.experts.maze import RRTExpert
from pear.learn.evaluation import rollout
from pear.learn.trainer import load_run


def along(path: np.ndarray, dist: float) -> np.ndarray:
    """The point ``dist`` metres along a polyline (its end if it is shorter)."""
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    for a, b, length in zip(path[:-1], path[1:], seg):
        if dist <= length:
            return a + (b - a) * (dist / max(length, 1e-12))
        dist -= length
    return path[-1]


def use_planner(env, agent, high: bool, low: bool, reach: float) -> None:
    """Swap the agent's high and/or low level for the expert's planner (see the module docstring)."""
    planner = RRTExpert(seed=0)
    agent_obs: dict = {}  # the env observation of this step (the levels see only their own inputs)
    planned_for: list = [None]  # the subgoal the low-level planner's path leads to

    def plan_high(obs, goal, deterministic):
        pos = agent_obs["achieved_goal"]
        planner.reset(env, {"achieved_goal": pos, "desired_goal": goal})
        return agent.to_unit(np.array([*along(planner.path, reach), pos[2]]), pos)

    def plan_low(obs, subgoal, deterministic):
        if planned_for[0] is None or not np.array_equal(planned_for[0], subgoal):
            planner.reset(env, {"achieved_goal": agent_obs["achieved_goal"], "desired_goal": subgoal})
            planned_for[0] = subgoal.copy()
        return planner.act(agent_obs)

    act = agent.act

    def act_with_obs(obs, deterministic):
        agent_obs.update(obs)
        return act(obs, deterministic)

    agent.act = act_with_obs
    if high:
        agent.high.act = plan_high
    if low:
        agent.low.act = plan_low


def sample_level(level) -> None:
    """This level acts with its sampled actor even where the agent asks for the deterministic one."""
    act = level.act
    level.act = lambda obs, goal, deterministic: act(obs, goal, False)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", help="run folder of a hierarchical maze run")
    p.add_argument("--episodes", type=int, default=20, help="configurations per split")
    p.add_argument("--high", choices=("policy", "planner"), default="policy", help="who proposes the subgoals")
    p.add_argument("--low", choices=("policy", "planner"), default="policy", help="who reaches them")
    p.add_argument("--reach", type=float, default=0.3, help="--high planner: subgoal distance along the path (m)")
    p.add_argument("--stochastic", choices=("none", "high", "low"), default="none",
                   help="this trained level samples its actions (the other stays deterministic)")
    args = p.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    trainer, cfg = load_run(args.run)
    env, agent = trainer.eval_env, trainer.agent
    if cfg.env != "maze" or not hasattr(agent, "history"):
        raise SystemExit(f"{args.run}: needs a hierarchical maze run")
    use_planner(env, agent, args.high == "planner", args.low == "planner", args.reach)
    if args.stochastic != "none":
        sample_level(getattr(agent, args.stochastic))

    def room(cell: tuple[int, int]) -> tuple[int, int]:
        layout = env.layout()
        return int(cell[0] > layout["wall_col"]), int(cell[1] > layout["wall_row"])

    for split in ("train", "test"):
        succ, reach, in_wall, goal_room, diagonal, hop, last_sub = [], [], [], [], [], [], []
        stuck_from, at_wall, blocked = [], [], []
        for index in range(args.episodes):
            ok, _, _ = rollout(env, agent, split, index, deterministic=True, learn=False)
            sub, got = map(np.asarray, zip(*agent.history))
            start = np.concatenate([env.cell_center(*env.layout()["start"])[None], got[:-1]])
            hop.extend(np.linalg.norm(sub[:, :2] - start[:, :2], axis=1))
            reach.append(np.mean(env.goal_distance(got, sub) <= env.delta))
            in_wall.append(np.mean(~env.is_free(sub[:, :2])))
            succ.append(ok)
            start_room, end_room = room(env.layout()["start"]), room(env.layout()["goal"])
            diagonal.append(start_room[0] != end_room[0] and start_room[1] != end_room[1])
            if not ok:
                goal_room.append(room(env.cell_of(got[-1][:2])) == room(env.layout()["goal"]))
                last_sub.append(float(np.linalg.norm(sub[-1, :2] - env.cell_center(*env.layout()["goal"])[:2])))
                moving = np.nonzero(np.linalg.norm(got[:, :2] - got[-1, :2], axis=1) > 0.01)[0]
                stuck_from.append(int(moving[-1]) + 1 if len(moving) else 0)
                at_wall.append(not env.is_free(got[-1, :2], 0.005))
                blocked.append(not env.is_free(np.linspace(got[-1, :2], sub[-1, :2], 50)).all())
        print(f"{split}: success {np.mean(succ):.2f}, subgoal reached {np.mean(reach):.2f}, "
              f"subgoals in walls {np.mean(in_wall):.2f}, subgoal distance median {np.median(hop):.3f} m "
              f"(p90 {np.quantile(hop, 0.9):.3f}), failures ending in the goal's room "
              f"{sum(goal_room)} of {len(goal_room)} (their last subgoal's distance to the goal, median "
              f"{np.median(last_sub) if last_sub else np.nan:.3f} m); success next room "
              f"{np.mean([o for o, d in zip(succ, diagonal) if not d] or [np.nan]):.2f} ({diagonal.count(False)}), "
              f"diagonal room {np.mean([o for o, d in zip(succ, diagonal) if d] or [np.nan]):.2f} ({sum(diagonal)})")
        if stuck_from:
            print(f"  failures: still (within 1 cm of the end) from high-level step {np.median(stuck_from):.0f} "
                  f"(median, of {len(agent.history)}), against a wall {sum(at_wall)} of {len(at_wall)}, straight "
                  f"line to the last subgoal through a wall {sum(blocked)} of {len(blocked)}")


if __name__ == "__main__":
    main()
