"""Four-room mazes: a closed Fetch gripper slides over a table between walls of blocks, in two versions.

The scene is composed at run time from the Fetch assets that ship inside gymnasium-robotics
(``robot.xml`` and ``shared.xml`` are included by absolute path, nothing is copied). The full 7-DOF arm
is simulated; the base, torso, head and finger joints are removed (they are passive or locked in this
task), so the fingers stay closed and only the arm moves. A mocap body welded to the gripper follows
``gripper + 0.05 * a[:2]`` in the plane at a fixed height; ``a[2]`` and ``a[3]`` are ignored.

Both versions share the scene builder, the blocks, the configuration vector and the observations; they
differ in the grid, what bounds the table and the layout generator (docs/environments.md compares them):

- :class:`MazeEnv` (``pear/Maze-v0``, the paper's appendix): an 11 x 11 grid of 4.6 cm cells whose outer
  ring is a border wall. One vertical wall fills column ``W_P``, one horizontal wall row ``H_P``, and each
  of the four wall segments has one gate (a missing block). The appendix picks W_P from "(1, W-2)" and the
  gates from "(1, W_P-1)", "(W_P+1, W-2)" (horizontal wall) and "(1, H_P-1)", "(H_P+1, H-2)" (vertical
  wall). With the gate ranges read as inclusive, they are exactly the inner cells of each segment, and they
  are all non-empty only for W_P in [2, W-3] (the open interval (1, W-2)), which is what is drawn; likewise
  for H_P. A gate (4.6 cm) leaves about 8 mm of play on each side of the closed fingers (3.0 x 2.7 cm).
- :class:`AuthorsMazeEnv` (``pear/Maze-v1``, the maze the authors' code ran): 4.6 cm blocks on a 4.9 x 5.0
  cm pitch, 10 columns by 11 rows, filling their table edge to edge inside its low tray walls (no border
  ring). The vertical wall stands in column 3..7, the horizontal one in row 4..7; the gates of the
  horizontal wall lie in columns [1, W_P-1] and [W_P+1, 8], those of the vertical wall in rows [1, H_P-1]
  and [H_P+1, 8], so no gate is at the grid's edge. A gate is 5.2 cm wide along x (in the horizontal
  wall) and 5.4 cm along y; the 3 to 4 mm slits between neighbouring blocks and the 4 to 7 mm ones at the
  tray are far narrower than the fingers. The grip point is pinned 3 cm above the table (the authors'
  heights, fingertips 2.85 cm below the blocks' tops, so no wall can be passed over). Start cell (1, 5) and
  goal cell (9, 9) are fixed; the episode starts with the gripper where the authors' setup leaves it, 16 cm
  above the table over the start cell, and the first step lowers it: onto the table, or, where the
  horizontal wall fills row 5 with no gate in column 1, onto that wall's top (see :class:`AuthorsMazeEnv`).

Walls are pre-declared 4.6 x 4.6 x 4 cm box geoms, one per cell: a block not in use is switched off
(``contype = conaffinity = 0``, alpha 0), so it neither collides nor shows. The blocks are compiled
colliding, because MuJoCo leaves geoms that cannot collide at compile time out of collision detection for
good.

Start and goal are cell centres, the goal at the episode's gripper height. ``goal_mode="random"`` (v0's
default): a random cell in one room and a random cell in another room. ``"fixed"`` (v1's default, as the
authors): v0 start (1, 1), goal (W-2, H-2), opposite corners; v1 the authors' cells. The configuration vector is
``[W_P, H_P, gate_left_i, gate_right_i, gate_low_j, gate_high_j, start_i, start_j, goal_i, goal_j]``.
At reset the arm is put at rest over the start cell (v0 at the episode's height, v1 at the authors' start
height): from a home pose it follows the mocap for ``SETTLE_STEPS`` physics steps with all walls off (a pure
function of the start cell, cached per cell).

Observation, ``obs_mode="grid"`` (default, the paper's [p, M]): grip-site xyz (3) + the wall grid (1 =
wall; v0 121 cells, 124 in all; v1 110, 113 in all, the paper's stated size of M). Grid convention:
``wall_grid()[i, j]`` is cell column ``i`` (along x) and row ``j`` (along y); the observation holds it
flattened in C order (``i * H + j``). ``obs_mode="gates"`` (11): grip-site xyz + the world xy of the four
gate cells (left and right gate of the horizontal wall, lower and upper gate of the vertical wall), which
also fix both walls: the same layout as a few smooth coordinates instead of a grid of bits, for studying
how far held-out layouts are a representation problem (results/investigations.md). ``obs_mode="ego"``
(v0 292, v1 444): grip-site xyz + the same wall grid seen from the gripper's cell, a square window centred
on it (v0 17 x 17, v1 21 x 21; cells outside the grid read as wall), flattened in the grid's order: every
cell the gripper can stand in is in view from every other, so it holds what the grid holds, but a gate
beside the gripper is the same input wherever the gripper stands. Achieved goal: grip-site xyz. Only v0's
layouts are closed under the grid's mirrors and transposes (:meth:`MazeEnv.reflect`); v1's wall ranges
are not symmetric, so it has no ``reflect``.
"""

