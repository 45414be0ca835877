"""Fetch tasks (pick, bin, hollow): scene facts, observation modes, containment, and expert success."""

import numpy as np
import pytest

import pear.envs
from pear.envs import fetch
from pear.envs.fetch import BinEnv, HollowEnv, PickEnv
from pear.errors import UsageError
from pear.experts import make_expert

NAMES = ("pick", "bin", "hollow")
CLASSES = {"pick": PickEnv, "bin": BinEnv, "hollow": HollowEnv}


@pytest.fixture(scope="module", params=NAMES)
def env(request):
    e = pear.envs.make(request.param)
    yield e
    e.close()


def geom(env, name):
    return env.model.geom(name)


def world_box(env, name):
    """(centre, half-size) of an axis-aligned box geom in world coordinates (after mj_forward)."""
    return env.data.geom(name).xpos.copy(), geom(env, name).size.copy()


def run_expert(env, name, split, index):
    expert = make_expert(name)
    obs, _ = env.reset(options={"split": split, "index": index})
    expert.reset(env, obs)
    actions, unstable = [], False
    for _ in range(env.horizon):
        a = expert.act(obs)
        actions.append(a)
        obs, _, _, truncated, info = env.step(a)
        unstable |= info["unstable"]
    assert truncated
    return info["is_success"], unstable, np.array(actions)


# ------------------------------------------------------------------ spaces and options
@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("mode,dim", [("paper", 20), ("authors", 9)])
def test_observation_modes(name, mode, dim):
    e = pear.envs.make(name, obs_mode=mode)
    obs, _ = e.reset(options={"index": 0})
    assert obs["observation"].shape == (dim,) == e.observation_space["observation"].shape
    assert obs["achieved_goal"].shape == obs["desired_goal"].shape == (3,)
    p, o, q = obs["observation"][0:3], obs["observation"][3:6], obs["observation"][6:9]
    np.testing.assert_allclose(p, e.gripper_position())
    np.testing.assert_allclose(o, obs["achieved_goal"])
    np.testing.assert_allclose(q, o - p)
    if mode == "paper":
        e.step(np.array([1.0, 0.0, 0.0, 1.0]))
        obs, *_ = e.step(np.array([1.0, 0.0, 0.0, 1.0]))
        grip_v, finger = obs["observation"][9:12], obs["observation"][18]
        assert 0.01 < grip_v[0] < 0.05  # moving +x at most 0.05 m per env step
        assert finger == pytest.approx(e.finger_opening()) and finger > 0.05  # opened


def test_bad_options_raise_usage_error():
    with pytest.raises(UsageError):
        PickEnv(obs_mode="pixels")
    with pytest.raises(UsageError):
        PickEnv(delta=-1.0)


def test_delta_option_is_per_instance():
    e = PickEnv(delta=0.1)
    assert e.delta == 0.1 and PickEnv.delta == 0.05 and PickEnv().delta == 0.05
    goal = np.zeros(3)
    assert e.success(np.array([0.08, 0, 0]), goal) and not PickEnv().success(np.array([0.08, 0, 0]), goal)


def test_task_constants():
    assert (PickEnv.c, PickEnv.horizon) == (7, 49)
    assert (BinEnv.c, BinEnv.horizon) == (8, 64)
    assert (HollowEnv.c, HollowEnv.horizon) == (10, 100)
    assert PickEnv.reference_env_id == "FetchPickAndPlace-v4"


# ------------------------------------------------------------------ scene facts
def test_shrunk_table_with_tray_and_object_only_guards(env):
    table = env.model.body("table0").id
    top = env.model.geom_size[env.model.body_geomadr[table]]
    np.testing.assert_allclose(top[:2], fetch.TABLE_HALF)
    for side in ("x-", "x+", "y-", "y+"):
        assert geom(env, f"tray_{side}").contype[0] & 1  # the robot feels the tray walls
        guard = geom(env, f"guard_{side}")
        assert not (guard.contype[0] & 1 or guard.conaffinity[0] & 1)  # ... but not the guards
        assert guard.contype[0] & geom(env, "tray_x-").contype[0] == 0
    obj = env.model.body("object0").id
    for g in range(env.model.body_geomadr[obj], env.model.body_geomadr[obj] + env.model.body_geomnum[obj]):
        assert env.model.geom_contype[g] & fetch.GUARD_CONTYPE and env.model.geom_conaffinity[g] & fetch.GUARD_CONTYPE


