"""Fetch-arm manipulation tasks of the paper: pick (block to a goal in the air), bin (block into an open
bin) and hollow (a square frame lowered over a fixed peg).

The scenes are composed at run time from the Fetch robot, table and meshes that ship inside
gymnasium-robotics (``envs/assets/fetch/pick_and_place.xml``; nothing is copied into this repository):
the table is shrunk to the authors' 0.245 x 0.281 half-size, low tray walls keep objects on it, and each
task adds its own object and fixtures with ``mujoco.MjSpec``. A pushed object stops at the tray walls;
an object flung, carried or pressed over or through them is stopped by invisible guard slabs (0.5 m
high, 0.3 m thick, just outside the tray; geom group 3, so not drawn by default) that collide with task
objects only, never with the robot.

Control is Fetch's: every env step the mocap body that drives the gripper is put at
``gripper_link position + 0.05 * a[:3]`` (orientation fixed, gripper pointing down), each finger's
position target is ``finger position + a[3]`` (so -1 closes, +1 opens), then 20 physics substeps of
0.002 s run. The arm starts in Fetch's reset pose.

Observation (``obs_mode="paper"``, 20-d, the paper's [p, o, q, e]):

====== ===== ================================================================================
index  size  meaning
====== ===== ================================================================================
0:3    3     p: gripper (grip site) position, world frame, metres
3:6    3     o: object reference point (block centre; plate top centre for hollow)
6:9    3     q: o - p
9:12   3     gripper linear velocity
12:15  3     object linear velocity (at the reference point)
15:18  3     object angular velocity
18     1     finger opening: sum of both finger joint positions (0 closed, 0.1 fully open)
19     1     rate of the finger opening
====== ===== ================================================================================

Velocities are world-frame and, as in Fetch, multiplied by the env step (0.04 s): they are
displacements per env step. ``obs_mode="authors"`` gives the authors' 9-d [p, o, q].
The achieved goal is o. Success: ``||o - goal|| <= delta`` (0.05 by default, the authors' code used 0.1).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import mujoco
import numpy as np

from pear.envs.assets import robotics_assets
from pear.envs.base import PearGoalEnv
from pear.errors import UsageError

#: world height of the table top
TABLE_Z = 0.4
#: centre and half-size of the (shrunk) table top, as the authors shrank it
TABLE_CENTER = (1.3, 0.75)
TABLE_HALF = (0.245, 0.281)
#: height and half-thickness of the tray walls along the table edges
TRAY_HEIGHT = 0.03
TRAY_HALF_THICKNESS = 0.005
#: height of the invisible, object-only guard walls above the tray walls
GUARD_HEIGHT = 0.5
GUARD_THICKNESS = 0.3
#: collision bits: robot and scene use MuJoCo's default bit 1; guard walls use bit 2; objects both
OBJECT_CONTYPE = 3
GUARD_CONTYPE = 2
#: objects are placed uniformly in TABLE_CENTER +- WORK_HALF (clear of the tray walls by a gripper width)
WORK_HALF = (0.15, 0.18)
#: Fetch's gripper orientation (pointing down), (w, x, y, z)
GRIPPER_QUAT = np.array([1.0, 0.0, 1.0, 0.0]) / np.sqrt(2.0)
#: finger position-actuator range (the joints themselves stop at 0.05 each)
FINGER_CTRL_RANGE = (0.0, 0.2)
#: metres of mocap displacement per unit action, as Fetch
ACTION_SCALE = 0.05

BLOCK_HALF = 0.025
#: pick: the goal is this far above the resting block centre, at a random table position
PICK_GOAL_LIFT = 0.1

#: bin: outer half-size in x/y, height (floor included), wall and floor half-thickness, fixed centre
BIN_HALF = 0.05
BIN_HEIGHT = 0.05
BIN_WALL_HALF = 0.004
BIN_FLOOR_HALF = 0.0025
BIN_XY = (1.42, 0.86)

#: hollow: plate outer half-size, hole half-size, half-thickness; fixed peg (2 x 2 x 8 cm) position
PLATE_HALF = 0.05
PLATE_HOLE_HALF = 0.03
PLATE_HALF_THICKNESS = 0.01
PEG_HALF = (0.01, 0.01, 0.04)
PEG_XY = (1.36, 0.80)

#: a fixture (bin, peg) keeps this clearance from a sampled object's centre (gripper fingers included)
FIXTURE_CLEARANCE = (0.09, 0.14)

OBS_MODES = ("paper", "authors")


def fetch_asset_dir() -> Path:
    """Folder of the Fetch MJCF files inside the installed gymnasium-robotics."""
    return robotics_assets() / "fetch"


def load_fetch_spec(tray: bool = True) -> mujoco.MjSpec:
    """Fetch robot, floor and the shrunk table from gymnasium-robotics' pick-and-place scene.

    Its block and target site are removed (tasks add their own objects); with ``tray``, low walls
    along the table edges and object-only guard slabs around the tray keep objects on the table
    (objects must use ``contype = conaffinity = OBJECT_CONTYPE`` to feel the guards).
    """
    spec = mujoco.MjSpec.from_file(str(fetch_asset_dir() / "pick_and_place.xml"))
    spec.delete(spec.body("object0"))
    spec.delete(spec.site("target0"))
    for geom in spec.body("robot0:mocap").geoms:  # the mocap's guide lines would clutter renders
        geom.rgba = [0, 0, 0, 0]
    table = spec.body("table0")
    table.first_geom().size = [TABLE_HALF[0], TABLE_HALF[1], TABLE_Z / 2]
    if tray:
        hx, hy, t, h = TABLE_HALF[0], TABLE_HALF[1], TRAY_HALF_THICKNESS, TRAY_HEIGHT / 2
        z = TABLE_Z / 2 + h  # table body frame sits at half the table height
        for side, pos, size in (
            ("x-", (-hx + t, 0), (t, hy)),
            ("x+", (hx - t, 0), (t, hy)),
            ("y-", (0, -hy + t), (hx - 2 * t, t)),
            ("y+", (0, hy - t), (hx - 2 * t, t)),
        ):
            table.add_geom(name=f"tray_{side}", type=mujoco.mjtGeom.mjGEOM_BOX, pos=[*pos, z], size=[*size, h],
                           rgba=[0.75, 0.75, 0.78, 1])
        # Guards: thick slabs whose inner faces are the tray walls' inner faces. Thick, because the arm
        # can press an object into a wall with more force than a soft contact resists, and a thin wall
        # would let a deep object pass through.
        g, w = GUARD_HEIGHT / 2, GUARD_THICKNESS / 2
        zg = TABLE_Z / 2 + g
        ix, iy = hx - 2 * t, hy - 2 * t  # inner faces
        for side, pos, size in (
            ("x-", (-ix - w, 0), (w, hy + 2 * w)),
            ("x+", (ix + w, 0), (w, hy + 2 * w)),
            ("y-", (0, -iy - w), (ix, w)),
            ("y+", (0, iy + w), (ix, w)),
        ):
            table.add_geom(name=f"guard_{side}", type=mujoco.mjtGeom.mjGEOM_BOX, pos=[*pos, zg], size=[*size, g],
                           contype=GUARD_CONTYPE, conaffinity=GUARD_CONTYPE, group=3, rgba=[0.6, 0.8, 1.0, 0.15])
    return spec


def fetch_initial_pose(model: mujoco.MjModel, data: mujoco.MjData, n_substeps: int = 20) -> None:
    """Put the arm in Fetch's reset pose (base placement, gripper 0.2 above the table, pointing down).

    Same recipe as gymnasium-robotics: weld the mocap to the gripper with an identity relative pose,
    place the mocap and let the arm follow for 10 env steps.
    """
    for name, value in (("robot0:slide0", 0.405), ("robot0:slide1", 0.48), ("robot0:slide2", 0.0)):
        data.qpos[model.jnt_qposadr[model.joint(name).id]] = value
    for i in range(model.neq):
        if model.eq_type[i] == mujoco.mjtEq.mjEQ_WELD:
            model.eq_data[i, :10] = [0, 0, 0, 0, 0, 0, 1, 0, 0, 0]
    mujoco.mj_forward(model, data)
    grip = data.site("robot0:grip").xpos
    data.mocap_pos[0] = grip + np.array([-0.498, 0.005, -0.431 + 0.2])
    data.mocap_quat[0] = GRIPPER_QUAT
    for _ in range(10):
        mujoco.mj_step(model, data, nstep=n_substeps)


class FetchTaskEnv(PearGoalEnv):
    """Shared Fetch machinery: scene composition, Fetch control, the [p, o, q, e] observation."""

    #: metres of mocap displacement per unit of a[:3]
    action_scale: ClassVar[float] = ACTION_SCALE

    def __init__(self, render_mode: str | None = None, width: int = 480, height: int = 480,
                 obs_mode: str = "paper", delta: float = 0.05) -> None:
        """``obs_mode``: "paper" (20-d, with velocities) or "authors" (9-d); ``delta``: success radius."""
        if obs_mode not in OBS_MODES:
            raise UsageError(f"obs_mode must be one of {OBS_MODES}, got {obs_mode!r}")
        try:
            delta = float(delta)
        except (TypeError, ValueError):
            raise UsageError(f"delta must be a positive number, got {delta!r}") from None
        if not (np.isfinite(delta) and delta > 0):
            raise UsageError(f"delta must be a positive number, got {delta!r}")
        self.obs_mode = obs_mode
        self.delta = delta
        super().__init__(render_mode=render_mode, width=width, height=height)

    # ------------------------------------------------------------ scene
    def _add_task(self, spec: mujoco.MjSpec) -> None:
        """Add the task's object (a free body with site ``object0``) and fixtures."""
        raise NotImplementedError

    def _build_model(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        spec = load_fetch_spec()
        self._add_task(spec)
        model = spec.compile()
        data = mujoco.MjData(model)
        self._grip_site = model.site("robot0:grip").id
        self._gripper_body = model.body("robot0:gripper_link").id
        self._object_site = model.site("object0").id
        self._object_body = model.body("object0").id
        obj_joint = model.body_jntadr[self._object_body]
        self._object_qadr = int(model.jnt_qposadr[obj_joint])
        self._object_dadr = int(model.jnt_dofadr[obj_joint])
        fingers = [model.joint(f"robot0:{s}_gripper_finger_joint").id for s in ("l", "r")]
        self._finger_qadr = np.array([model.jnt_qposadr[j] for j in fingers])
        self._finger_dadr = np.array([model.jnt_dofadr[j] for j in fingers])
        self._finger_act = np.array([model.actuator(f"robot0:{s}_gripper_finger_joint").id for s in ("l", "r")])
        self._dt = self.n_substeps * model.opt.timestep
        self._vel = np.zeros(6)
        # keep the object clear of the arm while it settles (only the robot's part of this state is
        # reused: _place_object overwrites the object's pose and velocity)
        data.qpos[self._object_qadr:self._object_qadr + 3] = [TABLE_CENTER[0], TABLE_CENTER[1] + 0.2, 1.0]
        fetch_initial_pose(model, data, self.n_substeps)
        self._init_qpos = data.qpos.copy()
        self._init_qvel = data.qvel.copy()
        self._init_mocap_pos = data.mocap_pos.copy()
        self._init_ctrl = data.ctrl.copy()
        return model, data

    def _place_object(self, xyz: np.ndarray) -> None:
        """Reset the robot to its initial pose and put the object upright, at rest, at ``xyz``."""
        d = self.data
        d.qpos[:] = self._init_qpos
        d.qvel[:] = self._init_qvel
        d.mocap_pos[:] = self._init_mocap_pos
        d.mocap_quat[0] = GRIPPER_QUAT
        d.ctrl[:] = self._init_ctrl
        d.qpos[self._object_qadr:self._object_qadr + 7] = [*xyz, 1.0, 0.0, 0.0, 0.0]
        d.qvel[self._object_dadr:self._object_dadr + 6] = 0.0

    # ------------------------------------------------------------ control
    def _set_action(self, action: np.ndarray) -> None:
        d = self.data
        d.mocap_pos[0] = d.xpos[self._gripper_body] + self.action_scale * action[:3]
        d.ctrl[self._finger_act] = np.clip(d.qpos[self._finger_qadr] + action[3], *FINGER_CTRL_RANGE)

    def _simulate(self) -> None:
        m, d = self.model, self.data
        mujoco.mj_step(m, d, nstep=self.n_substeps)
        # mj_step leaves positions/velocities of the state before its last integration; refresh them
        # so that an observation matches the state returned by get_state() (as after set_state()).
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)

    # ------------------------------------------------------------ observation
    def _observation(self) -> np.ndarray:
        m, d = self.model, self.data
        p = d.site_xpos[self._grip_site]
        o = d.site_xpos[self._object_site]
        if self.obs_mode == "authors":
            return np.concatenate([p, o, o - p])
        vel = self._vel
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, self._grip_site, vel, 0)
        grip_v = vel[3:] * self._dt
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, self._object_site, vel, 0)
        finger = d.qpos[self._finger_qadr].sum(), d.qvel[self._finger_dadr].sum() * self._dt
        return np.concatenate([p, o, o - p, grip_v, vel[3:] * self._dt, vel[:3] * self._dt, finger])

    def _achieved_goal(self) -> np.ndarray:
        return self.data.site_xpos[self._object_site]

    # ------------------------------------------------------------ public facts (experts, tests)
    def gripper_position(self) -> np.ndarray:
        """World position of the grip site (between the fingertips' centres)."""
        return self.data.site_xpos[self._grip_site].copy()

    def object_position(self) -> np.ndarray:
        """World position of the object's reference point (the achieved goal)."""
        return self.data.site_xpos[self._object_site].copy()

    def object_quat(self) -> np.ndarray:
        """Object orientation (w, x, y, z)."""
        return self.data.xquat[self._object_body].copy()

    def finger_opening(self) -> float:
        """Sum of both finger joint positions: 0 closed, 0.1 fully open."""
        return float(self.data.qpos[self._finger_qadr].sum())

    def gripper_workspace(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) world box the grip site may be sent to (RAPS go-to targets): over the table inside
        the tray walls with room for the open fingers, from fingertips just above the table to 0.25 m up."""
        half = np.asarray(TABLE_HALF) - 2 * TRAY_HALF_THICKNESS - 0.03
        low = np.array([TABLE_CENTER[0] - half[0], TABLE_CENTER[1] - half[1], TABLE_Z + 0.02])
        high = np.array([TABLE_CENTER[0] + half[0], TABLE_CENTER[1] + half[1], TABLE_Z + 0.25])
        return low, high

    def _sample_table_xy(self, rng: np.random.Generator, avoid: tuple[float, float] | None = None) -> np.ndarray:
        """Uniform point of the work area; with ``avoid``, outside FIXTURE_CLEARANCE of that fixture."""
        while True:
            xy = np.asarray(TABLE_CENTER) + rng.uniform(-1.0, 1.0, 2) * np.asarray(WORK_HALF)
            if avoid is None or np.any(np.abs(xy - np.asarray(avoid)) >= np.asarray(FIXTURE_CLEARANCE)):
                return xy

    # ------------------------------------------------------------ rendering
    def _camera(self) -> dict[str, Any]:
        """Oblique view from the front-right of the table: work area, fixtures, goal and gripper unoccluded."""
        return {"lookat": np.array([TABLE_CENTER[0] + 0.03, TABLE_CENTER[1], TABLE_Z + 0.02]), "distance": 1.05,
                "azimuth": 115.0, "elevation": -50.0}


def _add_block(spec: mujoco.MjSpec) -> None:
    """Fetch's 5 cm, 2 kg block with a free joint and its centre site ``object0``."""
    body = spec.worldbody.add_body(name="object0", pos=[TABLE_CENTER[0], TABLE_CENTER[1], TABLE_Z + BLOCK_HALF])
    body.add_joint(name="object0:joint", type=mujoco.mjtJoint.mjJNT_FREE, damping=0.01)
    body.add_geom(name="object0", type=mujoco.mjtGeom.mjGEOM_BOX, size=[BLOCK_HALF] * 3, condim=3, mass=2.0,
                  material="block_mat", contype=OBJECT_CONTYPE, conaffinity=OBJECT_CONTYPE)
    body.add_site(name="object0", size=[0.005] * 3, rgba=[1, 0, 0, 0])


