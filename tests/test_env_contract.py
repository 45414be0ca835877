"""The goal-environment contract, run over every registered environment."""

import pickle
import re

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pear.envs

ENV_NAMES = sorted(pear.envs.REGISTRY)


@pytest.fixture(scope="module", params=ENV_NAMES)
def env(request):
    e = pear.envs.make(request.param)
    yield e
    e.close()


def rollout(env, seed, n, options=None):
    obs, _ = env.reset(seed=seed, options=options)
    rng = np.random.default_rng(seed)
    traj = [obs["observation"]]
    for _ in range(n):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        traj.append(obs["observation"])
        if term or trunc:
            break
    return np.stack(traj)


def test_registered_with_versioned_id(env):
    assert env.spec.id in gym.registry and re.fullmatch(r"pear/[A-Za-z]+-v\d+", env.spec.id)
    names = [e.name for e in pear.envs.REGISTRY.values() if e.env_id == env.spec.id]
    assert len(names) == 1 and pear.envs.make(env.spec.id).spec.id == env.spec.id


def test_gymnasium_check_env(env):
    check_env(env, skip_render_check=True)


def test_dict_observation_and_vectorised_reward(env):
    obs, info = env.reset(seed=3, options={"split": "valid", "index": 7})
    assert set(obs) == {"observation", "achieved_goal", "desired_goal"}
    assert env.observation_space.contains(obs)
    assert info["split"] == "valid" and info["index"] == 7 and "is_success" in info
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert reward == env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
    assert info["is_success"] == (reward == 0.0) and not terminated
    batch_a = np.stack([obs["achieved_goal"], obs["desired_goal"]])
    batch_d = np.stack([obs["desired_goal"], obs["desired_goal"]])
    r = env.compute_reward(batch_a, batch_d, {})
    assert r.shape == (2,) and r[1] == 0.0


def test_same_seed_same_trajectory(env):
    a = rollout(env, seed=11, n=8)
    b = rollout(env, seed=11, n=8)
    np.testing.assert_array_equal(a, b)


def test_explicit_configuration_is_reproducible(env):
    a = rollout(env, seed=1, n=3, options={"split": "test", "index": 5})
    b = rollout(env, seed=2, n=0, options={"split": "test", "index": 5})
    np.testing.assert_array_equal(a[0], b[0])


def test_pool_has_300_configurations_split_disjoint(env):
    """300 distinct configurations, except that a single-start env (the authors' kitchen) repeats its one
    train start; held-out ones are always distinct and never a train one."""
    pool = env.config_pool()
    assert {k: v.shape[0] for k, v in pool.items()} == {"train": 100, "valid": 100, "test": 100}
    keys = {s: [np.round(c, 6).tobytes() for c in pool[s]] for s in ("train", "valid", "test")}
    assert len(set(keys["valid"] + keys["test"])) == 200 and not set(keys["train"]) & set(keys["valid"] + keys["test"])
    assert len(set(keys["train"])) in ((1, 100) if getattr(env, "start_noise", None) == 0.0 else (100,))
    # the split is a fixed function of the env: a new instance draws the same pool
    fresh = type(env)()
    np.testing.assert_array_equal(fresh.config_pool()["test"], pool["test"])
    fresh.close()


def test_fresh_training_configurations_avoid_held_out_layouts(env):
    """train_configs=fresh draws: reproducible per generator, never a valid/test layout, and playable."""
    pool = env.config_pool()
    held = {np.round(env._layout(c), 6).tobytes() for s in ("valid", "test") for c in pool[s]}
    draws = [env.sample_training_config(np.random.default_rng(5)) for _ in range(2)]
    np.testing.assert_array_equal(draws[0], draws[1])
    rng = np.random.default_rng(0)
    for config in [env.sample_training_config(rng) for _ in range(20)]:
        assert np.round(env._layout(config), 6).tobytes() not in held
    obs, info = env.reset(options={"config": config})
    assert info["split"] == "custom" and env.observation_space.contains(obs)


def test_truncates_at_horizon(env):
    env.reset(seed=0)
    for t in range(env.horizon):
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        assert not terminated and truncated == (t == env.horizon - 1)
        assert not info["unstable"]


def test_state_round_trip_continues_exactly(env):
    env.reset(seed=4)
    env.step(env.action_space.sample())
    state = env.get_state()
    actions = [env.action_space.sample() for _ in range(3)]
    first = [env.step(a)[0]["observation"] for a in actions]
    env.set_state(state)
    second = [env.step(a)[0]["observation"] for a in actions]
    np.testing.assert_array_equal(np.stack(first), np.stack(second))


def test_pickle_round_trip(env):
    env.reset(seed=5)
    env.step(env.action_space.sample())
    clone = pickle.loads(pickle.dumps(env))
    a = env.action_space.sample()
    np.testing.assert_array_equal(env.step(a)[0]["observation"], clone.step(a)[0]["observation"])
    clone.close()


def test_blow_up_marks_the_episode_unstable_until_reset(env, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT into the working folder
    env.reset(seed=6)
    env.data.qvel[:] = np.nan
    _, _, _, _, info = env.step(env.action_space.sample())
    assert info["unstable"]
    _, _, _, _, info = env.step(env.action_space.sample())
    assert info["unstable"]  # sticky for the episode
    env.reset(seed=6)
    assert not env.step(env.action_space.sample())[4]["unstable"]
