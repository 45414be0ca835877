"""Replay buffers: an episodic ring with HER "future" relabeling, and a fixed set of expert transitions.

Both return numpy batches with the same keys (``obs, goal, act, next_obs, r, mask``) so a level can mix
online and expert rows by ratio (:func:`mix`). Rewards are recomputed at sample time from the
(possibly relabeled) goal with the environment's vectorised ``compute_reward``. Timeouts are handled
here too: ``mask`` is ``1 - terminated``, so an episode cut by the time limit bootstraps from its last
state, and only a true termination stops the bootstrap. Rows marked ``fixed`` (HAC's subgoal-test
penalties) keep their stored goal and reward.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

RewardFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


class HERBuffer:
    """Episodes stored contiguously in a ring; an episode of T transitions takes T+1 state rows.

    Row ``i`` holds state ``i``, the goal and action of the transition leaving it, and whether that
    transition terminated; its next state is row ``i+1``. The last row of an episode holds only the
    final state and is never sampled as a transition. ``her_k`` relabels a fraction k/(k+1) of the
    sampled goals with an achieved goal of a later state of the same episode ("future", HER).
    """

    _ARRAYS = ("obs", "ag", "goal", "act", "terminal", "bonus", "fixed", "valid", "ep_id", "ep_last")

    def __init__(self, capacity: int, obs_dim: int, goal_dim: int, act_dim: int, reward_fn: RewardFn,
                 her_k: int = 4) -> None:
        self.capacity, self.reward_fn, self.her_k = capacity, reward_fn, her_k
        self.obs = np.zeros((capacity, obs_dim), np.float32)
        self.ag = np.zeros((capacity, goal_dim), np.float32)
        self.goal = np.zeros((capacity, goal_dim), np.float32)
        self.act = np.zeros((capacity, act_dim), np.float32)
        self.terminal = np.zeros(capacity, bool)
        self.bonus = np.zeros(capacity, np.float32)
        self.fixed = np.zeros(capacity, bool)
        self.valid = np.zeros(capacity, bool)
        self.ep_id = np.full(capacity, -1, np.int64)
        self.ep_last = np.zeros(capacity, np.int64)
        self.ptr = self.size = self.episodes = self.transitions = 0

    def __len__(self) -> int:
        """Transitions that can be sampled."""
        return int(self.valid[: self.size].sum())

    def add_episode(self, obs: np.ndarray, ag: np.ndarray, goal: np.ndarray, act: np.ndarray,
                    terminal: np.ndarray, bonus: np.ndarray | None = None, fixed: np.ndarray | None = None) -> None:
        """obs, ag: (T+1, .) states s_0..s_T; goal, act, terminal: (T, .) per transition; ``bonus`` (T,)
        is added to the recomputed reward whatever the goal (e.g. hier-neg's penalty for a missed subgoal);
        ``fixed`` (T,) marks rows whose reward is ``bonus`` alone and whose goal HER never relabels."""
        n = len(act)
        if n + 1 > self.capacity:
            raise ValueError(f"episode of {n} steps does not fit a buffer of {self.capacity} rows")
        if self.ptr + n + 1 > self.capacity:
            self.ptr = 0
        s = slice(self.ptr, self.ptr + n + 1)
        self.obs[s], self.ag[s] = obs, ag
        self.goal[s][:n], self.act[s][:n], self.terminal[s][:n] = goal, act, terminal
        self.bonus[s] = 0.0
        if bonus is not None:
            self.bonus[s][:n] = bonus
        self.fixed[s] = False
        if fixed is not None:
            self.fixed[s][:n] = fixed
        self.valid[s] = True
        self.valid[self.ptr + n] = False
        self.ep_id[s] = self.episodes
        self.ep_last[s] = self.ptr + n
        self.ptr += n + 1
        self.size = max(self.size, self.ptr)
        self.episodes += 1
        self.transitions += n

    def sample(self, n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        idx = rng.integers(self.size, size=n)
        while not (ok := self.valid[idx]).all():  # final-state rows are not transitions: redraw them
            idx[~ok] = rng.integers(self.size, size=int((~ok).sum()))
        goal = self.goal[idx].copy()
        if self.her_k > 0:
            her = rng.random(n) < self.her_k / (self.her_k + 1.0)
            # a future state j in [i+1, last]; skip rows a newer episode has overwritten since
            span = self.ep_last[idx] - idx
            j = idx + 1 + np.floor(rng.random(n) * span).astype(np.int64)
            her &= (self.ep_id[j] == self.ep_id[idx]) & ~self.fixed[idx]
            goal[her] = self.ag[j[her]]
        nxt = idx + 1
        r = np.where(self.fixed[idx], np.float32(0.0), np.asarray(self.reward_fn(self.ag[nxt], goal), np.float32))
        return {
            "obs": self.obs[idx], "goal": goal, "act": self.act[idx], "next_obs": self.obs[nxt],
            "r": r + self.bonus[idx],
            "mask": (~self.terminal[idx]).astype(np.float32),
        }

    def state_dict(self) -> dict:
        out = {k: getattr(self, k)[: self.size].copy() for k in self._ARRAYS}
        out.update(ptr=self.ptr, size=self.size, episodes=self.episodes, transitions=self.transitions)
        return out

    def load_state_dict(self, state: dict) -> None:
        size = int(state["size"])
        for k in self._ARRAYS:
            if k in state:  # checkpoints from before a field existed keep its zeros
                getattr(self, k)[:size] = state[k]
        self.ptr, self.size = int(state["ptr"]), size
        self.episodes, self.transitions = int(state["episodes"]), int(state["transitions"])


class TransitionSet:
    """A fixed set of transitions (expert rows), sampled uniformly; rewards stored, no relabeling."""

    def __init__(self, obs: np.ndarray, goal: np.ndarray, act: np.ndarray, next_obs: np.ndarray,
                 r: np.ndarray, mask: np.ndarray | None = None) -> None:
        self.data = {
            "obs": np.asarray(obs, np.float32), "goal": np.asarray(goal, np.float32),
            "act": np.asarray(act, np.float32), "next_obs": np.asarray(next_obs, np.float32),
            "r": np.asarray(r, np.float32),
            "mask": np.ones(len(r), np.float32) if mask is None else np.asarray(mask, np.float32),
        }

    def __len__(self) -> int:
        return len(self.data["r"])

    def sample(self, n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        idx = rng.integers(len(self), size=n)
        return {k: v[idx] for k, v in self.data.items()}


def mix(online: dict[str, np.ndarray] | None, expert: dict[str, np.ndarray] | None) -> dict[str, np.ndarray]:
    """Stack an online and an expert batch; ``expert`` marks the expert rows (1.0) for the IL terms."""
    parts = [(b, flag) for b, flag in ((online, 0.0), (expert, 1.0)) if b is not None]
    out = {k: np.concatenate([b[k] for b, _ in parts]) for k in parts[0][0]}
    out["expert"] = np.concatenate([np.full(len(b["r"]), flag, np.float32) for b, flag in parts])
    return out
