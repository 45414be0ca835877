"""The two maze versions side by side (docs/environments.md): gates each layout needs, and expert success.

For every configuration of each version's pool (both goal modes of v0, v1 as it ships): the fewest gates a
path from the start cell to the goal cell passes, by a 0-1 BFS over the wall grid (a gate cell costs one),
as shares of the 300, and the share whose start cell is a wall block (v1's gripper then starts on that
block's top, from which it can drop into the rooms on both sides: the BFS leaves a walled start cell for its
free neighbours at no cost). With ``--expert N``: the RRT expert's success on the first N train
configurations of each version (fixed start and goal for v0 too, and its default random ones), and the
median step at which it first reaches the goal. Usage:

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


def starts_on_a_wall(env, config: np.ndarray) -> bool:
    """Whether the start cell of a configuration is a wall block."""
    cfg = np.rint(config).astype(int)
    return bool(env.layout_grid(config)[cfg[6], cfg[7]])


def expert_success(env, name: str, n: int) -> tuple[float, float]:
    """Share of the first n train configurations the expert of env ``name`` solves, and the median step at
    which it first reaches the goal in those it solves."""
    expert, wins, first = make_expert(name), 0, []
    for index in range(n):
        obs, _ = env.reset(options={"split": "train", "index": index})
        expert.reset(env, obs)
        reached = None
        for t in range(env.horizon):
            obs, _, _, _, info = env.step(expert.act(obs))
            if reached is None and info["is_success"]:
                reached = t + 1
        wins += bool(info["is_success"])
        if info["is_success"]:
            first.append(reached)
    return wins / n, float(np.median(first)) if first else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--expert", type=int, default=0, help="train configurations the expert runs per version")
    args = parser.parse_args()
    for name, kwargs in (("maze-v0", {}), ("maze-v0", {"goal_mode": "fixed"}), ("maze", {})):
        env = pear.envs.make(name, **kwargs)
        pool = env.config_pool()
        configs = [c for s in SPLITS for c in pool[s]]
        counts = Counter(gates_needed(env, c) for c in configs)
        shares = ", ".join(f"{k} gate(s) {v / len(configs):.0%}" for k, v in sorted(counts.items()))
        on_wall = sum(starts_on_a_wall(env, c) for c in configs) / len(configs)
        line = f"{env.spec.id} {kwargs or ''}: {shares}; start on a wall {on_wall:.0%}"
        if args.expert:
            success, median = expert_success(env, name, args.expert)
            line += (f"; expert success on {args.expert} train configurations {success:.0%}, goal first reached "
                     f"after {median:g} steps (median)")
        print(line)
        env.close()


if __name__ == "__main__":
    main()
