"""Maze envs: layout rules, physical walls, rendering and the RRT expert (success, validity, determinism) of
the appendix maze (maze-v0); the authors' maze (maze, v1) against their numbers; the low level's
full-episode copy."""

from collections import deque

import numpy as np
import pytest

import pear.envs
from pear.envs.maze import GOAL_MODES, AuthorsMazeEnv, MazeEnv
from pear.errors import UsageError
from pear.experts import make_expert
from pear.experts.maze import RRTExpert

W, H = MazeEnv.grid_shape


@pytest.fixture(scope="module")
def env():
    e = pear.envs.make("maze-v0")
    yield e
    e.close()


def all_configs(mode):
    pool = MazeEnv(goal_mode=mode).config_pool()
    return np.concatenate([pool[s] for s in ("train", "valid", "test")])


def fields(cfg):
    wc, wr, gl, gr, gd, gu, si, sj, gi, gj = (int(v) for v in np.rint(cfg))
    return wc, wr, (gl, gr, gd, gu), (si, sj), (gi, gj)


def room(cell, wc, wr):
    return (cell[0] > wc, cell[1] > wr)


def reachable(grid, start, goal):
    seen, todo = {start}, deque([start])
    while todo:
        i, j = todo.popleft()
        for n in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
            if not grid[n] and n not in seen:
                seen.add(n)
                todo.append(n)
    return goal in seen


@pytest.mark.parametrize("mode", GOAL_MODES)
def test_layout_rules_hold_for_all_300_configurations(mode):
    for cfg in all_configs(mode):
        wc, wr, (gl, gr, gd, gu), start, goal = fields(cfg)
        # the appendix's ranges; W_P in [2, W-3] is the part of [1, W-2] that leaves every gate range non-empty
        assert 2 <= wc <= W - 3 and 2 <= wr <= H - 3
        assert 1 <= gl <= wc - 1 and wc + 1 <= gr <= W - 2 and 1 <= gd <= wr - 1 and wr + 1 <= gu <= H - 2
        grid = MazeEnv.layout_grid(cfg)
        assert grid[[0, -1], :].all() and grid[:, [0, -1]].all()  # border ring
        inner = grid[1:-1, 1:-1].copy()
        gates = [(gl, wr), (gr, wr), (wc, gd), (wc, gu)]
        assert not any(grid[g] for g in gates)
        for g in gates:
            inner[g[0] - 1, g[1] - 1] = True
        expected = np.zeros_like(inner)
        expected[wc - 1, :] = expected[:, wr - 1] = True
        np.testing.assert_array_equal(inner, expected)  # walls = one column + one row, minus the four gates
        assert not grid[start] and not grid[goal] and start != goal
        assert reachable(grid, start, goal)
        if mode == "fixed":
            assert start == (1, 1) and goal == (W - 2, H - 2)
        else:
            assert wc not in (start[0], goal[0]) and wr not in (start[1], goal[1])  # in rooms, not in gates
            assert room(start, wc, wr) != room(goal, wc, wr)


def test_goal_modes_give_different_pools_and_bad_mode_is_rejected():
    with pytest.raises(UsageError):
        MazeEnv(goal_mode="nope")
    fixed = MazeEnv(goal_mode="fixed")
    assert fixed._pool_variant() == "fixed"
    assert not np.array_equal(fixed.config_pool()["train"], pear.envs.make("maze-v0").config_pool()["train"])


def test_gate_is_wider_than_the_gripper(env):
    clearance = env.cell_size - 2 * env.gripper_half_extents.max()
    assert clearance > 0.012  # at least 6 mm on each side of the closed fingers


