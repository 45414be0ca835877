"""A tiny pure-numpy goal-conditioned point mass with the PEAR env contract, for fast learning tests.

Dict observation (observation / achieved_goal / desired_goal), vectorised ``compute_reward``,
``success``, ``goal_distance``, class attributes ``delta``, ``c``, ``horizon``, a pool of 300
configurations split 100/100/100, ``reset(options={"split", "index"})``. No MuJoCo, microseconds a step.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from pear.data.hdf5 import DemoWriter, Episode


class PointMassEnv(gym.Env):
    name = "pointmass"
    delta, c, horizon = 0.1, 5, 30
    speed = 0.1

    def __init__(self) -> None:
        rng = np.random.default_rng(123)
        starts = rng.uniform(-0.9, 0.9, (300, 2))
        goals = np.clip(starts + rng.uniform(-0.9, 0.9, (300, 2)), -0.9, 0.9)
        pool = np.concatenate([starts, goals], 1)
        self.pool = {s: pool[i * 100:(i + 1) * 100] for i, s in enumerate(("train", "valid", "test"))}
        box = lambda n: spaces.Box(-np.inf, np.inf, (n,), np.float64)
        self.observation_space = spaces.Dict({"observation": box(3), "achieved_goal": box(2), "desired_goal": box(2)})
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.pos, self.goal, self.t = np.zeros(2), np.zeros(2), 0

    def goal_distance(self, achieved, desired):
        return np.linalg.norm(np.asarray(achieved) - np.asarray(desired), axis=-1)

    def success(self, achieved, desired):
        return self.goal_distance(achieved, desired) <= self.delta

    def compute_reward(self, achieved_goal, desired_goal, info):
        return self.success(achieved_goal, desired_goal).astype(np.float64) - 1.0

    def _obs(self):
        return {"observation": np.array([*self.pos, 1.0]), "achieved_goal": self.pos.copy(),
                "desired_goal": self.goal.copy()}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        options = options or {}
        index = options.get("index", int(self.np_random.integers(100)))
        cfg = self.pool[options.get("split", "train")][index]
        self.pos, self.goal, self.t = cfg[:2].copy(), cfg[2:].copy(), 0
        return self._obs(), {"is_success": False}

    def step(self, action):
        a = np.clip(np.asarray(action, np.float64), -1.0, 1.0)
        self.pos = np.clip(self.pos + self.speed * a, -1.0, 1.0)
        self.t += 1
        obs = self._obs()
        ok = bool(self.success(obs["achieved_goal"], self.goal))
        return obs, float(ok) - 1.0, False, self.t >= self.horizon, {"is_success": ok}


def expert_action(obs: dict) -> np.ndarray:
    return np.clip((obs["desired_goal"] - obs["achieved_goal"]) / PointMassEnv.speed, -1, 1).astype(np.float32)


def make_demos(n: int = 20, split: str = "train") -> list[Episode]:
    env = PointMassEnv()
    out = []
    for i in range(n):
        obs, _ = env.reset(options={"split": split, "index": i})
        rows = {k: [] for k in ("obs", "next", "act", "rew", "succ")}
        done = False
        while not done:
            a = expert_action(obs)
            nxt, r, _, done, info = env.step(a)
            rows["obs"].append(obs); rows["next"].append(nxt); rows["act"].append(a)
            rows["rew"].append(r); rows["succ"].append(info["is_success"])
            obs = nxt
        stack = lambda dicts: {k: np.stack([d[k] for d in dicts]) for k in dicts[0]}
        n_steps = len(rows["act"])
        out.append(Episode(obs=stack(rows["obs"]), next_obs=stack(rows["next"]), actions=np.stack(rows["act"]),
                           rewards=np.array(rows["rew"]), dones=np.eye(n_steps)[-1].astype(np.uint8),
                           successes=np.array(rows["succ"], np.uint8), states=np.zeros((n_steps, 1)),
                           success=bool(rows["succ"][-1]), split=split, config_index=i, seed=0,
                           env_id="tests/PointMass"))
    return out


def write_demos(path: Path, n: int = 20) -> Path:
    with DemoWriter(path, {"env_id": "tests/PointMass"}) as w:
        for ep in make_demos(n):
            w.append(ep)
        w.mark_complete()
    return path


ENV = "pointmass:PointMassEnv"
#: metrics that legitimately differ between otherwise identical runs
TIMING_KEYS = ("wall_time", "relabel_time")


def strip_timing(rows: list[dict]) -> list[dict]:
    """Metrics rows without the keys that differ between otherwise identical runs (wall times)."""
    return [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in rows]
