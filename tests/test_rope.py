"""Rope: stability under arbitrary pokes, goal reachability and difficulty, the poker's success."""

from __future__ import annotations

import time

import numpy as np
import pytest

from pear.envs import rope
from pear.envs.base import _draw_pool
from pear.envs.rope import AnchoredRopeEnv, DrawnApartRopeEnv, RopeEnv
from pear.experts.rope import RopePoker

SAMPLE = range(12)  # train configurations used by the goal and expert tests (goals cached per process)


@pytest.fixture(scope="module")
def env() -> RopeEnv:
    return RopeEnv()


def _adversarial_action(env: RopeEnv, rng: np.random.Generator, k: int) -> np.ndarray:
    """Uniform pokes, pokes landing on a link, pokes along the rope axis, pokes at the workspace corners."""
    links = env.links_xy()
    mode = k % 4
    if mode == 0:
        return rng.uniform(-1.0, 1.0, 3)
    if mode == 1:
        p = links[rng.integers(len(links))] + rng.normal(0.0, 0.005, 2)
        return env.poke_to_action(p, rng.uniform(-np.pi, np.pi))
    if mode == 2:
        end, nb = (links[0], links[1]) if rng.random() < 0.5 else (links[-1], links[-2])
        out = (end - nb) / np.linalg.norm(end - nb)
        return env.poke_to_action(end + 0.025 * out, float(np.arctan2(-out[1], -out[0])))
    return rng.choice([-1.0, 1.0], 3) * rng.uniform(0.9, 1.0, 3)


def test_pool_is_cheap_and_configs_hold_start_and_seed(env: RopeEnv) -> None:
    t = time.perf_counter()
    pool = _draw_pool(env)
    assert time.perf_counter() - t < 2.0
    assert pool["train"].shape == (100, rope.START_SIZE + 1)
    bends = pool["train"][:, 3:rope.START_SIZE]
    assert np.abs(bends).max() <= rope.BEND_LIMIT