@pytest.mark.parametrize("index", [0, 17, 42])
def test_reset_sets_blocks_observation_and_goal(env, index):
    obs, _ = env.reset(options={"split": "train", "index": index})
    lay, grid = env.layout(), env.wall_grid()
    np.testing.assert_array_equal(grid, MazeEnv.layout_grid(env.config_vector))
    assert obs["observation"].shape == (124,)
    np.testing.assert_array_equal(obs["observation"][3:], grid.ravel().astype(float))
    np.testing.assert_array_equal(obs["observation"][:3], obs["achieved_goal"])
    np.testing.assert_allclose(obs["desired_goal"], env.cell_center(*lay["goal"]))
    assert obs["desired_goal"][2] == env.goal_height
    np.testing.assert_allclose(obs["achieved_goal"], env.cell_center(*lay["start"]), atol=2e-3)
    assert env.cell_of(obs["achieved_goal"]) == lay["start"]
    blocks = env._block_ids.reshape(W, H)
    on = grid.astype(int)
    np.testing.assert_array_equal(env.model.geom_contype[blocks], on)
    np.testing.assert_array_equal(env.model.geom_conaffinity[blocks], on)
    assert np.all((env.model.geom_rgba[blocks, 3] > 0) == grid)
    assert env.is_free(obs["achieved_goal"][:2]) and env.is_free(obs["desired_goal"][:2])


def _push(env, split, index, direction, steps=40):
    obs, _ = env.reset(options={"split": split, "index": index})
    trace = [obs["achieved_goal"]]
    a = np.zeros(4, dtype=np.float32)
    a[: 2] = direction
    for _ in range(steps):
        obs, *_ = env.step(a)
        trace.append(obs["achieved_goal"])
    return np.stack(trace)


def _find(env, pred):
    for split in ("train", "valid", "test"):
        for k, cfg in enumerate(env.config_pool()[split]):
            if pred(*fields(cfg)):
                return split, k
    pytest.skip("no configuration of the pool fits this check")


@pytest.mark.parametrize("axis", [0, 1])
def test_gripper_cannot_pass_through_a_wall(env, axis):
    """Pushed straight at the interior wall from a room, the gripper stops at its face."""
    def fits(wc, wr, gates, start, goal):
        wall = wc if axis == 0 else wr
        gate_lines = (gates[2], gates[3]) if axis == 0 else (gates[0], gates[1])
        return start[axis] < wall and start[1 - axis] not in gate_lines
    split, index = _find(env, fits)
    trace = _push(env, split, index, [1.0, 0.0] if axis == 0 else [0.0, 1.0])
    wall = env.layout()["wall_col" if axis == 0 else "wall_row"]
    face = env.grid_origin[axis] + wall * env.cell_size
    front = trace[:, axis] + env.gripper_half_extents[axis]
    assert front.max() < face + 0.004  # a few mm of soft-contact penetration at most
    assert front[-1] > face - 0.004  # and it did get there


def test_only_the_fingers_of_the_robot_collide(env):
    """The arm's other links never reach the walls; left colliding, MuJoCo would test their meshes against
    the base, torso and head (welded to the world, so no parent filter applies) every substep."""
    m = env.model
    robot = [g for g in range(m.ngeom) if m.body(m.geom_bodyid[g]).name.startswith("robot0:")]
    colliding = {m.body(m.geom_bodyid[g]).name for g in robot if m.geom_contype[g] or m.geom_conaffinity[g]}
    assert colliding == {"robot0:r_gripper_finger_link", "robot0:l_gripper_finger_link"}


def test_gripper_passes_a_gate_and_stops_at_the_border(env):
    def fits(wc, wr, gates, start, goal):
        return start[0] < wc and start[1] in (gates[2], gates[3])
    split, index = _find(env, fits)
    trace = _push(env, split, index, [1.0, 0.0], steps=60)
    border = env.grid_origin[0] + (W - 1) * env.cell_size
    front = trace[:, 0] + env.gripper_half_extents[0]
    assert front.max() < border + 0.004 and front[-1] > border - 0.004


def test_render_shows_walls_and_goal():
    e = pear.envs.make("maze-v0", render_mode="rgb_array", width=96, height=96)
    e.reset(options={"split": "train", "index": 3})
    try:
        img = e.render()
    except Exception as exc:  # no OpenGL backend on this machine
        pytest.skip(f"rendering unavailable: {exc}")
    finally:
        e.close()
    assert img.shape == (96, 96, 3)
    rgb = img.astype(float) / 255
    red = rgb[..., 0] - np.maximum(rgb[..., 1], rgb[..., 2]) > 0.3  # the goal marker (maybe under the arm)
    brown = (rgb[..., 0] > rgb[..., 1] + 0.08) & (rgb[..., 1] > rgb[..., 2] + 0.04) & ~red
    assert red.sum() >= 3 and brown.sum() >= 200