from __future__ import annotations

import os
from typing import Any, ClassVar, Hashable, Sequence

import mujoco
import numpy as np
from gymnasium import spaces

from pear.envs.assets import robotics_assets
from pear.envs.base import PearGoalEnv
from pear.errors import UsageError

#: v0's grid; CELL is the block side of both versions and v0's pitch
W = H = 11
CELL = 0.046
BLOCK_HEIGHT = 0.04
TABLE_TOP = 0.4
#: v0's grid centre on the table, placed so the arm reaches every inner cell at table height
GRID_CENTER = (1.27, 0.75)
#: v1, the authors' maze: 10 x 11 cells, block centres 1.08 + 0.049 i, 0.50 + 0.05 j, on their 0.245 x 0.281
#: half-size table centred at (1.3, 0.75), whose tray walls' inner faces bound the workspace
AUTHORS_SHAPE = (10, 11)
AUTHORS_PITCH = (0.049, 0.050)
AUTHORS_FIRST_CENTRE = (1.08, 0.50)
AUTHORS_TABLE = ((1.3, 0.75), (0.245, 0.281))
AUTHORS_TRAY = (1.052, 0.472, 1.548, 1.030)
TRAY_WALL = 0.004
AUTHORS_WALL_COLS = (3, 7)
AUTHORS_WALL_ROWS = (4, 7)
#: the last column (row) a gate of the horizontal (vertical) wall may take
AUTHORS_LAST_GATE = 8
#: v1's start cell is where the authors' setup leaves the gripper (their ``_env_setup`` target 1.13, 0.75 is 1 mm
#: from its centre; the cell (1, 3) their generator keeps free is never used); their goal cell
AUTHORS_START, AUTHORS_GOAL = (1, 5), (9, 9)
#: height of the gripper point (grip site) above the table during v0's episodes: fingertips about 6 mm above it
GRIP_HEIGHT = 0.025
#: v1: the authors pin the gripper frame at 0.45 m during episodes (grip point 0.43, fingertips 11.5 mm above the
#: table, 28.5 mm below the blocks' tops) and leave it at 0.58 m (grip point 0.56) after their setup, above the walls
AUTHORS_GRIP_HEIGHT = 0.03
AUTHORS_START_HEIGHT = 0.16
#: mocap orientation of the Fetch envs: gripper pointing down
DOWN_QUAT = (0.7071067811865476, 0.0, 0.7071067811865476, 0.0)
#: physics steps that bring the arm from its home pose to rest over a start cell
SETTLE_STEPS = 600
GOAL_MODES = ("random", "fixed")
OBS_MODES = ("grid", "gates", "ego")
#: v0's obs_mode="ego": the window reaches EGO cells each way (inner cells 1..W-2 are at most W-3 apart)
EGO = W - 3
EGO_SIDE = 2 * EGO + 1

# configuration vector layout
_CFG_FIELDS = ("wall_col", "wall_row", "gate_left_i", "gate_right_i", "gate_low_j", "gate_high_j",
               "start_i", "start_j", "goal_i", "goal_j")


def _scene_xml(table_centre: tuple[float, float], table_half: tuple[float, float]) -> str:
    assets = str(robotics_assets())
    fetch = os.path.join(assets, "fetch")
    (cx, cy), (hx, hy) = table_centre, table_half
    return f"""<mujoco model="pear_maze">
  <compiler angle="radian" meshdir="{assets}/stls/fetch" texturedir="{assets}/textures"/>
  <option timestep="0.002"><flag warmstart="enable"/></option>
  <include file="{fetch}/shared.xml"/>
  <visual><global offwidth="1024" offheight="1024"/></visual>
  <worldbody>
    <geom name="floor0" pos="0.8 0.75 0" size="0.85 0.7 1" type="plane" condim="3" material="floor_mat"/>
    <include file="{fetch}/robot.xml"/>
    <geom name="table0" pos="{cx} {cy} {TABLE_TOP / 2}" size="{hx} {hy} {TABLE_TOP / 2}" type="box"
          material="table_mat"/>
    <light directional="true" ambient="0.2 0.2 0.2" diffuse="0.8 0.8 0.8" specular="0.3 0.3 0.3"
           castshadow="false" pos="0 0 4" dir="0 0 -1" name="light0"/>
  </worldbody>
</mujoco>"""