@pytest.mark.parametrize("name", NAMES)
def test_object_starts_resting_on_the_table_inside_the_work_area(name):
    e = pear.envs.make(name)
    pool = e.config_pool()
    configs = np.concatenate([pool[s] for s in ("train", "valid", "test")])
    assert len(np.unique(np.round(configs, 6), axis=0)) == 300
    xy = configs[:, :2]
    assert np.all(np.abs(xy - fetch.TABLE_CENTER) <= np.array(fetch.WORK_HALF) + 1e-12)
    for index in (0, 57):
        obs, info = e.reset(options={"split": "test", "index": index})
        assert not info["is_success"]
        obj_z = e.object_position()[2]
        lowest = e.data.geom_xpos[e.model.body_geomadr[e.model.body("object0").id]][2]
        half_z = e.model.geom_size[e.model.body_geomadr[e.model.body("object0").id]][2]
        assert lowest - half_z == pytest.approx(fetch.TABLE_Z, abs=1e-3)  # bottom on the table top
        for _ in range(5):
            obs, *_ = e.step(np.zeros(4))
        assert e.object_position()[2] == pytest.approx(obj_z, abs=2e-3)  # and stays there, at rest


def test_pick_goal_in_the_air_at_a_fixed_height():
    pool = PickEnv().config_pool()["train"]
    z = pool[:, 4]
    assert np.all(z == fetch.TABLE_Z + fetch.BLOCK_HALF + fetch.PICK_GOAL_LIFT)
    assert np.all(np.abs(pool[:, 2:4] - fetch.TABLE_CENTER) <= fetch.WORK_HALF)


def test_bin_has_real_walls_and_the_goal_inside():
    e = BinEnv()
    e.reset(options={"index": 0})
    b = e.bin_geometry()
    walls = [f"bin_wall_{s}" for s in ("x-", "x+", "y-", "y+")]
    for name in walls + ["bin_floor"]:
        assert geom(e, name).contype[0] & 1  # collides with block and fingers
    tops = [world_box(e, w)[0][2] + world_box(e, w)[1][2] for w in walls]
    np.testing.assert_allclose(tops, fetch.TABLE_Z + 0.05)  # 5 cm tall
    (cx, cy, _), (hx, hy, _) = world_box(e, "bin_floor")
    assert (hx, hy) == pytest.approx((0.05, 0.05))  # 10 x 10 cm
    goal = e.bin_goal()
    inner = b["inner_half"]
    assert abs(goal[0] - cx) + fetch.BLOCK_HALF < inner and abs(goal[1] - cy) + fetch.BLOCK_HALF < inner
    assert goal[2] - fetch.BLOCK_HALF == pytest.approx(world_box(e, "bin_floor")[0][2] + fetch.BIN_FLOOR_HALF)
    # blocks never start under or against the bin
    cfg = e.config_pool()["train"]
    assert np.all(np.any(np.abs(cfg - [b["x"], b["y"]]) >= fetch.FIXTURE_CLEARANCE, axis=1))


def test_peg_fits_the_plate_hole():
    e = HollowEnv()
    e.reset(options={"index": 0})
    g = e.plate_geometry()
    (px, py, pz), peg_half = world_box(e, "peg")
    np.testing.assert_allclose(2 * peg_half, [0.02, 0.02, 0.08])  # 2 x 2 x 8 cm
    assert pz - peg_half[2] == pytest.approx(fetch.TABLE_Z)  # stands on the table
    assert peg_half[0] < g["hole_half"] and peg_half[1] < g["hole_half"]
    # the frame: four boxes of one free body, leaving a square hole around the plate centre
    plate = e.model.body("object0").id
    assert e.model.body_geomnum[plate] == 4 and e.model.jnt_type[e.model.body_jntadr[plate]] == 0  # mjJNT_FREE
    centre = e.data.xpos[plate]
    for s in ("x-", "x+", "y-", "y+"):
        c, h = world_box(e, f"plate_{s}")
        inner = np.abs(c[:2] - centre[:2]) - h[:2]
        assert np.max(inner) == pytest.approx(g["hole_half"])  # each bar's inner face bounds the hole
    # the goal is the plate top lying around the peg; a plate lying beside the peg is farther than delta
    goal = e.peg_goal()
    assert goal[:2] == pytest.approx([px, py]) and goal[2] == pytest.approx(fetch.TABLE_Z + 2 * g["half_thickness"])
    assert g["half"] + peg_half[0] > e.delta
    # the plate top centre is the achieved goal
    np.testing.assert_allclose(e.object_position(), centre + [0, 0, g["half_thickness"]])


