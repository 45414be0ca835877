"""The three rope versions side by side (docs/environments.md): how far the goal starts, what a random poke
does, and how many pokes the scripted poker needs.

On the first N train configurations of each version (default 40): the start-to-goal 30-d distance and the
share already within δ; 200 uniform random pokes (from those starts, ten each), the share that touch the
rope and that move it by δ or more; one random rope-hitting poke from each start (a poke that starts just
behind a random link), its mean 30-d effect; the poker's success at the end of the 25 pokes and the poke of
its first success. Usage:

    python diagnostics/rope_versions.py [--configs 40] [--json out.json]
"""

from __future__ import annotations

import argparse
import json

import numpy as np

import pear.envs
from pear.experts import make_expert


def measure(name: str, n: int) -> dict[str, float]:
    env = pear.envs.make(name)
    rng = np.random.default_rng(0)
    dist, touched, moved, hit, wins, first = [], [], [], [], [], []
    for i in range(n):
        obs, _ = env.reset(options={"split": "train", "index": i})
        dist.append(float(env.goal_distance(obs["achieved_goal"], obs["desired_goal"])))
        state = env.get_state()
        for _ in range(200 // n if n < 200 else 1):
            env.set_state(state)
            before = env.links_xy().ravel()
            env.step(rng.uniform(-1.0, 1.0, 3))
            change = float(np.linalg.norm(env.links_xy().ravel() - before))
            touched.append(change > 1e-3)
            moved.append(change >= env.delta)
        env.set_state(state)
        before = env.links_xy().ravel()
        env._run_poke(*env._random_hitting_poke(rng))
        hit.append(float(np.linalg.norm(env.links_xy().ravel() - before)))
        obs, _ = env.reset(options={"split": "train", "index": i})
        expert = make_expert(name)
        expert.reset(env, obs)
        reached = None
        for t in range(env.horizon):
            obs, _, _, _, info = env.step(expert.act(obs))
            if reached is None and info["is_success"]:
                reached = t + 1
        wins.append(bool(info["is_success"]))
        first.append(reached or env.horizon)
    env.close()
    return {"env": name, "id": pear.envs.resolve(name).env_id, "configs": n,
            "start_goal_median": float(np.median(dist)), "start_within_delta": float(np.mean(np.array(dist) <= 0.15)),
            "uniform_touch": float(np.mean(touched)), "uniform_move_delta": float(np.mean(moved)),
            "uniform_pokes": len(touched), "hitting_poke_effect": float(np.mean(hit)),
            "expert_success": float(np.mean(wins)), "expert_first_success_median": float(np.median(first))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configs", type=int, default=40, help="train configurations per version")
    parser.add_argument("--json", default="", help="also write the rows to this JSON file")
    args = parser.parse_args()
    rows = [measure(name, args.configs) for name in ("rope-v0", "rope-v1", "rope")]
    for row in rows:
        print(json.dumps(row))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