#: joints removed from the Fetch model: the base is fixed, torso and head are irrelevant, fingers closed
_LOCKED_JOINTS = ("robot0:slide0", "robot0:slide1", "robot0:slide2", "robot0:torso_lift_joint",
                  "robot0:head_pan_joint", "robot0:head_tilt_joint",
                  "robot0:r_gripper_finger_joint", "robot0:l_gripper_finger_joint")


#: the only robot geoms that collide
_FINGERS = ("robot0:r_gripper_finger_link", "robot0:l_gripper_finger_link")


class FourRoomMaze(PearGoalEnv):
    """Four-room maze navigation with the Fetch gripper fixed at table height; a version sets the geometry
    (the class attributes below) and draws the walls (:meth:`_sample_walls`)."""

    name = "maze"
    delta = 0.05
    c = 15
    horizon = 225
    n_substeps = 20
    task = "Move the closed gripper through the gates of the four-room maze to the red goal."

    #: cells along x and y
    grid_shape: ClassVar[tuple[int, int]]
    #: the side of a block
    cell_size: ClassVar[float] = CELL
    #: distance between neighbouring block centres along x and y
    pitch: ClassVar[tuple[float, float]]
    #: world xy of the lower-left corner of cell (0, 0) (half a pitch before its block's centre)
    grid_origin: ClassVar[tuple[float, float]]
    #: whether the outer ring of cells is wall (else the tray walls bound the table)
    border: ClassVar[bool]
    #: table centre and half-size (xy)
    table: ClassVar[tuple[tuple[float, float], tuple[float, float]]]
    #: inner faces (xmin, ymin, xmax, ymax) of low walls around the table; None: no tray
    tray: ClassVar[tuple[float, float, float, float] | None] = None
    #: goal_mode="fixed": start and goal cells
    fixed_cells: ClassVar[tuple[tuple[int, int], tuple[int, int]]]
    #: obs_mode="ego": the window reaches this many cells each way (every free cell sees every other)
    ego_reach: ClassVar[int]
    #: grip point's height above the table, pinned during episodes
    grip_height: ClassVar[float] = GRIP_HEIGHT
    #: grip point's height above the table where the arm waits over the start cell at reset; None: grip_height.
    #: Above the walls, the first step lowers the gripper onto the table, or onto the block under it.
    start_height: ClassVar[float | None] = None
    #: metres of mocap displacement per unit of a[:2]
    action_scale: ClassVar[float] = 0.05

    def __init__(self, goal_mode: str = "random", render_mode: str | None = None,
                 width: int = 480, height: int = 480, obs_mode: str = "grid") -> None:
        if goal_mode not in GOAL_MODES:
            raise UsageError(f"goal_mode must be one of {GOAL_MODES}, got {goal_mode!r}")
        if obs_mode not in OBS_MODES:
            raise UsageError(f"obs_mode must be one of {OBS_MODES}, got {obs_mode!r}")
        self.goal_mode, self.obs_mode = goal_mode, obs_mode
        self.action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        super().__init__(render_mode=render_mode, width=width, height=height)

    # ------------------------------------------------------------------ model
    def _build_model(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        gw, gh = self.grid_shape
        spec = mujoco.MjSpec.from_string(_scene_xml(*self.table))
        for name in _LOCKED_JOINTS:
            spec.delete(spec.joint(name))
        # Only the fingers meet the walls. With the base, torso and head joints gone those links are welded to
        # the world, and MuJoCo's parent filter never applies to the world: the moving arm's meshes would be
        # tested against theirs (and the table's) every substep, never touching, for half of mj_step's time.
        for body in spec.bodies:
            if body.name.startswith("robot0:") and body.name not in _FINGERS:
                for geom in body.geoms:
                    geom.contype = geom.conaffinity = 0
        # the positions the Fetch envs give these joints at reset, now fixed
        spec.body("robot0:base_link").pos = [0.2869 + 0.405, 0.2641 + 0.48, 0.0]
        spec.body("robot0:torso_lift_link").pos = [-0.0869, 0.0, 0.3774 + 0.0386]
        for k, (x0, y0, x1, y1) in enumerate(self._tray_boxes()):
            spec.worldbody.add_geom(
                name=f"tray_{k}", type=mujoco.mjtGeom.mjGEOM_BOX,
                pos=[(x0 + x1) / 2, (y0 + y1) / 2, TABLE_TOP + BLOCK_HEIGHT / 2],
                size=[(x1 - x0) / 2, (y1 - y0) / 2, BLOCK_HEIGHT / 2], rgba=[0.6, 0.6, 0.6, 1.0])
        for i in range(gw):
            for j in range(gh):
                x, y = self.cell_center(i, j, 0.0)[:2]
                spec.worldbody.add_geom(
                    name=f"block_{i}_{j}", type=mujoco.mjtGeom.mjGEOM_BOX,
                    pos=[x, y, TABLE_TOP + BLOCK_HEIGHT / 2],
                    size=[CELL / 2, CELL / 2, BLOCK_HEIGHT / 2], rgba=[0.45, 0.3, 0.2, 1.0],
                )  # compiled colliding (see the module docstring), switched off below
        model = spec.compile()
        data = mujoco.MjData(model)
        model.eq_data[0, 3:10] = [0, 0, 0, 1, 0, 0, 0]  # weld: gripper frame = mocap frame (as the Fetch envs)
        self._grip_id = model.site("robot0:grip").id
        self._mocap_id = int(model.body("robot0:mocap").mocapid[0])
        self._block_ids = np.array([model.geom(f"block_{i}_{j}").id for i in range(gw) for j in range(gh)])
        self._block_rgba = model.geom_rgba[self._block_ids].copy()
        # the arm reaches over the table from one side: draw it translucent so the camera sees the maze
        gripper = [model.body(b).id for b in ("robot0:gripper_link", "robot0:r_gripper_finger_link",
                                                "robot0:l_gripper_finger_link")]
        arm = np.array([model.body(b).name.startswith("robot0:") and b not in gripper for b in model.geom_bodyid])
        model.geom_rgba[arm, 3] = 0.3
        model.geom_rgba[model.geom_bodyid == model.body("robot0:mocap").id, 3] = 0.0  # hide the mocap's axis lines
        # grip site below the gripper frame when pointing down: mocap height that puts it at grip_height
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, np.array(DOWN_QUAT))
        site_offset = rot.reshape(3, 3) @ model.site_pos[self._grip_id]
        self.goal_height = TABLE_TOP + self.grip_height
        self._mocap_z = self.goal_height - site_offset[2]
        self._start_mocap_z = (self._mocap_z if self.start_height is None
                               else TABLE_TOP + self.start_height - site_offset[2])
        self._grid = np.zeros((gw, gh), dtype=bool)
        ego = 2 * self.ego_reach + 1
        self._obs_buf = np.zeros(3 + {"grid": gw * gh, "gates": 8, "ego": ego ** 2}[self.obs_mode])
        # obs_mode="ego": the grid inside a wall margin
        self._padded = np.ones((gw + 2 * self.ego_reach, gh + 2 * self.ego_reach))
        self._set_blocks(self._grid, model)
        self._start_cache: dict[tuple[int, int], np.ndarray] = {}
        self._home_qpos = self._settle(model, data, np.zeros(model.nq), self.cell_center(gw // 2, gh // 2),
                                       self._mocap_z, 3 * SETTLE_STEPS)
        self._half_extents = self._finger_half_extents(model, data)
        return model, data

    def _settle(self, model: mujoco.MjModel, data: mujoco.MjData, qpos: np.ndarray, target: np.ndarray,
                mocap_z: float, steps: int) -> np.ndarray:
        """Arm joint positions at rest with the gripper frame at ``mocap_z`` over ``target`` (walls off; a pure
        function of its inputs)."""
        mujoco.mj_resetData(model, data)
        data.qpos[:] = qpos
        data.mocap_pos[self._mocap_id] = [target[0], target[1], mocap_z]
        data.mocap_quat[self._mocap_id] = DOWN_QUAT
        mujoco.mj_step(model, data, nstep=steps)
        return data.qpos.copy()

    def _finger_half_extents(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        """xy half-extents of the closed fingers around the grip point (the part that meets the walls)."""
        mujoco.mj_forward(model, data)
        grip = data.site_xpos[self._grip_id]
        ext = np.zeros(2)
        for name in _FINGERS:
            g = model.geom(name).id
            half = np.abs(data.geom_xmat[g].reshape(3, 3)) @ model.geom_size[g]
            ext = np.maximum(ext, np.abs(data.geom_xpos[g][:2] - grip[:2]) + half[:2])
        return ext

    @classmethod
    def _tray_boxes(cls) -> list[tuple[float, float, float, float]]:
        """[xmin, ymin, xmax, ymax] of the four tray walls, outside their inner faces (none without a tray)."""
        if cls.tray is None:
            return []
        x0, y0, x1, y1 = cls.tray
        t = TRAY_WALL
        return [(x0 - t, y0 - t, x1 + t, y0), (x0 - t, y1, x1 + t, y1 + t),
                (x0 - t, y0, x0, y1), (x1, y0, x1 + t, y1)]

    # ------------------------------------------------------------ configuration
    def _pool_variant(self) -> Hashable:
        return self.goal_mode

    def _sample_walls(self, rng: np.random.Generator) -> list[int]:
        """[W_P, H_P, gate_left_i, gate_right_i, gate_low_j, gate_high_j] of one layout."""
        raise NotImplementedError

    def _sample_config(self, rng: np.random.Generator) -> np.ndarray:
        walls = self._sample_walls(rng)
        if self.goal_mode == "fixed":
            start, goal = self.fixed_cells
        else:
            rooms = self._rooms(walls[0], walls[1])
            r_start = int(rng.integers(4))
            r_goal = (r_start + 1 + int(rng.integers(3))) % 4
            start, goal = (self._random_cell(rng, rooms[r]) for r in (r_start, r_goal))
        return np.array([*walls, *start, *goal], dtype=np.float64)

    def _layout(self, config: np.ndarray) -> np.ndarray:
        return config[:6]  # wall column, wall row, four gates

    @classmethod
    def _rooms(cls, wc: int, wr: int) -> list[tuple[int, int, int, int]]:
        """Inclusive cell ranges (i0, i1, j0, j1) of the four rooms."""
        gw, gh = cls.grid_shape
        edge = int(cls.border)
        xs = [(edge, wc - 1), (wc + 1, gw - 1 - edge)]
        ys = [(edge, wr - 1), (wr + 1, gh - 1 - edge)]
        return [(x[0], x[1], y[0], y[1]) for y in ys for x in xs]

    @staticmethod
    def _random_cell(rng: np.random.Generator, room: tuple[int, int, int, int]) -> tuple[int, int]:
        return int(rng.integers(room[0], room[1] + 1)), int(rng.integers(room[2], room[3] + 1))

    @classmethod
    def layout_grid(cls, config: np.ndarray) -> np.ndarray:
        """(W, H) bool wall grid of a configuration vector."""
        wc, wr, gl, gr, gd, gu = (int(v) for v in np.rint(config[:6]))
        grid = np.zeros(cls.grid_shape, dtype=bool)
        if cls.border:
            grid[[0, -1], :] = grid[:, [0, -1]] = True
        grid[wc, :] = grid[:, wr] = True
        grid[gl, wr] = grid[gr, wr] = grid[wc, gd] = grid[wc, gu] = False
        return grid

    def _apply_config(self, config: np.ndarray) -> np.ndarray:
        cfg = np.rint(config).astype(int)
        start, goal = (int(cfg[6]), int(cfg[7])), (int(cfg[8]), int(cfg[9]))
        qpos = self._start_cache.get(start)
        if qpos is None:
            self._set_blocks(np.zeros(self.grid_shape, dtype=bool), self.model)
            qpos = self._settle(self.model, self.data, self._home_qpos, self.cell_center(*start),
                                self._start_mocap_z, SETTLE_STEPS)
            self._start_cache[start] = qpos
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = qpos
        self.data.mocap_pos[self._mocap_id] = [*self.cell_center(*start)[:2], self._mocap_z]
        self.data.mocap_quat[self._mocap_id] = DOWN_QUAT
        self._set_blocks(self.layout_grid(cfg), self.model)
        if self.obs_mode == "grid":
            self._obs_buf[3:] = self._grid.ravel()
        elif self.obs_mode == "ego":
            r, (gw, gh) = self.ego_reach, self.grid_shape
            self._padded[r:r + gw, r:r + gh] = self._grid
        else:
            wc, wr, gl, gr, gd, gu = cfg[:6]
            self._obs_buf[3:] = np.concatenate([self.cell_center(i, j)[:2] for i, j in
                                                ((gl, wr), (gr, wr), (wc, gd), (wc, gu))])
        return self.cell_center(*goal)

    def _set_blocks(self, grid: np.ndarray, model: mujoco.MjModel) -> None:
        """Switch each block on (colliding, opaque) or off (no collision, invisible) as the grid says."""
        on = grid.ravel()
        model.geom_contype[self._block_ids] = on
        model.geom_conaffinity[self._block_ids] = on
        model.geom_rgba[self._block_ids, 3] = self._block_rgba[:, 3] * on
        self._grid = grid.copy()

    # ---------------------------------------------------------------- step hooks
    def _set_action(self, action: np.ndarray) -> None:
        grip = self.data.site_xpos[self._grip_id]
        mocap = self.data.mocap_pos[self._mocap_id]
        mocap[0] = grip[0] + self.action_scale * action[0]
        mocap[1] = grip[1] + self.action_scale * action[1]
        mocap[2] = self._mocap_z

    def _simulate(self) -> None:
        mujoco.mj_step(self.model, self.data, nstep=self.n_substeps)
        mujoco.mj_kinematics(self.model, self.data)  # observe the state reached, not the one before the last substep

    def _observation(self) -> np.ndarray:
        self._obs_buf[:3] = self.data.site_xpos[self._grip_id]
        if self.obs_mode == "ego":
            side = 2 * self.ego_reach + 1
            i, j = np.clip(self.cell_of(self._obs_buf[:2]), 0, np.array(self.grid_shape) - 1)
            self._obs_buf[3:] = self._padded[i:i + side, j:j + side].ravel()
        return self._obs_buf

    def _achieved_goal(self) -> np.ndarray:
        return self.data.site_xpos[self._grip_id]

    # ------------------------------------------------------- privileged facts
    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) xy of the free workspace: the grid inside the border ring, or inside the tray."""
        if self.tray is not None:
            return np.array(self.tray[:2]), np.array(self.tray[2:])
        (x0, y0), (px, py), (gw, gh) = self.grid_origin, self.pitch, self.grid_shape
        return np.array([x0 + px, y0 + py]), np.array([x0 + (gw - 1) * px, y0 + (gh - 1) * py])

    @property
    def gripper_half_extents(self) -> np.ndarray:
        """xy half-size of the gripper footprint around the grip point (axis-aligned, orientation fixed)."""
        return self._half_extents.copy()

    @property
    def config_vector(self) -> np.ndarray:
        """The current configuration: wall column/row, four gates, start cell, goal cell (see ``layout``)."""
        return self._config.copy()

    def layout(self) -> dict[str, Any]:
        """The current configuration by name (cells as (i, j) = (column, row))."""
        v = [int(x) for x in np.rint(self._config)]
        f = dict(zip(_CFG_FIELDS, v))
        return {
            "wall_col": f["wall_col"], "wall_row": f["wall_row"],
            "gates": [(f["gate_left_i"], f["wall_row"]), (f["gate_right_i"], f["wall_row"]),
                      (f["wall_col"], f["gate_low_j"]), (f["wall_col"], f["gate_high_j"])],
            "start": (f["start_i"], f["start_j"]), "goal": (f["goal_i"], f["goal_j"]),
        }

    def wall_grid(self) -> np.ndarray:
        """(W, H) bool: True where a wall block stands (index [column i, row j])."""
        return self._grid.copy()

    def cell_center(self, i: int, j: int, height: float | None = None) -> np.ndarray:
        """World xyz of the centre of cell (i, j) at gripper height (or at ``height``)."""
        (x0, y0), (px, py) = self.grid_origin, self.pitch
        return np.array([x0 + (i + 0.5) * px, y0 + (j + 0.5) * py, self.goal_height if height is None else height])

    def cell_of(self, xy: np.ndarray) -> tuple[int, int]:
        """Grid cell (i, j) containing world point xy."""
        (x0, y0), (px, py) = self.grid_origin, self.pitch
        return int((xy[0] - x0) // px), int((xy[1] - y0) // py)

    def wall_boxes(self) -> np.ndarray:
        """(M, 4) axis-aligned boxes [xmin, ymin, xmax, ymax] of the wall blocks in use and the tray walls."""
        i, j = np.nonzero(self._grid)
        (x0, y0), (px, py) = self.grid_origin, self.pitch
        gap_x, gap_y = (px - CELL) / 2, (py - CELL) / 2  # a block is narrower than its pitch (v1)
        blocks = np.stack([x0 + i * px + gap_x, y0 + j * py + gap_y,
                           x0 + (i + 1) * px - gap_x, y0 + (j + 1) * py - gap_y], axis=1)
        return np.concatenate([blocks, np.array(self._tray_boxes()).reshape(-1, 4)])

    def is_free(self, xy: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Whether the gripper footprint (grown by ``margin``) centred at xy touches no wall (vectorised)."""
        xy = np.asarray(xy, dtype=np.float64)
        boxes = self.wall_boxes()
        grow = self._half_extents + margin
        lo, hi = boxes[:, :2] - grow, boxes[:, 2:] + grow
        p = xy[..., None, :]
        inside = np.all((p > lo) & (p < hi), axis=-1)
        return ~np.any(inside, axis=-1)

    def gripper_pos(self) -> np.ndarray:
        """World xyz of the grip point (the achieved goal)."""
        return self.data.site_xpos[self._grip_id].copy()

    # --------------------------------------------------------------- rendering
    def _camera(self) -> dict[str, Any]:
        """Nearly straight down, x to the right and y up (the layout as ``wall_grid().T[::-1]`` prints)."""
        (cx, cy), _ = self.table
        return {"lookat": np.array([cx, cy, TABLE_TOP]), "distance": 0.95, "azimuth": 90.0, "elevation": -80.0}


class MazeEnv(FourRoomMaze):
    """The paper's appendix maze (``pear/Maze-v0``): 11 x 11 cells inside a border ring, random start and goal
    rooms by default; its layouts are closed under the grid's mirrors and transposes (:meth:`reflect`)."""

    grid_shape = (W, H)
    pitch = (CELL, CELL)
    grid_origin = (GRID_CENTER[0] - W * CELL / 2, GRID_CENTER[1] - H * CELL / 2)
    border = True
    table = (GRID_CENTER, (W * CELL / 2 + 0.03, H * CELL / 2 + 0.03))
    fixed_cells = ((1, 1), (W - 2, H - 2))
    ego_reach = EGO

    def __init__(self, goal_mode: str = "random", render_mode: str | None = None,
                 width: int = 480, height: int = 480, obs_mode: str = "grid") -> None:
        """``goal_mode``: random or fixed start/goal cells; ``obs_mode``: grid (124-d), gates (11-d) or ego
        (292-d)."""
        super().__init__(goal_mode=goal_mode, render_mode=render_mode, width=width, height=height,
                         obs_mode=obs_mode)

    def _sample_walls(self, rng: np.random.Generator) -> list[int]:
        wc = int(rng.integers(2, W - 2))  # [2, W-3]
        wr = int(rng.integers(2, H - 2))
        return [wc, wr, int(rng.integers(1, wc)), int(rng.integers(wc + 1, W - 1)),
                int(rng.integers(1, wr)), int(rng.integers(wr + 1, H - 1))]

    def reflect(self, obs: np.ndarray, goals: Sequence[np.ndarray], action: np.ndarray | None,
                flip: np.ndarray) -> tuple[np.ndarray, list[np.ndarray], np.ndarray | None]:
        """Rows (N, ...) mapped by a symmetry of the square grid: ``flip`` (N,) bit 2 first transposes
        (swaps x and y about the centre: the vertical wall becomes the horizontal one), then bit 0 mirrors
        x and bit 1 mirrors y. The image of a layout is one the generator could draw (wall and gate ranges
        are the same along both axes and symmetric) and the image of a motion is the same motion, so
        training rows can be mapped to see four (mirrors, ``augment=reflect``) or eight (with transposes,
        ``augment=dihedral``) times as many layouts. Observation, goal-space points (xyz: goals,
        subgoals) and action (a[:2] planar) are mapped together. The fingers' footprint is mirror-
        symmetric, so no mirrored transition changes its outcome; transposed ones are exact up to the
        footprint's 1.4 mm difference between its x and y half-widths (13.5 vs 14.9 mm), which can decide
        whether a move along a gate catches its edge (then the two end up to ~1.4 cm apart)."""
        obs = np.array(obs, dtype=np.float64)
        goals = [np.array(g, dtype=np.float64) for g in goals]
        fx, fy, ft = (flip & 1).astype(bool), (flip & 2).astype(bool), (flip & 4).astype(bool)
        centre = np.array(GRID_CENTER)

        def map_xy(xy: np.ndarray) -> None:  # points (N, 2) in place: their offsets from the centre as vectors
            xy -= centre
            self.map_vectors(xy, flip)
            xy += centre

        map_xy(obs[:, :2])
        for g in goals:
            map_xy(g[:, :2])
        if self.obs_mode in ("grid", "ego"):  # the ego window is centred on the gripper's (mapped) cell
            n = W if self.obs_mode == "grid" else EGO_SIDE
            grid = obs[:, 3:].reshape(-1, n, n)
            grid[ft] = grid[ft].transpose(0, 2, 1)
            grid[fx] = grid[fx, ::-1, :]
            grid[fy] = grid[fy, :, ::-1]
            obs[:, 3:] = grid.reshape(len(obs), -1)
        else:  # gates: left/right gate of the horizontal wall, lower/upper gate of the vertical wall
            gates = obs[:, 3:].reshape(-1, 4, 2)
            gates[ft] = gates[ft][:, [2, 3, 0, 1]]  # a transpose swaps the walls, left/right -> lower/upper
            for k in range(4):
                map_xy(gates[:, k])
            gates[fx, :2] = gates[fx, 1::-1]
            gates[fy, 2:] = gates[fy, :1:-1]
            obs[:, 3:] = gates.reshape(len(obs), -1)
        if action is not None:
            action = np.array(action)
            self.map_vectors(action[:, :2], flip)
        return obs, goals, action

    @staticmethod
    def map_vectors(v: np.ndarray, flip: np.ndarray) -> None:
        """Planar vectors (N, 2) (displacements, actions) mapped in place as ``reflect`` maps points."""
        ft = (flip & 4).astype(bool)
        v[ft] = v[ft][:, ::-1]
        v[(flip & 1).astype(bool), 0] *= -1
        v[(flip & 2).astype(bool), 1] *= -1

    def mapped_config(self, config: np.ndarray, flip: int) -> np.ndarray:
        """The configuration (walls, gates, start, goal) whose scene is ``reflect``'s image of ``config``'s
        under ``flip`` (bit 2 transposes first, then bit 0 mirrors x, bit 1 mirrors y)."""
        wc, wr, gl, gr, gd, gu, si, sj, gi, gj = (int(v) for v in np.rint(config))
        if flip & 4:  # the walls swap, and each cell (i, j) becomes (j, i)
            wc, wr, gl, gr, gd, gu, si, sj, gi, gj = wr, wc, gd, gu, gl, gr, sj, si, gj, gi
        if flip & 1:
            wc, gl, gr, si, gi = W - 1 - wc, W - 1 - gr, W - 1 - gl, W - 1 - si, W - 1 - gi
        if flip & 2:
            wr, gd, gu, sj, gj = H - 1 - wr, H - 1 - gu, H - 1 - gd, H - 1 - sj, H - 1 - gj
        return np.array([wc, wr, gl, gr, gd, gu, si, sj, gi, gj], dtype=np.float64)


class AuthorsMazeEnv(FourRoomMaze):
    """The maze the authors' code ran (``pear/Maze-v1``): 10 x 11 blocks on their 4.9 x 5.0 cm pitch filling
    the table inside its tray walls, their wall and gate ranges, their gripper heights, start (1, 5) and goal
    (9, 9) fixed. The start is where their setup leaves the gripper, above the walls: in the layouts whose
    horizontal wall fills row 5 with no gate in column 1 (17% of the pool), the first step lowers it onto that
    wall's block, where it rests, slides along the wall's top and drops off into whichever room (or gate) it
    is moved over, as in their simulation."""

    task = "Move the closed gripper through the gates of the authors' four-room maze to the red goal."
    grid_shape = AUTHORS_SHAPE
    pitch = AUTHORS_PITCH
    grid_origin = (AUTHORS_FIRST_CENTRE[0] - AUTHORS_PITCH[0] / 2, AUTHORS_FIRST_CENTRE[1] - AUTHORS_PITCH[1] / 2)
    border = False
    table = AUTHORS_TABLE
    tray = AUTHORS_TRAY
    fixed_cells = (AUTHORS_START, AUTHORS_GOAL)
    ego_reach = max(AUTHORS_SHAPE) - 1
    grip_height = AUTHORS_GRIP_HEIGHT
    start_height = AUTHORS_START_HEIGHT

    def __init__(self, goal_mode: str = "fixed", render_mode: str | None = None,
                 width: int = 480, height: int = 480, obs_mode: str = "grid") -> None:
        """``goal_mode``: fixed (the authors' start and goal cells) or random cells in two rooms;
        ``obs_mode``: grid (113-d), gates (11-d) or ego (444-d)."""
        super().__init__(goal_mode=goal_mode, render_mode=render_mode, width=width, height=height,
                         obs_mode=obs_mode)

    def _sample_walls(self, rng: np.random.Generator) -> list[int]:
        wc = int(rng.integers(AUTHORS_WALL_COLS[0], AUTHORS_WALL_COLS[1] + 1))
        wr = int(rng.integers(AUTHORS_WALL_ROWS[0], AUTHORS_WALL_ROWS[1] + 1))
        return [wc, wr, int(rng.integers(1, wc)), int(rng.integers(wc + 1, AUTHORS_LAST_GATE + 1)),
                int(rng.integers(1, wr)), int(rng.integers(wr + 1, AUTHORS_LAST_GATE + 1))]
