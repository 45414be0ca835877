"""RAPS primitives (envs/primitives.py): the wrapper keeps the goal-env contract, the primitives do what
they say on pick, maze and kitchen, episodes keep the underlying step budget, and `raps` trains."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pear.envs
from pear.errors import UsageError
from pear.learn.presets import resolve
from pear.envs.primitives import PrimitiveEnv
from pear.learn.evaluation import evaluate
from pear.learn.trainer import Trainer
from pear_cli.app import run as cli

from smoke import smoke

#: how close a go-to must bring the gripper to its target (m)
TOL = 0.01


def _action(env: PrimitiveEnv, name: str, args=()) -> np.ndarray:
    """The action that picks primitive ``name`` with ``args`` (other scores and arguments at -1)."""
    a = -np.ones(env.action_space.shape, np.float32)
    k = [p.name for p in env.primitives].index(name)
    a[k] = 1.0
    start = len(env.primitives) + sum(p.n_args for p in env.primitives[:k])
    a[start:start + len(args)] = args
    return a


def _unit(env: PrimitiveEnv, x: np.ndarray) -> np.ndarray:
    """move_to argument of a world point."""
    return 2.0 * (np.asarray(x) - env.prims.low) / (env.prims.high - env.prims.low) - 1.0


@pytest.fixture(scope="module", params=["pick", "maze"])
def wrapped(request):
    env = PrimitiveEnv(pear.envs.make(request.param))
    yield env
    env.close()


def test_gymnasium_check_env(wrapped):
    check_env(wrapped, skip_render_check=True)


def test_goal_env_contract(wrapped):
    base = wrapped.unwrapped
    assert (wrapped.max_steps, wrapped.delta) == (base.c, base.delta)
    assert wrapped.horizon == base.horizon // base.c  # maze 15, pick 7 primitive calls
    obs, info = wrapped.reset(options={"split": "test", "index": 7})
    assert info["split"] == "test" and info["index"] == 7 and base.configuration == ("test", 7)
    assert wrapped.observation_space.contains(obs) and set(obs) == {"observation", "achieved_goal", "desired_goal"}
    obs, reward, terminated, truncated, info = wrapped.step(wrapped.action_space.sample())
    assert not terminated and reward == wrapped.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
    assert info["is_success"] == bool(wrapped.success(obs["achieved_goal"], obs["desired_goal"]))
    batch = np.stack([obs["achieved_goal"], obs["desired_goal"]])
    np.testing.assert_array_equal(wrapped.compute_reward(batch, np.stack([obs["desired_goal"]] * 2), {}), [reward, 0.0])
    np.testing.assert_array_equal(wrapped.goal_distance(batch, batch), [0.0, 0.0])


def test_episode_is_the_underlying_step_budget_split_into_primitive_calls(wrapped):
    rng = np.random.default_rng(0)
    base = wrapped.unwrapped
    for index in range(2):
        wrapped.reset(options={"split": "train", "index": index})
        for call in range(wrapped.horizon):
            _, _, terminated, truncated, info = wrapped.step(rng.uniform(-1, 1, wrapped.action_space.shape))
            assert not terminated and info["env_steps"] == wrapped.max_steps
            assert truncated == (call == wrapped.horizon - 1) and not info["unstable"]
        assert base._t == base.horizon
    # a shorter primitive budget than c splits the same episode into more calls, the last one cut short
    short = PrimitiveEnv(type(base)(), max_steps=base.c - 1)
    short.reset(options={"split": "train", "index": 0})
    steps = [short.step(short.action_space.sample())[4]["env_steps"] for _ in range(short.horizon)]
    assert short.horizon == -(-base.horizon // (base.c - 1)) and sum(steps) == base.horizon
    assert steps[:-1] == [base.c - 1] * (short.horizon - 1) and 1 <= steps[-1] <= base.c - 1


def test_decode_picks_the_argmax_primitive_and_its_own_arguments():
    env = PrimitiveEnv(pear.envs.make("pick"))
    assert env.action_space.shape == (4 + 3 + 3,)
    prim, args = env.decode(_action(env, "move_by", [0.1, 0.2, 0.3]))
    assert prim.name == "move_by" and np.allclose(args, [0.1, 0.2, 0.3])
    prim, args = env.decode(_action(env, "close"))
    assert prim.name == "close" and args.shape == (0,)


def test_pick_go_to_reaches_the_target_and_gripper_primitives_move_the_fingers():
    env = PrimitiveEnv(pear.envs.make("pick"))
    base = env.unwrapped
    env.reset(options={"split": "test", "index": 0})
    for target in (base.gripper_position() + [0.05, -0.05, -0.04], np.array([1.3, 0.75, 0.5])):
        _, _, _, _, info = env.step(_action(env, "move_to", _unit(env, target)))
        assert info["primitive"] == "move_to" and info["env_steps"] <= env.max_steps
        assert np.linalg.norm(base.gripper_position() - target) <= TOL
    start = base.gripper_position()
    env.step(_action(env, "move_by", [0.0, 0.0, 0.4]))  # 0.4 * MOVE_BY = 6 cm up
    np.testing.assert_allclose(base.gripper_position(), start + [0.0, 0.0, 0.06], atol=TOL)
    env.step(_action(env, "close"))
    assert base.finger_opening() < 0.01
    env.step(_action(env, "open"))
    assert base.finger_opening() > 0.09
    env.step(_action(env, "close"))
    assert base.finger_opening() < 0.01


def test_pick_primitives_solve_the_task_when_scripted():
    """move_to above the block, down, close, move_to the goal: the primitive set can express pick."""
    env = PrimitiveEnv(pear.envs.make("pick"))
    base = env.unwrapped
    obs, _ = env.reset(options={"split": "test", "index": 1})
    block = base.object_position()
    for name, x in (("move_to", block + [0, 0, 0.06]), ("move_to", block + [0, 0, 0.06]), ("move_to", block),
                    ("close", None), ("move_to", obs["desired_goal"]), ("move_to", obs["desired_goal"])):
        obs, _, _, truncated, info = env.step(_action(env, name, () if x is None else _unit(env, x)))
        assert not truncated
    assert info["is_success"]


def test_maze_go_to_reaches_a_target_in_sight_and_is_stopped_by_walls():
    env = PrimitiveEnv(pear.envs.make("maze"))
    base = env.unwrapped
    obs, _ = env.reset(options={"split": "test", "index": 0})
    start = obs["achieved_goal"][:2]
    # a free target 10 cm away whose straight segment from the start is clear of walls
    angles = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    for angle in angles:
        target = start + 0.1 * np.array([np.cos(angle), np.sin(angle)])
        segment = start + np.linspace(0, 1, 20)[:, None] * (target - start)
        if base.is_free(segment, margin=0.005).all():
            break
    else:
        pytest.fail("no free direction around the start cell")
    obs, _, _, _, info = env.step(_action(env, "move_to", _unit(env, target)))
    assert np.linalg.norm(obs["achieved_goal"][:2] - target) <= TOL
    assert obs["achieved_goal"][2] == pytest.approx(base.goal_height, abs=2e-3)
    obs, _, _, _, info = env.step(_action(env, "move_by", [0.0, 0.0]))  # holds where it is
    assert np.linalg.norm(obs["achieved_goal"][:2] - target) <= TOL
    # toward the border wall, 15 cm per call: the gripper ends against the wall, not through it
    for _ in range(4):
        obs, _, _, truncated, info = env.step(_action(env, "move_by", [-1.0, 0.0]))
    p = obs["achieved_goal"][:2]
    assert base.is_free(p) and not base.is_free(p - [0.01, 0.0])


def test_kitchen_primitives_move_the_end_effector_turn_the_wrist_and_work_the_fingers():
    env = PrimitiveEnv(pear.envs.make("kitchen"))
    base = env.unwrapped
    env.reset(options={"split": "test", "index": 0})
    pos, rot = base.site_pose("end_effector")
    env.step(_action(env, "move_by", [0.6, 0.0, 0.4]))
    new_pos, new_rot = base.site_pose("end_effector")
    np.testing.assert_allclose(new_pos, pos + 0.15 * np.array([0.6, 0.0, 0.4]), atol=TOL)
    assert np.linalg.norm(new_rot - rot) < 0.1  # orientation held
    q = base.robot_qpos()
    env.step(_action(env, "rotate", [0.5]))
    assert base.robot_qpos()[6] - q[6] == pytest.approx(0.5 * np.pi / 2, abs=0.05)
    env.step(_action(env, "close"))
    assert base.robot_qpos()[7:].sum() < 0.01
    env.step(_action(env, "open"))
    assert base.robot_qpos()[7:].sum() > 0.07


SMALL = smoke(eval_episodes=3, final_eval_episodes=3, repopulate_every=None, n_demos=None)


def test_raps_trains_and_evaluates_on_the_underlying_test_split(tmp_path):
    cfg = resolve("raps", "pick", "cpu", SMALL)
    assert cfg.structure.primitives and cfg.structure.levels == 1 and cfg.imitation.term == "none"
    trainer = Trainer(cfg, tmp_path / "raps")
    assert isinstance(trainer.env, PrimitiveEnv) and isinstance(trainer.eval_env, PrimitiveEnv)
    rows = trainer.run()
    assert [r["step"] for r in rows][:2] == [0, 150] and rows[-1]["final"]
    # env steps are the underlying env's (whole 49-step episodes), not primitive calls
    assert rows[-1]["env_steps"] == 49 * rows[-1]["episodes"] >= 300
    assert np.isfinite(rows[-1]["flat/loss_q"]) and 0.0 <= rows[-1]["test_success"] <= 1.0
    assert trainer.agent.spec.act_dim == trainer.env.action_space.shape[0] == 10
    assert evaluate(trainer.eval_env, trainer.agent, "test", 2)["episodes"] == 2
    assert trainer.eval_env.unwrapped.configuration == ("test", 1)  # the underlying env's test split


def test_raps_on_rope_is_a_one_line_usage_error(tmp_path, capsys):
    with pytest.raises(UsageError, match="no rope version"):
        PrimitiveEnv(pear.envs.make("rope"))
    assert cli(["train", "--algo", "raps", "--env", "rope", "--steps", "50", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "rope" in err[0]
    assert not (tmp_path / "r").exists()


def test_primitives_refuse_demo_imitation():
    with pytest.raises(UsageError, match="il=none"):
        Trainer(resolve("raps", "maze", "cpu", {**SMALL, "il": "bc"}), "unused")


def test_maze_primitive_actions_map_with_the_layout():
    """augment=reflect/dihedral on raps: a mapped primitive action on the mapped layout moves the gripper to
    the mapped place (move_to's point and move_by's displacement are planar vectors; scores are kept)."""
    env, twin = PrimitiveEnv(pear.envs.make("maze-v0")), PrimitiveEnv(pear.envs.make("maze-v0"))
    cfg = env.unwrapped.config_pool()["train"][3]
    rng = np.random.default_rng(2)
    for flip in (1, 2, 4, 7):
        f = np.array([flip])
        obs, _ = env.reset(options={"config": cfg})
        images, _, _ = env.reflect(obs["observation"][None], [], None, f)
        twin_obs, _ = twin.reset(options={"config": env.unwrapped.mapped_config(cfg, flip)})
        np.testing.assert_allclose(images[0, 3:], twin_obs["observation"][3:])
        for _ in range(3):
            a = rng.uniform(-1, 1, env.action_space.shape)
            mapped = env.reflect(obs["observation"][None], [], a[None], f)[2][0]
            assert mapped[:2].tolist() == a[:2].tolist()
            obs = env.step(a)[0]
            q = twin.step(mapped)[0]["achieved_goal"]
            p = env.reflect(obs["observation"][None], [obs["achieved_goal"][None]], None, f)[1][0][0]
            # transposes are exact up to the fingers' 1.4 mm x/y footprint difference, which can decide
            # whether a 15-step move catches a gate's edge (1.4 cm apart here)
            np.testing.assert_allclose(p[:2], q[:2], atol=2e-2 if flip & 4 else 5e-3)