class PickEnv(FetchTaskEnv):
    """Pick a block from a random table position and hold it at a random goal 10 cm above the table."""

    name = "pick"
    c = 7
    horizon = 49
    task = "pick up the block and hold it at the goal in the air"
    #: gymnasium-robotics env that `pear bench env` steps as a speed reference
    reference_env_id: ClassVar[str] = "FetchPickAndPlace-v4"

    def _add_task(self, spec: mujoco.MjSpec) -> None:
        _add_block(spec)

    def _sample_config(self, rng: np.random.Generator) -> np.ndarray:
        """[block x, block y, goal x, goal y, goal z] (goal z fixed)."""
        block = self._sample_table_xy(rng)
        goal = self._sample_table_xy(rng)
        return np.array([*block, *goal, TABLE_Z + BLOCK_HALF + PICK_GOAL_LIFT])

    def _apply_config(self, config: np.ndarray) -> np.ndarray:
        self._place_object(np.array([config[0], config[1], TABLE_Z + BLOCK_HALF]))
        return np.array(config[2:5])


class BinEnv(FetchTaskEnv):
    """Pick a block from a random table position and put it in a fixed open bin (10 x 10 x 5 cm)."""

    name = "bin"
    c = 8
    horizon = 64
    task = "pick up the block and place it inside the bin"

    def _add_task(self, spec: mujoco.MjSpec) -> None:
        _add_block(spec)
        body = spec.worldbody.add_body(name="bin", pos=[BIN_XY[0], BIN_XY[1], TABLE_Z])
        rgba = [0.35, 0.55, 0.8, 1]
        box = mujoco.mjtGeom.mjGEOM_BOX
        body.add_geom(name="bin_floor", type=box, pos=[0, 0, BIN_FLOOR_HALF],
                      size=[BIN_HALF, BIN_HALF, BIN_FLOOR_HALF], rgba=rgba)
        wall_h = (BIN_HEIGHT - 2 * BIN_FLOOR_HALF) / 2
        z = 2 * BIN_FLOOR_HALF + wall_h
        c = BIN_HALF - BIN_WALL_HALF
        for name, pos, size in (
            ("bin_wall_x-", (-c, 0, z), (BIN_WALL_HALF, BIN_HALF, wall_h)),
            ("bin_wall_x+", (c, 0, z), (BIN_WALL_HALF, BIN_HALF, wall_h)),
            ("bin_wall_y-", (0, -c, z), (c - BIN_WALL_HALF, BIN_WALL_HALF, wall_h)),
            ("bin_wall_y+", (0, c, z), (c - BIN_WALL_HALF, BIN_WALL_HALF, wall_h)),
        ):
            body.add_geom(name=name, type=box, pos=pos, size=size, rgba=rgba)

    def _sample_config(self, rng: np.random.Generator) -> np.ndarray:
        """[block x, block y]; the goal is the fixed bin."""
        return self._sample_table_xy(rng, avoid=BIN_XY)

    def _apply_config(self, config: np.ndarray) -> np.ndarray:
        self._place_object(np.array([config[0], config[1], TABLE_Z + BLOCK_HALF]))
        return self.bin_goal()

    def bin_goal(self) -> np.ndarray:
        """Block centre resting on the bin floor, in the middle of the bin."""
        return np.array([BIN_XY[0], BIN_XY[1], TABLE_Z + 2 * BIN_FLOOR_HALF + BLOCK_HALF])

    def bin_geometry(self) -> dict[str, float]:
        """Bin centre, outer half-size, inner half-size and rim height (world), for experts and tests."""
        return {"x": BIN_XY[0], "y": BIN_XY[1], "half": BIN_HALF, "inner_half": BIN_HALF - 2 * BIN_WALL_HALF,
                "rim_z": TABLE_Z + BIN_HEIGHT}


