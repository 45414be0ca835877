"""The two maze versions side by side (docs/environments.md): gates each layout needs, and expert success.

For every configuration of each version's pool (both goal modes of v0, v1 as it ships): the fewest gates a
path from the start cell to the goal cell passes, by a 0-1 BFS over the wall grid (a gate cell costs one),
as shares of the 300. With ``--expert N``: the RRT expert's success on the first N train configurations
of each version (fixed start and goal for v0 too, and its default random ones). Usage:

    python diagnostics/maze_versions.py [--expert 100]
"""

from __future__ import annotations

import argparse
from collections import Counter, deque

import numpy as np

import pear.envs
from pear.experts import make_expert
from pear.splits import SPLITS


def gates_needed(env, config: np.ndarray) -> int:
    """Fewest gate cells on a 4-connected path of free cells from the start cell to the goal cell."""
    grid = env.layout_grid(config)
    cfg = [int(v) for v in np.rint(config)]
    gates = {(cfg[2], cfg[1]), (cfg[3], cfg[1]), (cfg[0], cfg[4]), (cfg[0], cfg[5])}
    start, goal = (cfg[6], cfg[7]), (cfg[8], cfg[9])
    best, todo = {start: 0}, deque([start])
    while todo:
        i, j = todo.popleft()
        for n in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
            if not (0 <= n[0] < grid.shape[0] and 0 <= n[1] < grid.shape[1]) or grid[n]:
                continue
            d = best[(i, j)] + (n in gates)
            if d < best.get(n, 1 << 30):
                best[n] = d
                (todo.append if n in gates else todo.appendleft)(n)
    return best[goal]


def expert_success(env, name: str, n: int) -> float:
    """Share of the first n train configurations the expert of env ``name`` solves."""
    expert, wins = make_expert(name), 0
    for index in range(n):
        obs, _ = env.reset(options={"split": "train", "index": index})
        expert.reset(env, obs)
        for _ in range(env.horizon):
            obs, _, _, _, info = env.step(expert.act(obs))
        wins += bool(info["is_success"])
    return wins / n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--expert", type=int, default=0, help="train configurations the expert runs per version")
    args = parser.parse_args()
    for name, kwargs in (("maze-v0", {}), ("maze-v0", {"goal_mode": "fixed"}), ("maze", {})):
        env = pear.envs.make(name, **kwargs)
        pool = env.config_pool()
        counts = Counter(gates_needed(env, c) for s in SPLITS for c in pool[s])
        total = sum(counts.values())
        shares = ", ".join(f"{k} gate(s) {v / total:.0%}" for k, v in sorted(counts.items()))
        line = f"{env.spec.id} {kwargs or ''}: {shares}"
        if args.expert:
            line += f"; expert success on {args.expert} train configurations {expert_success(env, name, args.expert):.0%}"
        print(line)
        env.close()


if __name__ == "__main__":
    main()
