"""Episodes of an agent on chosen configurations: training rollouts and deterministic evaluations."""

from __future__ import annotations

import numpy as np

from pear.splits import SPLIT_SIZE


def rollout(env, agent, split: str, index: int, deterministic: bool, learn: bool,
            config: np.ndarray | None = None) -> tuple[bool, float, int]:
    """One episode on configuration (split, index), or on an explicit ``config``: (final success,
    non-stationarity, env steps)."""
    obs, _ = env.reset(options={"split": split, "index": int(index)} if config is None else {"config": config})
    agent.reset(obs)
    steps, terminated, truncated = 0, False, False
    while not (terminated or truncated):
        action = agent.act(obs, deterministic)
        next_obs, _, terminated, truncated, info = env.step(action)
        agent.observe(obs, action, next_obs, terminated, truncated, learn=learn)
        obs = next_obs
        steps += int(info.get("env_steps", 1))  # a primitive (raps) reports the env steps it took
    agent.end_episode(learn=learn)
    success = bool(env.success(obs["achieved_goal"], obs["desired_goal"]))
    ns = agent.episode_nonstationarity() if hasattr(agent, "episode_nonstationarity") else float("nan")
    return success, ns, steps


def evaluate(env, agent, split: str = "test", episodes: int = SPLIT_SIZE) -> dict[str, float]:
    """Success rate with the deterministic actor on configurations 0..episodes-1 of ``split``."""
    results = [rollout(env, agent, split, i, deterministic=True, learn=False) for i in range(episodes)]
    succ = [r[0] for r in results]
    ns = [r[1] for r in results if not np.isnan(r[1])]
    return {"success": float(np.mean(succ)), "nonstationarity": float(np.mean(ns)) if ns else None,
            "episodes": episodes}
