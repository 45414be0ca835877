import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("HF_HUB_OFFLINE", "1")
if "DISPLAY" not in os.environ:
    os.environ.setdefault("MUJOCO_GL", "osmesa")
    os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import numpy as np
import pytest

from pear.data.hdf5 import OBS_KEYS, Episode


def synthetic_episode(n: int = 5, obs_dim: int = 4, goal_dim: int = 3, act_dim: int = 2, seed: int = 0,
                      split: str = "train", success: bool = True) -> Episode:
    """A small, internally consistent episode (obs[t+1] == next_obs[t]) without any simulator."""
    rng = np.random.default_rng(seed)
    dims = {"observation": obs_dim, "achieved_goal": goal_dim, "desired_goal": goal_dim}
    seq = {k: rng.normal(size=(n + 1, d)) for k, d in dims.items()}
    dones = np.zeros(n, dtype=np.uint8)
    dones[-1] = 1
    return Episode(
        obs={k: seq[k][:-1] for k in OBS_KEYS}, next_obs={k: seq[k][1:] for k in OBS_KEYS},
        actions=rng.uniform(-1, 1, size=(n, act_dim)).astype(np.float32), rewards=-np.ones(n), dones=dones,
        successes=np.zeros(n, dtype=np.uint8), states=rng.normal(size=(n, 7)), success=success, split=split,
        config_index=seed % 100, seed=seed,
    )


@pytest.fixture
def make_episode():
    return synthetic_episode
