"""Speed measurements of environments against the raw physics rate (mujoco lives here, in envs/)."""

from __future__ import annotations

import contextlib
import io
import time
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np


def physics_rate(env: Any, n: int = 4000) -> float:
    """Raw mj_step calls per second on a copy of the env's current simulation state (one C loop)."""
    data = mujoco.MjData(env.model)
    mujoco.mj_copyData(data, env.model, env.data)
    t0 = time.perf_counter()
    mujoco.mj_step(env.model, data, nstep=n)
    return n / (time.perf_counter() - t0)


def env_rate(env: Any, n: int, seed: int = 0) -> float:
    """env.step() calls per second with uniform random actions, resetting at the end of each episode."""
    rng = np.random.default_rng(seed)
    space = env.action_space
    actions = rng.uniform(space.low, space.high, size=(n, *space.shape)).astype(space.dtype)
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return n / (time.perf_counter() - t0)


def make_reference(env_id: str) -> Any:
    """A Gymnasium(-Robotics) environment used as a speed reference, unwrapped."""
    with contextlib.redirect_stderr(io.StringIO()):  # it prints an unrelated Adroit notice at import
        import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)
    return gym.make(env_id).unwrapped


def benchmark(env: Any, *, steps: int = 2000, repeats: int = 5, reference: Any | None = None) -> dict[str, Any]:
    """Interleaved repeats of env, raw-physics and reference rates; medians and ratios of one run."""
    env_rates, raw_rates, ref_rates = [], [], []
    for r in range(repeats):
        env_rates.append(env_rate(env, steps, seed=r))
        raw_rates.append(physics_rate(env, steps * env.n_substeps // 4))
        if reference is not None:
            ref_rates.append(env_rate(reference, steps, seed=r))
    env_med, raw_med = float(np.median(env_rates)), float(np.median(raw_rates))
    bound = raw_med / env.n_substeps
    out: dict[str, Any] = {
        "env_steps_per_s": env_med, "mj_steps_per_s": raw_med, "n_substeps": int(env.n_substeps),
        "bound_env_steps_per_s": bound, "ratio_to_bound": env_med / bound, "repeats": repeats, "steps": steps,
        "env_steps_per_s_all": env_rates, "mj_steps_per_s_all": raw_rates,
    }
    if reference is not None:
        ref_med = float(np.median(ref_rates))
        out |= {"reference_id": reference.spec.id if reference.spec else type(reference).__name__,
                "reference_steps_per_s": ref_med, "ratio_to_reference": env_med / ref_med,
                "reference_steps_per_s_all": ref_rates}
    return out
