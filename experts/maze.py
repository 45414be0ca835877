"""RRT-connect planner with shortcutting and a go-to controller: the maze expert of the paper's appendix.

The planner works in continuous xy with privileged knowledge of the wall blocks (``env.wall_boxes()``),
each grown by the gripper's footprint (``env.gripper_half_extents``) plus a safety margin, so the
configuration space is the plane minus axis-aligned boxes and every collision check is an exact,
numpy-vectorised segment/box slab test. Narrow gates are found with a bridge test sample mix (midpoints
of short segments whose two ends are both in collision). The controller is the authors' go-to rule
``a = 6 * (target - gripper)`` bounded to the action space; it scales the vector instead of clipping
each component, so the gripper keeps to the straight segments the planner checked.
"""

from __future__ import annotations

import zlib
from typing import Any

import numpy as np

GAIN = 6.0
#: how far from a gripper resting on a wall block's top the way down is looked for: the block's half-side plus the
#: planner's grown footprint, with room to spare
ON_WALL_REACH = 0.06
#: a gripper this far above the goal's height is not on the table (it rests on a wall's top, or is still coming down)
ON_WALL_RISE = 0.01


class RRTExpert:
    """Plans once at ``reset(env, obs)``, replans from where it stands if it stops making progress."""

    def __init__(self, seed: int = 0, margin: float = 0.003, step: float = 0.1, waypoint_tol: float = 0.006,
                 max_iters: int = 4000, batch: int = 16, join_k: int = 4) -> None:
        self.seed = int(seed)
        self.margin = float(margin)
        self.step = float(step)
        self.waypoint_tol = float(waypoint_tol)
        self.max_iters = int(max_iters)
        self.batch = int(batch)
        self.join_k = int(join_k)
        self.path: np.ndarray = np.zeros((0, 2))

    # --------------------------------------------------------------- protocol
    def reset(self, env: Any, obs: dict[str, np.ndarray]) -> None:
        """Plan a path for this episode; the planner's generator is seeded by the configuration and ``seed``."""
        config_key = zlib.crc32(np.round(np.asarray(env.config_vector), 6).tobytes())
        self.rng = np.random.default_rng([self.seed, config_key])
        grow = np.asarray(env.gripper_half_extents) + self.margin
        boxes = np.asarray(env.wall_boxes(), dtype=np.float64)
        self.lo = boxes[:, :2] - grow
        self.hi = boxes[:, 2:] + grow
        self.low, self.high = (np.asarray(b, dtype=np.float64) for b in env.bounds)
        self.goal = np.asarray(obs["desired_goal"], dtype=np.float64)[:2].copy()
        self.path = self.plan(np.asarray(obs["achieved_goal"], dtype=np.float64)[:2], self.goal)
        self._k = 1
        self._best = np.inf
        self._stall = 0

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """Go-to action towards the current waypoint; advance once it is reached."""
        pos = np.asarray(obs["achieved_goal"], dtype=np.float64)[:2]
        while self._k < len(self.path) - 1 and np.linalg.norm(self.path[self._k] - pos) < self.waypoint_tol:
            self._k += 1
            self._best, self._stall = np.inf, 0
        target = self.path[min(self._k, len(self.path) - 1)]
        dist = float(np.linalg.norm(target - pos))
        if self._k < len(self.path) - 1:
            if dist < self._best - 1e-3:
                self._best, self._stall = dist, 0
            else:
                self._stall += 1
            if self._stall > 15 and dist < 3 * self.waypoint_tol:
                # at rest just short of the waypoint (the soft weld leaves a small steady-state offset
                # where the arm is folded or stretched): count it as reached
                self._k, self._best, self._stall = self._k + 1, np.inf, 0
                target = self.path[self._k]
            elif self._stall > 15:  # stuck against a wall: replan from here
                self.path = self.plan(pos, self.goal)
                self._k, self._best, self._stall = 1, np.inf, 0
                target = self.path[min(self._k, len(self.path) - 1)]
        a = GAIN * (target - pos)
        if obs["achieved_goal"][2] > obs["desired_goal"][2] + ON_WALL_RISE and not self.point_free(pos)[0]:
            # on a wall's top the pinned weld presses the fingers onto the block, and friction holds a gentle
            # push for dozens of steps: push at full speed to the way down
            a /= max(float(np.max(np.abs(a))), 1e-12)
        else:
            a /= max(1.0, float(np.max(np.abs(a))))
        return np.array([a[0], a[1], 0.0, 0.0], dtype=np.float32)

    # ------------------------------------------------------------- collision
    # x and y are handled as separate (N, M) arrays: numpy reduces a trailing axis of length 2 slowly.
    def point_free(self, p: np.ndarray) -> np.ndarray:
        """(N,) bool: points of (N, 2) inside the bounds and outside every grown box."""
        p = np.atleast_2d(p)
        x, y = p[:, :1], p[:, 1:]
        inside = (x > self.lo[:, 0]) & (x < self.hi[:, 0]) & (y > self.lo[:, 1]) & (y < self.hi[:, 1])
        in_bounds = (p[:, 0] >= self.low[0]) & (p[:, 0] <= self.high[0]) & (p[:, 1] >= self.low[1]) & (p[:, 1] <= self.high[1])
        return in_bounds & ~inside.any(axis=1)

    def segments_free(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(N,) bool: segments a[k] -> b[k] that cross no grown box (exact slab test against all boxes)."""
        a, b = np.atleast_2d(a), np.atleast_2d(b)
        enter, leave = None, None
        for k in (0, 1):
            start = a[:, k:k + 1]
            d = b[:, k:k + 1] - start
            # a zero component becomes a tiny one: the slab is then crossed at +-huge t, i.e. always or never
            inv = 1.0 / np.where(d == 0.0, 1e-300, d)
            t1, t2 = (self.lo[:, k] - start) * inv, (self.hi[:, k] - start) * inv
            tmin, tmax = np.minimum(t1, t2), np.maximum(t1, t2)
            enter = tmin if enter is None else np.maximum(enter, tmin)
            leave = tmax if leave is None else np.minimum(leave, tmax)
        hit = (enter < leave) & (leave > 0.0) & (enter < 1.0)
        return ~hit.any(axis=1)

    # -------------------------------------------------------------- planning
    def _sample_pool(self, n: int) -> np.ndarray:
        """n samples: half uniform, half bridge-test (free midpoints of short blocked-blocked pairs),
        which concentrates samples in the gates and one-cell corridors."""
        uni = self.rng.uniform(self.low, self.high, size=(n, 2))
        p = self.rng.uniform(self.low, self.high, size=(8 * n, 2))
        q = p + self.rng.normal(0.0, 0.03, size=p.shape)
        mid = 0.5 * (p + q)
        bridge = mid[~self.point_free(p) & ~self.point_free(q) & self.point_free(mid)][: n // 2]
        out = np.concatenate([uni[: n - len(bridge)], bridge])
        return out[self.rng.permutation(len(out))]

    def plan(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Waypoints (K, 2) from start to goal: batched RRT-connect, then greedy shortcutting.

        Each round grows both trees by a batch of samples at once (nearest node, steer by at most
        ``step``, keep the collision-free edges) and tries to join every new node straight to its
        nearest nodes in the other tree. Falls back to the straight line if no path is found within
        ``max_iters`` samples (the controller then slides along the walls; the episode just fails).
        """
        start, goal = np.asarray(start, dtype=np.float64), np.asarray(goal, dtype=np.float64)
        if not self.point_free(start)[0]:  # pressed into a wall's margin: first step back out of it
            out = self._nearest_free(start)
            if out is None:  # resting on a wall's top (pear/Maze-v1's start): off its nearer side, toward the goal
                out = self._nearest_free(start, radius=ON_WALL_REACH, toward=goal)
            return np.concatenate([start[None], self.plan(out, goal)]) if out is not None else np.stack([start, goal])
        if self.segments_free(start, goal)[0]:
            return np.stack([start, goal])
        trees = [_Tree(start, self.max_iters + 2), _Tree(goal, self.max_iters + 2)]
        chunk = 8 * self.batch
        for r in range(self.max_iters // self.batch):
            if r % 8 == 0:
                samples = self._sample_pool(chunk)
            side = r % 2
            grown, other = trees[side], trees[1 - side]
            new = self._extend(grown, samples[(r % 8) * self.batch:(r % 8 + 1) * self.batch])
            if len(new) == 0:
                continue
            joined = self._join(new, grown, other)
            if joined is not None:
                a, b = grown.path_to(joined[0]), other.path_to(joined[1])
                path = np.concatenate([a, b[::-1]])
                return self.shortcut(path if side == 0 else path[::-1])
        return np.stack([start, goal])

    def _nearest_free(self, p: np.ndarray, radius: float = 0.03, res: float = 0.001,
                      toward: np.ndarray | None = None) -> np.ndarray | None:
        """The free point of a fine grid around p that is closest to p (None if there is none); with ``toward``,
        of the free points within one grid step of the closest distance, the one closest to ``toward`` (a
        gripper on a wall's centre line is as close to either side)."""
        r = np.arange(-radius, radius + res / 2, res)
        cand = p + np.stack(np.meshgrid(r, r, indexing="ij"), axis=-1).reshape(-1, 2)
        cand = cand[self.point_free(cand)]
        if len(cand) == 0:
            return None
        d2 = _sq_dist(p[None], cand)[0]
        if toward is None:
            return cand[int(np.argmin(d2))]
        near = cand[np.sqrt(d2) <= np.sqrt(d2.min()) + res]
        return near[int(np.argmin(_sq_dist(np.asarray(toward)[None], near)[0]))]

    def _extend(self, tree: _Tree, q: np.ndarray) -> np.ndarray:
        """Steer the nearest node towards each sample; add the free edges; return the new node indices."""
        nodes = tree.nodes[: tree.n]
        d2 = _sq_dist(q, nodes)
        near = d2.argmin(axis=1)
        p = nodes[near]
        d = q - p
        dist = np.sqrt(d2[np.arange(len(q)), near])
        scale = np.minimum(1.0, self.step / np.maximum(dist, 1e-12))
        target = p + d * scale[:, None]
        ok = (dist > 1e-9) & self.segments_free(p, target)
        return tree.add(target[ok], near[ok])

    def _join(self, new: np.ndarray, grown: _Tree, other: _Tree) -> tuple[int, int] | None:
        """First (new node, other-tree node) pair among the k nearest that a straight free edge joins."""
        q = grown.nodes[new]
        nodes = other.nodes[: other.n]
        d2 = _sq_dist(q, nodes)
        k = min(self.join_k, other.n)
        cand = np.argpartition(d2, k - 1, axis=1)[:, :k] if k < other.n else np.broadcast_to(np.arange(k), d2.shape)
        a = np.repeat(q, k, axis=0)
        ok = self.segments_free(a, nodes[cand.ravel()])
        if not ok.any():
            return None
        first = int(np.nonzero(ok)[0][0])
        return int(new[first // k]), int(cand.ravel()[first])

    def shortcut(self, path: np.ndarray) -> np.ndarray:
        """Greedy: from each kept waypoint jump to the farthest later one in straight sight."""
        out = [path[0]]
        i = 0
        while i < len(path) - 1:
            later = path[i + 1:]
            ok = self.segments_free(np.repeat(path[i][None], len(later), axis=0), later)
            j = i + 1 + int(np.nonzero(ok)[0].max()) if ok.any() else i + 1
            out.append(path[j])
            i = j
        return np.stack(out)


def _sq_dist(q: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """(K, N) squared distances between points q (K, 2) and nodes (N, 2)."""
    return (q[:, :1] - nodes[:, 0]) ** 2 + (q[:, 1:] - nodes[:, 1]) ** 2


class _Tree:
    """Growable node array with parent links."""

    def __init__(self, root: np.ndarray, capacity: int) -> None:
        self.nodes = np.empty((capacity, 2))
        self.parent = np.full(capacity, -1, dtype=np.int64)
        self.nodes[0] = root
        self.n = 1

    def add(self, q: np.ndarray, parent: np.ndarray) -> np.ndarray:
        """Append nodes q (K, 2) with parents (K,); return their indices."""
        k = len(q)
        while self.n + k > len(self.nodes):
            self.nodes = np.concatenate([self.nodes, np.empty_like(self.nodes)])
            self.parent = np.concatenate([self.parent, np.full(len(self.parent), -1, dtype=np.int64)])
        idx = np.arange(self.n, self.n + k)
        self.nodes[idx] = q
        self.parent[idx] = parent
        self.n += k
        return idx

    def path_to(self, idx: int) -> np.ndarray:
        """Nodes from the root to ``idx``."""
        chain = []
        while idx >= 0:
            chain.append(self.nodes[idx])
            idx = int(self.parent[idx])
        return np.stack(chain[::-1])
