"""Speed measurements of environments against the raw physics rate (mujoco lives here, in envs/)."""

from __future__ import annotations

import contextlib
import io
import time
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np


#: the inputs an env step writes into the simulation (held constant over its substeps)
_INPUTS = (mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_MOCAP_POS | mujoco.mjtState.mjSTATE_MOCAP_QUAT
           | mujoco.mjtState.mjSTATE_QFRC_APPLIED | mujoco.mjtState.mjSTATE_XFRC_APPLIED
           | mujoco.mjtState.mjSTATE_EQ_ACTIVE)
_FULL = mujoco.mjtState.mjSTATE_INTEGRATION


def _actions(env: Any, n: int, seed: int) -> np.ndarray:
    space = env.action_space
    return np.random.default_rng(seed).uniform(space.low, space.high, size=(n, *space.shape)).astype(space.dtype)


def warm_up(env: Any) -> None:
    """Start one episode on every train configuration, untimed: a cost an env pays once per configuration
    and process (the rope's goal pokes, simulated on first use and cached) is not a cost of its steps."""
    for index in range(len(env.config_pool()["train"])):
        env.reset(options={"split": "train", "index": index})


def env_rate(env: Any, n: int, seed: int = 0) -> float:
    """env.step() calls per second with uniform random actions, resetting at the end of each episode."""
    actions = _actions(env, n, seed)
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return n / (time.perf_counter() - t0)


def physics_rate(env: Any, n: int, seed: int = 0) -> float:
    """Raw mj_step rate on the very trajectory env_rate(env, n, seed) produces.

    An untimed pass through the env records, per step, the simulation inputs it wrote (ctrl, mocap,
    applied forces) and the state at each episode start; the timed pass replays those inputs with one
    ``mj_setState`` and one ``mj_step(nstep=n_substeps)`` per env step, i.e. the same physics without
    the env's Python. Returns mj_step calls per second.
    """
    m = env.model
    starts: dict[int, np.ndarray] = {}
    inputs = np.empty((n, mujoco.mj_stateSize(m, _INPUTS)))
    env.reset(seed=seed)
    starts[0] = env.get_state()
    for t, a in enumerate(_actions(env, n, seed)):
        _, _, terminated, truncated, _ = env.step(a)
        mujoco.mj_getState(m, env.data, inputs[t], _INPUTS)
        if terminated or truncated:
            env.reset()
            starts[t + 1] = env.get_state()
    data = mujoco.MjData(m)
    mujoco.mj_copyData(data, m, env.data)
    nsub = int(env.n_substeps)
    t0 = time.perf_counter()
    for t in range(n):
        if t in starts:
            mujoco.mj_setState(m, data, starts[t], _FULL)
        mujoco.mj_setState(m, data, inputs[t], _INPUTS)
        mujoco.mj_step(m, data, nstep=nsub)
    return n * nsub / (time.perf_counter() - t0)


def make_reference(env_id: str) -> tuple[Any | None, str | None]:
    """A Gymnasium(-Robotics) environment used as a speed reference, unwrapped and reset once, or (None, why)
    where it does not work with the installed MuJoCo (gymnasium-robotics' Fetch envs fail on MuJoCo >= 3.12)."""
    with contextlib.redirect_stderr(io.StringIO()):  # it prints an unrelated Adroit notice at import
        import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)
    try:
        env = gym.make(env_id).unwrapped
        env.reset(seed=0)
    except Exception as exc:  # noqa: BLE001 (whatever the third-party env raises, the benchmark goes on)
        return None, (f"{env_id} does not run with mujoco {mujoco.__version__} "
                      f"({type(exc).__name__}{': ' + str(exc) if str(exc) else ''} in gymnasium-robotics)")
    return env, None


def benchmark(env: Any, *, steps: int = 2000, repeats: int = 5, reference: Any | None = None) -> dict[str, Any]:
    """Interleaved repeats of env, raw-physics and reference rates; medians and ratios of one run."""
    env_rates, raw_rates, ref_rates = [], [], []
    warm_up(env)
    for r in range(repeats):
        env_rates.append(env_rate(env, steps, seed=r))
        raw_rates.append(physics_rate(env, steps, seed=r))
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