# ------------------------------------------------------------------ dynamics
@pytest.mark.parametrize("name", NAMES)
def test_random_and_bang_bang_actions_stay_stable_and_on_the_table(name):
    e = pear.envs.make(name)
    rng = np.random.default_rng(0)
    for ep in range(3):
        e.reset(options={"index": ep})
        for _ in range(e.horizon):
            a = rng.uniform(-1, 1, 4) if ep == 0 else np.sign(rng.uniform(-1, 1, 4))
            _, _, _, _, info = e.step(a)
            assert not info["unstable"]
        o = e.object_position()
        assert o[2] > fetch.TABLE_Z - 0.005
        assert np.all(np.abs(o[:2] - fetch.TABLE_CENTER) < fetch.TABLE_HALF)


def test_observation_after_step_matches_restored_state(env):
    env.reset(options={"index": 4})
    for _ in range(6):
        obs, *_ = env.step(np.array([0.5, -0.5, -0.3, 1.0]))
    state = env.get_state()
    env.step(np.ones(4))
    env.set_state(state)
    np.testing.assert_array_equal(env._get_obs()["observation"], obs["observation"])


# ------------------------------------------------------------------ experts
SAMPLE = [("train", i) for i in range(0, 100, 12)] + [("test", 5), ("test", 50)]


@pytest.mark.parametrize("name", NAMES)
def test_expert_succeeds_on_a_sample_of_configurations(name):
    e = pear.envs.make(name)
    results = [run_expert(e, name, split, index) for split, index in SAMPLE]
    assert all(ok for ok, _, _ in results), [(s, i) for (s, i), (ok, _, _) in zip(SAMPLE, results) if not ok]
    assert not any(unstable for _, unstable, _ in results)


@pytest.mark.parametrize("name", NAMES)
def test_expert_is_deterministic_and_works_with_the_authors_observation(name):
    _, _, a = run_expert(pear.envs.make(name), name, "train", 3)
    _, _, b = run_expert(pear.envs.make(name), name, "train", 3)
    np.testing.assert_array_equal(a, b)
    assert np.all(np.abs(a) <= 1.0)
    ok, _, _ = run_expert(pear.envs.make(name, obs_mode="authors"), name, "train", 3)
    assert ok


def test_bin_expert_leaves_the_block_in_the_bin_released():
    e = BinEnv()
    ok, _, _ = run_expert(e, "bin", "train", 1)
    b = e.bin_geometry()
    o = e.object_position()
    assert ok and np.all(np.abs(o[:2] - [b["x"], b["y"]]) < b["inner_half"]) and o[2] < b["rim_z"]
    assert e.gripper_position()[2] > b["rim_z"] + 0.03  # backed off: the block rests on its own


def test_hollow_expert_leaves_the_plate_around_the_peg():
    e = HollowEnv()
    ok, _, _ = run_expert(e, "hollow", "train", 2)
    g = e.plate_geometry()
    o = e.object_position()
    assert ok and np.linalg.norm(o[:2] - [g["peg_x"], g["peg_y"]]) < g["hole_half"] - g["peg_half_x"]
    assert o[2] == pytest.approx(fetch.TABLE_Z + 2 * g["half_thickness"], abs=2e-3)  # flat on the table
    assert abs(e.object_quat()[0]) > 0.999
    assert e.gripper_position()[2] > o[2] + 0.03