# ------------------------------------------------------------------------- expert
def run_episode(env, expert, split, index):
    obs, _ = env.reset(options={"split": split, "index": index})
    expert.reset(env, obs)
    actions = []
    for _ in range(env.horizon):
        a = expert.act(obs)
        actions.append(a)
        obs, _, _, truncated, info = env.step(a)
    assert truncated
    return info, np.stack(actions)


def test_expert_succeeds_on_a_sample_of_train_configurations(env):
    expert = make_expert("maze-v0")
    results = [run_episode(env, expert, "train", i)[0] for i in range(0, 100, 5)]
    assert not any(r["unstable"] for r in results)
    assert sum(r["is_success"] for r in results) >= 19  # >= 95% of 20


@pytest.mark.parametrize("index", [1, 8, 33])
def test_planned_path_is_collision_free_with_the_real_footprint(env, index):
    obs, _ = env.reset(options={"split": "valid", "index": index})
    for seed in (0, 1):
        expert = RRTExpert(seed=seed)
        expert.reset(env, obs)
        path = expert.path
        np.testing.assert_allclose(path[0], obs["achieved_goal"][:2])
        np.testing.assert_allclose(path[-1], obs["desired_goal"][:2])
        t = np.linspace(0, 1, 200)[:, None]
        points = np.concatenate([a + t * (b - a) for a, b in zip(path[:-1], path[1:])])
        assert env.is_free(points, margin=0.002).all()


def test_planner_is_deterministic_per_configuration():
    env_a, env_b = pear.envs.make("maze-v0"), pear.envs.make("maze-v0")
    env_b.reset(options={"split": "train", "index": 99})  # different history (start-pose cache, sim state)
    info_a, acts_a = run_episode(env_a, RRTExpert(seed=3), "train", 12)
    info_b, acts_b = run_episode(env_b, RRTExpert(seed=3), "train", 12)
    np.testing.assert_array_equal(acts_a, acts_b)
    assert info_a["is_success"] == info_b["is_success"]
    obs, _ = env_a.reset(options={"split": "train", "index": 12})
    p1, p2 = RRTExpert(seed=3), RRTExpert(seed=3)
    p1.reset(env_a, obs)
    p2.reset(env_a, obs)
    np.testing.assert_array_equal(p1.path, p2.path)


def test_slab_test_agrees_with_dense_sampling(env):
    obs, _ = env.reset(options={"split": "test", "index": 4})
    expert = RRTExpert()
    expert.reset(env, obs)
    rng = np.random.default_rng(0)
    low, high = env.bounds
    a, b = rng.uniform(low, high, size=(300, 2)), rng.uniform(low, high, size=(300, 2))
    b[:50, 0] = a[:50, 0]  # axis-parallel segments exercise the zero-direction case
    b[50:100, 1] = a[50:100, 1]
    t = np.linspace(0, 1, 2001)[:, None, None]
    dense = expert.point_free((a + t * (b - a)).reshape(-1, 2)).reshape(len(t), -1).all(axis=0)
    np.testing.assert_array_equal(expert.segments_free(a, b), dense)


def test_replanning_from_inside_the_safety_margin(env):
    """A gripper pressed against a wall (inside the planner's margin) still gets a way out and a path."""
    obs, _ = env.reset(options={"split": "train", "index": 6})
    expert = RRTExpert()
    expert.reset(env, obs)
    lay = env.layout()
    face = env.grid_origin[0] + lay["wall_col"] * env.cell_size
    j = next(j for j in range(1, H - 1) if env.wall_grid()[lay["wall_col"], j] and j != lay["wall_row"])
    pressed = np.array([face - env.gripper_half_extents[0] - 0.001, env.cell_center(0, j)[1]])
    assert env.is_free(pressed) and not expert.point_free(pressed)[0]
    path = expert.plan(pressed, obs["desired_goal"][:2])
    assert expert.point_free(path[1])[0]
    np.testing.assert_allclose(path[-1], obs["desired_goal"][:2])
    assert expert.segments_free(path[1:-1], path[2:]).all()


