"""Kitchen: the flat 30-d wrapper of FrankaKitchen-v1 (shapes, goal, success rule, control law) and
the scripted expert on a few training configurations."""

from __future__ import annotations

import numpy as np
import pytest

from pear.envs import kitchen
from pear.envs.kitchen import BONUS_THRESH, INIT_QPOS, KitchenEnv, TaskKitchenEnv
from pear.experts import make_expert
from pear.experts.kitchen import KitchenExpert

MICROWAVE, BURNER = 22, [11, 12]


@pytest.fixture(scope="module")
def env() -> KitchenEnv:
    return KitchenEnv()


def test_shapes_and_goal(env: KitchenEnv) -> None:
    obs, info = env.reset(options={"split": "train", "index": 3})
    assert env.action_space.shape == (9,)
    for key in ("observation", "achieved_goal", "desired_goal"):
        assert obs[key].shape == (30,) and env.observation_space[key].shape == (30,)
    np.testing.assert_array_equal(obs["observation"], env.data.qpos)
    goal = obs["desired_goal"]
    assert goal[MICROWAVE] == -0.75 and list(goal[BURNER]) == [-0.88, -0.01]
    rest = np.setdiff1d(np.arange(30), [MICROWAVE, *BURNER])
    np.testing.assert_array_equal(goal[rest], obs["achieved_goal"][rest])
    assert not info["is_success"]


def test_configs_are_robot_start_poses(env: KitchenEnv) -> None:
    pool = env.config_pool()
    configs = np.concatenate([pool[s] for s in ("train", "valid", "test")])
    assert configs.shape == (300, 9)
    assert len(np.unique(np.round(configs, 6), axis=0)) == 300
    assert np.abs(configs[:, :7] - INIT_QPOS[:7]).max() <= kitchen.ARM_NOISE + 1e-12
    env.reset(options={"split": "valid", "index": 5})
    np.testing.assert_array_equal(env.data.qpos[9:], INIT_QPOS[9:])
    np.testing.assert_array_equal(env.robot_qpos(), pool["valid"][5])


def test_success_rule_is_per_task_element(env: KitchenEnv) -> None:
    obs, _ = env.reset(options={"split": "train", "index": 0})
    desired = obs["desired_goal"]
    achieved = obs["achieved_goal"].copy()
    achieved[MICROWAVE] = -0.75 + 0.29
    achieved[BURNER] = [-0.88 + 0.2, -0.01 + 0.2]  # norm 0.283 < 0.3
    assert env.success(achieved, desired)
    assert env.compute_reward(achieved, desired, {}) == 0.0
    far = achieved.copy()
    far[MICROWAVE] = -0.75 + BONUS_THRESH  # strictly within, as in Gymnasium-Robotics
    assert not env.success(far, desired)
    other = achieved.copy()
    other[:9] += 1.0  # robot and unscored objects do not matter
    other[23:] += 1.0
    assert env.success(other, desired)
    # vectorised over leading axes
    batch = np.stack([achieved, far, obs["achieved_goal"]])
    np.testing.assert_array_equal(env.success(batch, desired), [True, False, False])
    np.testing.assert_allclose(env.goal_distance(batch, desired)[0], 0.29)  # the worse element


def test_action_is_a_joint_velocity(env: KitchenEnv) -> None:
    env.reset(options={"split": "train", "index": 1})
    q = env.robot_qpos()
    action = np.zeros(9)
    action[0] = 0.5  # 1 rad/s on joint 1 for one 0.08 s step
    env._set_action(action)
    np.testing.assert_allclose(env.data.ctrl[0], q[0] + 1.0 * env.dt)
    np.testing.assert_allclose(env.data.ctrl[1:], np.clip(q[1:], env._pos_bound[1:, 0], env._pos_bound[1:, 1]))
    obs, *_ = env.step(action)
    assert obs["observation"][0] > q[0] + 0.03
    assert env.dt == pytest.approx(0.08)


