"""Where does a hierarchical pick run fail on held-out configurations? (results/README.md, pick findings)

Two measurements for a run folder (checkpoint):

1. D_g's low-level expert rows: the share whose subgoal is already achieved at the row's state (the
   block is within delta of it, so the sparse low-level reward is 0 whatever the action: RL gives that
   row no signal and only the imitation term shapes the action there), overall and while the block
   still rests on the table (the expert's approach and grasp).
2. Rollouts with the deterministic actor on N test configurations, phase by phase: the grip site came
   within 2 cm of the block, the fingers closed there (opening < 0.06 with the block between them), the
   block was lifted 2 cm, success; the closest approach (median over episodes) and the mean finger
   action while the grip site is within 2 cm of the block (-1 closes); for the failed episodes, the
   median final distance of the block to the goal and the share that dropped the block (lifted, then
   back within 1 cm of the table at the end).
Usage:

    python diagnostics/pick_diag.py runs/pear-irl-pick-s0 --episodes 30
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from pear.learn.trainer import load_run


def dg_rows(agent, env) -> str:
    ll, dg = agent.dg.ll, agent.dg
    ag = np.concatenate([d.ag[:-1] for d in agent.demos])  # achieved goal at each row's state, same order
    achieved = env.goal_distance(ag, ll["goal"]) <= env.delta
    table_z = min(d.ag[0, 2] for d in agent.demos)
    resting = ag[:, 2] < table_z + 0.005
    return (f"D_g low-level rows: {len(achieved)}; subgoal already achieved at the row's state: "
            f"{achieved.mean():.2f}; rows with the block on the table: {resting.mean():.2f}, of those already "
            f"achieved: {achieved[resting].mean():.2f} ({len(dg)} high-level rows)")


def rollouts(trainer, episodes: int) -> str:
    env, agent = trainer.eval_env, trainer.agent
    phases = np.zeros((episodes, 4), bool)
    closest, grip_near = np.full(episodes, np.inf), []
    final_dist, dropped = np.zeros(episodes), np.zeros(episodes, bool)
    for i in range(episodes):
        obs, _ = env.reset(options={"split": "test", "index": i})
        agent.reset(obs)
        z0 = env.object_position()[2]
        done = False
        while not done:
            a = agent.act(obs, True)
            dist = np.linalg.norm(env.gripper_position() - env.object_position())
            closest[i] = min(closest[i], dist)
            near = dist < 0.02
            if near:
                grip_near.append(a[3])
            phases[i, 0] |= near
            phases[i, 1] |= near and env.finger_opening() < 0.06
            phases[i, 2] |= env.object_position()[2] > z0 + 0.02
            next_obs, _, term, trunc, _ = env.step(a)
            agent.observe(obs, a, next_obs, term, trunc, learn=False)
            obs, done = next_obs, term or trunc
        phases[i, 3] = env.success(obs["achieved_goal"], obs["desired_goal"])
        final_dist[i] = env.goal_distance(obs["achieved_goal"], obs["desired_goal"])
        dropped[i] = phases[i, 2] and env.object_position()[2] < z0 + 0.01
    grip = f"{np.mean(grip_near):+.2f}" if grip_near else "n/a"
    failed = ~phases[:, 3]
    fails = (f"; failed episodes: final block-goal distance median {np.median(final_dist[failed]) * 100:.1f} cm, "
             f"dropped the block {dropped[failed].mean():.2f}") if failed.any() else ""
    return (f"test rollouts ({episodes}): reached {phases[:, 0].mean():.2f}, closed at the block "
            f"{phases[:, 1].mean():.2f}, lifted {phases[:, 2].mean():.2f}, success {phases[:, 3].mean():.2f}; "
            f"closest approach median {np.median(closest) * 100:.1f} cm; finger action near the block {grip}{fails}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", help="run folder of a hierarchical pick run")
    p.add_argument("--episodes", type=int, default=30, help="test configurations to roll out")
    args = p.parse_args()
    torch.set_num_threads(1)
    trainer, cfg = load_run(args.run)
    if cfg.env != "pick" or getattr(trainer.agent, "dg", None) is None:
        raise SystemExit(f"{args.run}: needs a hierarchical pick run with demos")
    print(dg_rows(trainer.agent, trainer.eval_env))
    print(rollouts(trainer, args.episodes))


if __name__ == "__main__":
    main()