def test_gates_observation_gives_the_layout_as_gate_coordinates():
    """obs_mode="gates": xyz + the four gate cells' xy, on the same configuration pool as the grid."""
    env = MazeEnv(obs_mode="gates")
    obs, _ = env.reset(options={"split": "test", "index": 3})
    lay = env.layout()
    assert obs["observation"].shape == (11,) and env.observation_space["observation"].shape == (11,)
    gates = np.concatenate([env.cell_center(i, j)[:2] for i, j in lay["gates"]])
    np.testing.assert_allclose(obs["observation"][3:], gates)
    grid = MazeEnv.layout_grid(env.config_vector)
    for i, j in lay["gates"]:
        assert not grid[i, j] and (grid[i - 1, j] and grid[i + 1, j] or grid[i, j - 1] and grid[i, j + 1])
    np.testing.assert_array_equal(env.config_pool()["test"], MazeEnv().config_pool()["test"])
    with pytest.raises(UsageError):
        MazeEnv(obs_mode="nope")


def test_ego_observation_is_the_wall_grid_seen_from_the_gripper_cell():
    """obs_mode="ego": the 17 x 17 window of the wall grid centred on the gripper's cell (walls outside the
    grid), recomputed as the gripper moves; every inner cell is in view."""
    from pear.envs.maze import EGO

    env = MazeEnv(obs_mode="ego")
    obs, _ = env.reset(options={"split": "test", "index": 3})
    n = 2 * EGO + 1
    assert obs["observation"].shape == (3 + n * n,) == env.observation_space["observation"].shape
    grid = MazeEnv.layout_grid(env.config_vector)
    cells = set()
    for _ in range(4):
        ego = obs["observation"][3:].reshape(n, n)
        ci, cj = env.cell_of(obs["achieved_goal"][:2])
        cells.add((ci, cj))
        for a in range(n):
            for b in range(n):
                i, j = ci + a - EGO, cj + b - EGO
                assert ego[a, b] == (grid[i, j] if 0 <= i < W and 0 <= j < H else 1.0)
        assert abs(ci - 1) <= EGO and abs(ci - (W - 2)) <= EGO and abs(cj - 1) <= EGO and abs(cj - (H - 2)) <= EGO
        for _ in range(6):
            obs = env.step(np.array([0.8, 0.6, 0.0, 0.0]))[0]
    assert len(cells) > 1


def _start_on(env: MazeEnv, cfg: np.ndarray) -> dict:
    obs, info = env.reset(options={"config": cfg})
    assert info["split"] == "custom"
    return obs


@pytest.mark.parametrize("obs_mode", ["grid", "gates", "ego"])
def test_reflect_gives_the_mirrored_layouts_observation_and_motion(obs_mode):
    """reflect() of a row equals the row of the mirrored (and, with bit 2, transposed) layout, and mapped
    actions move the gripper to the mapped place (so augment=reflect/dihedral trains on transitions the env
    would produce; transposes up to the fingers' 1.4 mm x/y footprint difference)."""
    env, twin = MazeEnv(obs_mode=obs_mode), MazeEnv(obs_mode=obs_mode)
    cfg = env.config_pool()["train"][5]
    actions = np.random.default_rng(0).uniform(-1, 1, (12, 4))
    for flip in range(1, 8):
        obs = _start_on(env, cfg)
        mirrored = _start_on(twin, env.mapped_config(cfg, flip))
        f = np.array([flip])
        rows = lambda v: np.repeat(v[None], 12, axis=0)
        o, (g,), a = env.reflect(rows(obs["observation"]), [rows(obs["desired_goal"])], actions, np.full(12, flip))
        np.testing.assert_allclose(o[0, 3:], mirrored["observation"][3:], atol=1e-9)
        np.testing.assert_allclose(o[0, :3], mirrored["observation"][:3], atol=2e-3)
        np.testing.assert_allclose(g[0], mirrored["desired_goal"], atol=1e-9)
        for k in range(12):
            p = env.step(actions[k])[0]["achieved_goal"]
            q = twin.step(a[k])[0]["achieved_goal"]
        _, (p_mirrored,), _ = env.reflect(obs["observation"][None], [p[None]], None, f)
        np.testing.assert_allclose(p_mirrored[0], q, atol=5e-3)
        inverse = np.array([{5: 6, 6: 5}.get(flip, flip)])  # x-mirror after transpose = transpose after y-mirror
        back = env.reflect(*env.reflect(obs["observation"][None], [obs["desired_goal"][None]], actions[:1], f),
                           inverse)
        np.testing.assert_allclose(back[0][0], obs["observation"])
        np.testing.assert_allclose(back[2], actions[:1])