def test_expert_opens_microwave_and_turns_burner(env: KitchenEnv) -> None:
    expert, wins = KitchenExpert(), 0
    for index in (0, 11, 42):
        obs, _ = env.reset(options={"split": "train", "index": index})
        expert.reset(env, obs)
        for _ in range(env.horizon):
            obs, _, _, truncated, info = env.step(expert.act(obs))
            assert not info["unstable"]
        assert truncated
        errors = env.task_errors(obs["achieved_goal"], obs["desired_goal"])
        wins += bool(info["is_success"])
        assert env.joint_value("microwave") < -0.45, (index, errors)
    assert wins == 3


# ------------------------------------------------------------------ the authors' kitchen (pear/Kitchen-v1)
@pytest.fixture(scope="module")
def task_env() -> TaskKitchenEnv:
    return TaskKitchenEnv()


def test_authors_kitchen_goal_is_the_three_task_joints(task_env: TaskKitchenEnv) -> None:
    obs, info = task_env.reset(options={"split": "train", "index": 0})
    assert obs["observation"].shape == (30,) and obs["achieved_goal"].shape == obs["desired_goal"].shape == (3,)
    np.testing.assert_array_equal(obs["desired_goal"], [-0.88, -0.01, -0.75])
    np.testing.assert_array_equal(obs["achieved_goal"], task_env.data.qpos[[*BURNER, MICROWAVE]])
    assert (task_env.c, task_env.horizon) == (17, 289) and not info["is_success"]
    # the success rule is the harder kitchen's on those joints: each task element strictly within 0.3
    near = np.array([-0.88 + 0.2, -0.01 + 0.2, -0.75 + 0.29])
    assert task_env.success(near, obs["desired_goal"]) and not task_env.success(near + [0, 0, 0.02], obs["desired_goal"])
    np.testing.assert_allclose(task_env.goal_distance(near, obs["desired_goal"]), 0.29)


def test_authors_kitchen_trains_from_one_start_and_tests_on_perturbed_ones(task_env: TaskKitchenEnv) -> None:
    pool = task_env.config_pool()
    assert len(np.unique(pool["train"], axis=0)) == 1  # the authors' one deterministic start
    np.testing.assert_array_equal(pool["train"][0, :7], INIT_QPOS[:7])  # FrankaKitchen-v1's arm pose
    held = np.concatenate([pool["valid"], pool["test"]])
    assert len(np.unique(np.round(held, 6), axis=0)) == 200
    assert 0.05 < np.abs(held[:, :7] - INIT_QPOS[:7]).max() <= kitchen.HELDOUT_NOISE + 1e-12
    # fresh training starts are the train start too: nothing of the held-out ones leaks into training
    np.testing.assert_array_equal(task_env.sample_training_config(np.random.default_rng(0)), pool["train"][0])
    noisy = TaskKitchenEnv(start_noise=0.05).config_pool()["train"]
    assert len(np.unique(np.round(noisy, 6), axis=0)) == 100 and np.abs(noisy[:, :7] - INIT_QPOS[:7]).max() <= 0.05
    with pytest.raises(ValueError, match="start_noise"):
        TaskKitchenEnv(start_noise=-0.1)


def _solve(env, expert, split: str, index: int) -> tuple[bool, int | None]:
    """(success at the end of the episode, the step at which both tasks were first done)."""
    obs, _ = env.reset(options={"split": split, "index": index})
    expert.reset(env, obs)
    done = None
    for t in range(env.horizon):
        obs, _, _, _, info = env.step(expert.act(obs))
        if info["is_success"] and done is None:
            done = t + 1
    return bool(info["is_success"]), done


def test_authors_kitchen_expert_finishes_in_about_half_the_horizon(task_env: TaskKitchenEnv) -> None:
    expert = make_expert("kitchen")
    for split, index in (("train", 0), ("test", 0), ("test", 1)):
        success, done = _solve(task_env, expert, split, index)
        assert success and done is not None and done <= 0.5 * task_env.horizon, (split, index, done)