def test_stability_under_many_pokes(env: RopeEnv) -> None:
    rng = np.random.default_rng(0)
    geo = env.geometry()
    for k in range(500):
        if k % 100 == 0:
            env.reset(options={"split": "train", "index": k // 100})
        obs, _, terminated, _, info = env.step(_adversarial_action(env, rng, k))
        assert not info["unstable"] and not terminated, k
        assert np.all(np.isfinite(obs["observation"])) and np.all(np.isfinite(env.data.qvel))
        xy = env.links_xy()
        # link order and spacing, bends within the limit, the rope flat on the table and at rest
        np.testing.assert_allclose(np.linalg.norm(np.diff(xy, axis=0), axis=1), geo["spacing"], atol=1e-9)
        assert np.abs(env.bend_angles()).max() <= geo["bend_limit"] + 0.005, k
        assert np.abs(env.links_z() - geo["radius"]).max() < 0.002, k
        assert np.abs(xy).max() < geo["table_half"] - 0.05, k
        assert np.abs(env.data.qvel).max() < 0.1, k


def test_goals_are_reachable_ropes_and_not_trivial(env: RopeEnv) -> None:
    geo = env.geometry()
    for i in SAMPLE:
        obs, info = env.reset(options={"split": "train", "index": i})
        goal = obs["desired_goal"].reshape(-1, 2)
        np.testing.assert_allclose(np.linalg.norm(np.diff(goal, axis=0), axis=1), geo["spacing"], atol=1e-9)
        d0 = float(env.goal_distance(obs["achieved_goal"], obs["desired_goal"]))
        assert d0 > 2 * env.delta and not info["is_success"], (i, d0)
        assert d0 < 1.5, (i, d0)
    # the cached goal is what re-running the configuration's seeded pokes produces
    config = env.config_pool()["train"][SAMPLE[0]]
    fresh = env._make_goal(config[:rope.START_SIZE], int(config[rope.START_SIZE]))
    np.testing.assert_array_equal(fresh, env._goal_for(config))


def test_action_poke_round_trip(env: RopeEnv) -> None:
    start, theta = np.array([0.1, -0.2]), 2.5
    back_start, back_theta = env.action_to_poke(env.poke_to_action(start, theta))
    np.testing.assert_allclose(back_start, start, atol=1e-6)
    assert abs(back_theta - theta) < 1e-5


def test_poker_succeeds_on_a_sample(env: RopeEnv) -> None:
    expert, wins = RopePoker(), 0
    for i in SAMPLE:
        obs, _ = env.reset(options={"split": "train", "index": i})
        expert.reset(env, obs)
        for _ in range(env.horizon):
            obs, _, _, _, info = env.step(expert.act(obs))
            assert not info["unstable"]
            if info["is_success"]:
                wins += 1
                break
    assert wins >= 0.6 * len(SAMPLE)


# ------------------------------------------------------------------ the anchored rope (pear/Rope-v1)
@pytest.fixture(scope="module")
def anchored() -> AnchoredRopeEnv:
    return AnchoredRopeEnv()


def test_anchored_rope_bends_but_never_slides_or_turns(anchored: AnchoredRopeEnv) -> None:
    rng = np.random.default_rng(1)
    geo = anchored.geometry()
    fixed = rope.anchored_chain_xy(np.zeros(rope.N_BENDS))[:2]
    moving, over = [], []
    for k in range(300):
        if k % 60 == 0:
            anchored.reset(options={"split": "train", "index": k // 60})
        _, _, _, _, info = anchored.step(_adversarial_action(anchored, rng, k))
        assert not info["unstable"], k
        xy = anchored.links_xy()
        np.testing.assert_allclose(xy[:2], fixed, atol=1e-9)  # the anchor link and its tip
        np.testing.assert_allclose(np.linalg.norm(np.diff(xy, axis=0), axis=1), geo["spacing"], atol=1e-9)
        # the pin's play holds the rope on the table, however a poke squeezes it
        assert np.abs(anchored.links_z() - geo["radius"]).max() < rope.ANCHOR_PLAY + 0.001, k
        moving.append(np.abs(anchored.data.qvel).max())
        over.append(np.abs(anchored.bend_angles()).max() - geo["bend_limit"])
    # a poke lowered onto a link can pinch it against the chain, which cannot give way: in a few pokes of
    # 1000 of these the link whips out as the pusher lifts, past its hinge limit for a moment (the limit
    # is a soft constraint) and still swinging when the poke ends
    over, moving = np.array(over), np.array(moving)
    assert np.mean(over <= 0.005) >= 0.99 and over.max() < 0.05
    assert np.mean(moving < 0.1) >= 0.99


def test_subgoal_space_names_exactly_the_shapes_the_rope_takes(anchored: AnchoredRopeEnv) -> None:
    rng = np.random.default_rng(2)
    u = rng.uniform(-1.0, 1.0, (64, rope.N_BENDS))
    shapes = anchored.subgoal_to_goal(u).reshape(64, rope.N_LINKS, 2)
    assert anchored.subgoal_space.shape == (rope.N_BENDS,)
    np.testing.assert_allclose(np.linalg.norm(np.diff(shapes, axis=1), axis=2), rope.SPACING, atol=1e-12)
    np.testing.assert_allclose(anchored.goal_to_subgoal(shapes.reshape(64, -1)), u, atol=1e-6)
    # the decoding is the simulated chain's own kinematics: put the rope in those bends and read it back
    anchored.reset(options={"split": "train", "index": 0})
    anchored._set_rope(np.concatenate([u[0] * rope.BEND_LIMIT, [0.0]]))
    np.testing.assert_allclose(anchored.links_xy(), shapes[0], atol=1e-9)
    # every goal is such a shape: encoding it loses nothing the success test could see
    for i in SAMPLE:
        goal = anchored.reset(options={"split": "train", "index": i})[0]["desired_goal"]
        back = anchored.subgoal_to_goal(anchored.goal_to_subgoal(goal))
        assert float(anchored.goal_distance(back, goal)) < 0.01 * anchored.delta, i


def test_noop_poke_leaves_the_rope_alone(anchored: AnchoredRopeEnv) -> None:
    for i in SAMPLE[:4]:
        before = anchored.reset(options={"split": "train", "index": i})[0]["achieved_goal"]
        after = anchored.step(anchored.noop_action())[0]["achieved_goal"]
        np.testing.assert_allclose(after, before, atol=1e-4)


def test_anchored_goals_are_reachable_and_not_trivial(anchored: AnchoredRopeEnv) -> None:
    dists = []
    for i in SAMPLE:
        obs, info = anchored.reset(options={"split": "train", "index": i})
        d0 = float(anchored.goal_distance(obs["achieved_goal"], obs["desired_goal"]))
        assert d0 > anchored.delta and not info["is_success"], (i, d0)
        dists.append(d0)
    assert np.median(dists) > 2 * anchored.delta


def _poker_wins(env: RopeEnv) -> int:
    """Judged as collection judges a demo: success at the end of the whole episode, on SAMPLE's configurations."""
    expert, wins = RopePoker(), 0
    for i in SAMPLE:
        obs, _ = env.reset(options={"split": "train", "index": i})
        expert.reset(env, obs)
        for _ in range(env.horizon):
            obs, _, _, _, info = env.step(expert.act(obs))
        wins += int(info["is_success"])
    return wins


def test_poker_solves_the_anchored_rope_and_holds_it(anchored: AnchoredRopeEnv) -> None:
    assert _poker_wins(anchored) >= 0.95 * len(SAMPLE)


# ------------------------------------------------- rope-v2: start and goal drawn apart (pear/Rope-v2)
@pytest.fixture(scope="module")
def apart() -> DrawnApartRopeEnv:
    return DrawnApartRopeEnv()


def test_start_and_goal_come_from_different_trajectories(apart: DrawnApartRopeEnv) -> None:
    pool = apart.config_pool()
    for split, configs in pool.items():
        assert configs.shape == (100, 3) and np.all(configs[:, 0] != configs[:, 1]), split
        assert len(set(configs[:, 0])) == 100, split  # each of the split's trajectories ends as one goal
    for i in SAMPLE[:4]:
        obs, info = apart.reset(options={"split": "test", "index": i})
        goal_seed, start_seed, t = pool["test"][i]
        np.testing.assert_allclose(apart.bend_angles(), apart.trajectory(int(start_seed))[int(t)], atol=1e-12)
        apart._set_rope(apart.trajectory(int(goal_seed))[-1])
        np.testing.assert_allclose(apart.links_xy().ravel(), obs["desired_goal"], atol=1e-12)
        # unrelated shapes, never already within δ
        assert float(apart.goal_distance(obs["achieved_goal"], obs["desired_goal"])) > apart.delta


def test_held_out_ropes_never_reach_training(apart: DrawnApartRopeEnv) -> None:
    pool = apart.config_pool()
    held_out = {float(x) for split in ("valid", "test") for x in pool[split][:, :2].ravel()}
    train = set(pool["train"][:, :2].ravel())
    assert not held_out & train
    rng = np.random.default_rng(0)
    fresh = np.stack([apart.sample_training_config(rng) for _ in range(500)])
    assert not held_out & set(fresh[:, :2].ravel()) and set(fresh[:, :2].ravel()) <= train


def test_pokes_are_weak_and_depend_on_the_rope(apart: DrawnApartRopeEnv, anchored: AnchoredRopeEnv) -> None:
    """The force-limited pusher moves the rope less than the kinematic one, and less the more it drags."""
    moved = {}
    for env in (apart, anchored):
        rng, out = np.random.default_rng(3), []
        for i in SAMPLE[:6]:
            env.reset(options={"split": "train", "index": i})
            before = env.links_xy().ravel()
            env._run_poke(*env._random_hitting_poke(rng))
            out.append(np.linalg.norm(env.links_xy().ravel() - before))
        moved[env] = np.mean(out)
    assert moved[apart] < 0.4 * moved[anchored]
    # the same poke through the tip and through the middle of the straight rope: the tip gives way further
    shift = {}
    for link in (14, 5):
        apart._set_rope(np.zeros(rope.N_LINKS - 1))
        xy = apart.links_xy()
        apart._run_poke(xy[link] - np.array([0.0, 0.03]), np.pi / 2)
        shift[link] = float(apart.links_xy()[link, 1] - xy[link, 1])
    assert shift[14] > 1.2 * shift[5] > 0


def test_poker_on_the_drawn_apart_rope(apart: DrawnApartRopeEnv) -> None:
    """The expert's measured success within the 25 pokes (0.97 of the 100 train configurations; these 12: 11)."""
    assert _poker_wins(apart) >= 11