def test_fresh_maze_layouts_share_no_walls_and_gates_with_held_out_ones():
    """The maze's held-out unit is the layout: a fresh training draw never reuses the walls and gates of
    a valid or test configuration, even with other start and goal cells (draws that would are redrawn)."""
    env = MazeEnv()
    pool = env.config_pool()
    held = {tuple(c[:6]) for s in ("valid", "test") for c in pool[s]}
    rng = np.random.default_rng(1)
    layouts = {tuple(env.sample_training_config(rng)[:6]) for _ in range(2000)}
    assert not layouts & held and len(layouts) > 1000  # thousands of layouts, not the pool's 100


# ------------------------------------------------------------------ the authors' maze (v1)
@pytest.fixture(scope="module")
def v1():
    e = pear.envs.make("maze")
    yield e
    e.close()


def test_the_authors_layouts_follow_their_generator(v1):
    """All 300 configurations: their wall ranges (column 3..7, row 4..7), one gate per wall segment and none
    at the grid's edge, no border ring, their fixed start (1, 5) and goal (9, 9) cells."""
    assert isinstance(v1, AuthorsMazeEnv) and v1.grid_shape == (10, 11) and v1.goal_mode == "fixed"
    pool = v1.config_pool()
    for cfg in np.concatenate([pool[s] for s in ("train", "valid", "test")]):
        wc, wr, (gl, gr, gd, gu), start, goal = fields(cfg)
        assert 3 <= wc <= 7 and 4 <= wr <= 7
        assert 1 <= gl <= wc - 1 and wc + 1 <= gr <= 8 and 1 <= gd <= wr - 1 and wr + 1 <= gu <= 8
        assert start == (1, 5) and goal == (9, 9)
        grid = AuthorsMazeEnv.layout_grid(cfg)
        expected = np.zeros((10, 11), dtype=bool)
        expected[wc, :] = expected[:, wr] = True
        for g in ((gl, wr), (gr, wr), (wc, gd), (wc, gu)):
            expected[g] = False
        np.testing.assert_array_equal(grid, expected)
        assert reachable(np.pad(grid, 1, constant_values=True), (2, 6), (10, 10))  # the tray around the grid


def test_the_authors_pool_holds_300_distinct_layouts_and_no_held_out_one_trains(v1):
    """Start and goal are fixed, so the layouts themselves must differ; fresh training draws avoid the
    valid and test layouts."""
    pool = v1.config_pool()
    layouts = {s: {tuple(c[:6]) for c in pool[s]} for s in ("train", "valid", "test")}
    assert all(len(v) == 100 for v in layouts.values())
    assert not layouts["train"] & (layouts["valid"] | layouts["test"]) and not layouts["valid"] & layouts["test"]
    rng = np.random.default_rng(0)
    fresh = {tuple(v1.sample_training_config(rng)[:6]) for _ in range(300)}
    assert not fresh & (layouts["valid"] | layouts["test"])


def test_the_authors_geometry_pitch_gates_and_tray(v1):
    """Blocks of 4.6 cm on their 4.9 x 5.0 cm pitch from (1.08, 0.50): a gate is 5.2 cm wide along x and
    5.4 cm along y; slits between neighbouring blocks and at the tray are far narrower than the fingers."""
    v1.reset(options={"split": "train", "index": 0})
    np.testing.assert_allclose(v1.cell_center(0, 0)[:2], [1.08, 0.50])
    np.testing.assert_allclose(v1.cell_center(9, 10)[:2], [1.08 + 9 * 0.049, 0.50 + 10 * 0.05])
    lay = v1.layout()
    by_cell = {v1.cell_of([(b[0] + b[2]) / 2, (b[1] + b[3]) / 2]): b for b in v1.wall_boxes()[:v1.wall_grid().sum()]}
    (gl, wr), (wc, gd) = lay["gates"][0], lay["gates"][2]
    assert by_cell[(gl + 1, wr)][0] - by_cell[(gl - 1, wr)][2] == pytest.approx(0.052)  # gate in the row wall
    assert by_cell[(wc, gd + 1)][1] - by_cell[(wc, gd - 1)][3] == pytest.approx(0.054)  # gate in the column wall
    fingers = 2 * v1.gripper_half_extents.min()
    assert by_cell[(wc, 1)][1] - by_cell[(wc, 0)][3] == pytest.approx(0.004) and fingers > 0.025
    low, high = v1.bounds
    np.testing.assert_allclose([*low, *high], [1.052, 0.472, 1.548, 1.030])
    edge = [by_cell[(0, wr)][0] - low[0], high[0] - by_cell[(9, wr)][2], by_cell[(wc, 0)][1] - low[1],
            high[1] - by_cell[(wc, 10)][3]]
    assert max(edge) < 0.008  # the walls meet the tray
    assert 2 * 0.049 - 0.046 - fingers > 0.02  # gates leave about a centimetre of play on each side