class HollowEnv(FetchTaskEnv):
    """Lift a square hollow plate and lower it so that a fixed vertical peg passes through its hole."""

    name = "hollow"
    c = 10
    horizon = 100
    task = "lift the hollow plate and lower it over the peg"

    def _add_task(self, spec: mujoco.MjSpec) -> None:
        t = PLATE_HALF_THICKNESS
        body = spec.worldbody.add_body(name="object0", pos=[TABLE_CENTER[0], TABLE_CENTER[1], TABLE_Z + t])
        body.add_joint(name="object0:joint", type=mujoco.mjtJoint.mjJNT_FREE, damping=0.01)
        bar = (PLATE_HALF - PLATE_HOLE_HALF) / 2  # half-width of a frame bar
        c = PLATE_HOLE_HALF + bar  # distance of a bar's centre line from the plate centre
        box = mujoco.mjtGeom.mjGEOM_BOX
        for name, pos, size in (
            ("plate_y-", (0, -c, 0), (PLATE_HALF, bar, t)),
            ("plate_y+", (0, c, 0), (PLATE_HALF, bar, t)),
            ("plate_x-", (-c, 0, 0), (bar, PLATE_HOLE_HALF, t)),
            ("plate_x+", (c, 0, 0), (bar, PLATE_HOLE_HALF, t)),
        ):
            body.add_geom(name=name, type=box, pos=pos, size=size, condim=3, density=3000.0,
                          contype=OBJECT_CONTYPE, conaffinity=OBJECT_CONTYPE, rgba=[0.85, 0.45, 0.15, 1])
        body.add_site(name="object0", pos=[0, 0, t], size=[0.005] * 3, rgba=[1, 0, 0, 0])
        peg = spec.worldbody.add_body(name="peg", pos=[PEG_XY[0], PEG_XY[1], TABLE_Z + PEG_HALF[2]])
        peg.add_geom(name="peg", type=box, size=list(PEG_HALF), rgba=[0.3, 0.3, 0.35, 1])

    def _sample_config(self, rng: np.random.Generator) -> np.ndarray:
        """[plate x, plate y]; the goal is the plate lying around the fixed peg."""
        return self._sample_table_xy(rng, avoid=PEG_XY)

    def _apply_config(self, config: np.ndarray) -> np.ndarray:
        self._place_object(np.array([config[0], config[1], TABLE_Z + PLATE_HALF_THICKNESS]))
        return self.peg_goal()

    def peg_goal(self) -> np.ndarray:
        """Plate top centre when the plate lies on the table around the peg."""
        return np.array([PEG_XY[0], PEG_XY[1], TABLE_Z + 2 * PLATE_HALF_THICKNESS])

    def plate_geometry(self) -> dict[str, float]:
        """Plate and peg dimensions (half-sizes, world peg position and top), for experts and tests."""
        return {"half": PLATE_HALF, "hole_half": PLATE_HOLE_HALF, "half_thickness": PLATE_HALF_THICKNESS,
                "bar_offset": (PLATE_HALF + PLATE_HOLE_HALF) / 2, "peg_x": PEG_XY[0], "peg_y": PEG_XY[1],
                "peg_half_x": PEG_HALF[0], "peg_half_y": PEG_HALF[1], "peg_top_z": TABLE_Z + 2 * PEG_HALF[2]}
