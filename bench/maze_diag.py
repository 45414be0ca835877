"""Where does a hierarchical maze run fail on held-out layouts? (results/README.md, maze findings)

For a run folder (checkpoint) and N configurations of the train and test splits, with the deterministic
actor: success rate, how often the low level reaches its subgoal (within the env's delta after its c
steps), the share of proposed subgoals inside the walls' footprint (the gripper cannot stand there),
where failed episodes end (the goal's room or another), and success when the goal's room is next to the
start's (one gate to pass) or diagonal to it (two gates). Usage:

    python bench/maze_diag.py runs/pear-bc-maze-s0 --episodes 20
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from pear.trainer import load_run, rollout


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", help="run folder of a hierarchical maze run")
    p.add_argument("--episodes", type=int, default=20, help="configurations per split")
    args = p.parse_args()
    torch.set_num_threads(1)
    trainer, cfg = load_run(args.run)
    env, agent = trainer.eval_env, trainer.agent
    if cfg.env != "maze" or not hasattr(agent, "history"):
        raise SystemExit(f"{args.run}: needs a hierarchical maze run")

    def room(cell: tuple[int, int]) -> tuple[int, int]:
        layout = env.layout()
        return int(cell[0] > layout["wall_col"]), int(cell[1] > layout["wall_row"])

    for split in ("train", "test"):
        succ, reach, in_wall, goal_room, diagonal = [], [], [], [], []
        for index in range(args.episodes):
            ok, _, _ = rollout(env, agent, split, index, deterministic=True, learn=False)
            sub, got = map(np.asarray, zip(*agent.history))
            reach.append(np.mean(env.goal_distance(got, sub) <= env.delta))
            in_wall.append(np.mean(~env.is_free(sub[:, :2])))
            succ.append(ok)
            start_room, end_room = room(env.layout()["start"]), room(env.layout()["goal"])
            diagonal.append(start_room[0] != end_room[0] and start_room[1] != end_room[1])
            if not ok:
                goal_room.append(room(env.cell_of(got[-1][:2])) == room(env.layout()["goal"]))
        print(f"{split}: success {np.mean(succ):.2f}, subgoal reached {np.mean(reach):.2f}, "
              f"subgoals in walls {np.mean(in_wall):.2f}, failures ending in the goal's room "
              f"{sum(goal_room)} of {len(goal_room)}; success next room "
              f"{np.mean([o for o, d in zip(succ, diagonal) if not d] or [np.nan]):.2f} ({diagonal.count(False)}), "
              f"diagonal room {np.mean([o for o, d in zip(succ, diagonal) if d] or [np.nan]):.2f} ({sum(diagonal)})")


if __name__ == "__main__":
    main()