def _starts_on_a_wall(cfg):
    wc, wr, gates, start, goal = fields(cfg)
    return bool(AuthorsMazeEnv.layout_grid(cfg)[start])


def _finger_bottom(env):
    """Lowest point of the closed fingers (their boxes point down)."""
    m, d = env.model, env.data
    ids = [m.geom(n).id for n in ("robot0:r_gripper_finger_link", "robot0:l_gripper_finger_link")]
    return min(d.geom_xpos[g][2] - (np.abs(d.geom_xmat[g].reshape(3, 3)) @ m.geom_size[g])[2] for g in ids)


def test_the_authors_start_and_heights(v1):
    """Their setup leaves the grip point at (1.13, 0.75, 0.56), over cell (1, 5); from the first step on it is
    pinned at 0.43, the fingertips 11.5 mm above the table and 28.5 mm below the blocks' tops (0.40 to 0.44),
    so no wall is passed over."""
    split, index = _find(v1, lambda wc, wr, gates, start, goal: wr != 5)
    obs, _ = v1.reset(options={"split": split, "index": index})
    np.testing.assert_allclose(obs["achieved_goal"], [1.13, 0.75, 0.56], atol=1.5e-3)
    assert v1.cell_of(obs["achieved_goal"]) == (1, 5) == v1.layout()["start"]
    assert _finger_bottom(v1) > 0.44 + 0.09  # the arm waits well above the walls
    for _ in range(5):
        obs = v1.step(np.zeros(4, dtype=np.float32))[0]
    assert obs["achieved_goal"][2] == pytest.approx(0.43, abs=1e-3) and v1.goal_height == pytest.approx(0.43)
    assert _finger_bottom(v1) == pytest.approx(0.4115, abs=1e-3)
    np.testing.assert_allclose(obs["achieved_goal"][:2], v1.cell_center(1, 5)[:2], atol=1e-3)
    np.testing.assert_allclose(obs["desired_goal"], [1.08 + 9 * 0.049, 0.95, 0.43])


def test_a_start_over_a_wall_rests_on_the_block_and_drops_off_into_a_room(v1):
    """Where the horizontal wall fills row 5 with no gate in column 1 (about a sixth of the pool), the first
    steps lower the gripper onto that block: it rests on its top, not pushed aside, and moved over the upper
    room it drops to the table there, as in the authors' simulation."""
    pool = v1.config_pool()
    share = np.mean([_starts_on_a_wall(c) for s in ("train", "valid", "test") for c in pool[s]])
    assert 0.1 < share < 0.25
    split, index = _find(v1, lambda wc, wr, gates, start, goal: wr == 5 and gates[0] != 1)
    obs, _ = v1.reset(options={"split": split, "index": index})
    assert v1.wall_grid()[1, 5]
    for _ in range(6):
        obs, _, _, _, info = v1.step(np.zeros(4, dtype=np.float32))
    assert not info["unstable"]
    assert _finger_bottom(v1) == pytest.approx(0.44, abs=2e-3)  # on the block's top
    np.testing.assert_allclose(obs["achieved_goal"][:2], v1.cell_center(1, 5)[:2], atol=1.5e-3)
    for _ in range(6):
        obs, _, _, _, info = v1.step(np.array([0.0, 1.0, 0.0, 0.0], dtype=np.float32))
    i, j = v1.cell_of(obs["achieved_goal"])
    assert i < v1.layout()["wall_col"] and j > 5 and not v1.wall_grid()[i, j]  # in the upper-left room
    assert obs["achieved_goal"][2] == pytest.approx(0.43, abs=2e-3) and not info["unstable"]


def test_the_authors_maze_resets_to_its_start_observes_its_grid_and_holds_at_the_tray(v1):
    obs, _ = v1.reset(options={"split": "test", "index": 5})
    assert obs["observation"].shape == (3 + 110,)
    np.testing.assert_array_equal(obs["observation"][3:], v1.wall_grid().ravel().astype(float))
    assert v1.cell_of(obs["achieved_goal"]) == (1, 5)
    np.testing.assert_allclose(obs["desired_goal"], v1.cell_center(9, 9))
    a = np.array([-1.0, 0.0, 0.0, 0.0])  # towards the tray wall at x = 1.052
    for _ in range(20):
        obs = v1.step(a)[0]
    left = obs["achieved_goal"][0] - v1.gripper_half_extents[0]
    assert abs(left - v1.bounds[0][0]) < 0.004


def test_the_authors_maze_has_no_symmetry_to_augment_with():
    """Its wall ranges are not mirror-symmetric: no reflect(), so augment is a usage error there; the cpu
    preset augments the appendix maze only."""
    from pear.learn.presets import resolve
    from pear.learn.trainer import Trainer

    assert getattr(pear.envs.make("maze"), "reflect", None) is None
    assert resolve("pear-irl", "maze").structure.augment == "none"
    assert resolve("pear-irl", "maze-v0").structure.augment == "dihedral"
    with pytest.raises(UsageError, match="reflect"):
        Trainer(resolve("hier", "maze", "cpu", {"augment": "reflect", "hidden": (8,)}), "unused")


def test_the_expert_solves_the_authors_mazes(v1):
    """A sample of the train layouts and the first five whose start is on a wall's top."""
    expert = make_expert("maze")
    on_wall = [i for i, c in enumerate(v1.config_pool()["train"]) if _starts_on_a_wall(c)][:5]
    results = [run_episode(v1, expert, "train", i)[0] for i in [*range(0, 100, 10), *on_wall]]
    assert not any(r["unstable"] for r in results) and all(r["is_success"] for r in results)


# ------------------------------------------------------------ the full-episode copy
@pytest.fixture(scope="module")
def v1_demos(tmp_path_factory):
    from pear.workflows.collect import collect

    path = tmp_path_factory.mktemp("maze") / "maze.h5"
    collect("maze", 2, path)
    return path


@pytest.mark.parametrize("on", [False, True])
def test_the_low_level_gets_each_whole_episode_under_its_final_goal_when_asked(v1_demos, tmp_path, on):
    """low_full_episode: besides its c-step segments, the low level's buffer holds each whole episode with
    the episode's final goal (one HER episode of the full horizon), and its expert rows the demos' own
    transitions under their final goal; off, only the segments and the subgoal rows."""
    from pear.learn.presets import resolve
    from pear.learn.trainer import Trainer

    over = {"steps": 1, "eval_every": 10, "eval_episodes": 1, "eval_train_episodes": 1, "final_eval_episodes": 1,
            "final_eval_train_episodes": 1, "hidden": (8,), "batch_size": 8, "updates_per_episode": 1, "demos": str(v1_demos),
            "low_full_episode": on, "eval_async": False, "snapshots": False}
    trainer = Trainer(resolve("pear-bc", "maze", "cpu", over), tmp_path / "run")
    trainer.run()
    low, horizon, c = trainer.agent.low, trainer.env.horizon, trainer.env.c
    buf = low.buffer
    assert buf.episodes == horizon // c + on and buf.transitions == horizon * (1 + on)
    goal = trainer.env.unwrapped.cell_center(9, 9)
    whole = np.nonzero(buf.valid[:buf.size] & (buf.ep_last[:buf.size] - np.arange(buf.size) == horizon))[0]
    assert len(whole) == on  # an episode's first row is `horizon` rows before its last
    if on:
        rows = slice(int(whole[0]), int(whole[0]) + horizon)
        np.testing.assert_allclose(buf.goal[rows], np.broadcast_to(goal, (horizon, 3)), atol=1e-6)
    demo_steps = sum(len(d) - 1 for d in trainer.demos)
    assert len(low.expert) == demo_steps * (1 + on)
    assert np.isclose(low.expert.data["goal"], goal, atol=1e-6).all(axis=1).sum() >= demo_steps * on
