"""Rope manipulation by pokes: a 15-link chain on a table, pushed by a kinematic pusher.

The rope is an explicit body chain (MuJoCo's old ``composite type="rope"`` is gone): the root link
slides in x, y and z and turns about z; every further link hangs on a limited hinge about z. The rope
therefore always lies flat, rests on the table under gravity (real per-link Coulomb friction with the
table) and consecutive links keep their 0.03 spacing exactly (a kinematic tree cannot stretch).
Links never touch each other: with bends limited to ±0.18 rad the chain cannot curl onto itself.

One env step is one whole poke ``(x, y, θ)``: a mocap pusher (vertical capsule) is lowered at (x, y),
dragged 0.08 along θ, lifted, and the rope settles. The pusher collides with the rope only while
dragging, and only sideways (its axis spans the rope's height), so no poke can press the rope into the
table; lowering onto the rope pushes the touched link aside when the drag starts.

Configurations: a random smooth start rope near the table centre, and a goal made by 10-20 random
pokes that hit the start rope in simulation, so every goal is reachable with the env's own pokes. A
configuration vector holds the start rope and the seed of those pokes; the goal is simulated on first
use and cached per process, so drawing the 300-configuration pool costs no simulation.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, ClassVar

import mujoco
import numpy as np
from gymnasium import spaces

from pear.envs.base import _POOLS, PearGoalEnv, _name_seed
from pear.splits import POOL_SIZE, SPLIT_SIZE, SPLITS

N_LINKS = 15
SPACING = 0.03
RADIUS = 0.01
BEND_LIMIT = 0.18  # rad, per hinge
POKE_LENGTH = 0.08
WORKSPACE = 0.35  # pokes start in [-WORKSPACE, WORKSPACE]^2
TABLE_HALF = 0.6
PUSHER_RADIUS = 0.01
PUSHER_HALF = 0.03  # half-length of the pusher's vertical segment
TIMESTEP = 0.002
# physics steps of the poke phases (lower, drag, lift, settle)
LOWER_STEPS, DRAG_STEPS, LIFT_STEPS, SETTLE_STEPS = 10, 100, 10, 80
ANCHOR_PLAY = 0.005  # how far the anchored rope's pin lets it move up or down
PUSHER_UP = 0.15  # pusher centre height when lifted
PUSHER_DOWN = PUSHER_RADIUS + PUSHER_HALF + 0.003  # bottom 3 mm above the table, axis spans the rope
# goal generation: rope-hitting random pokes applied to the start rope, at least GOAL_POKES[0..1] of
# them and more (up to MAX_GOAL_POKES) until the goal is MIN_GOAL_DISTANCE (30-d L2) from the start
GOAL_POKES = (10, 20)
MAX_GOAL_POKES = 40
MIN_GOAL_DISTANCE = 0.35
# a configuration: start rope (root x, y, yaw, 14 bends), then the seed of its goal pokes
START_SIZE = 3 + (N_LINKS - 1)
_GOALS: dict[tuple[str, bytes], np.ndarray] = {}


@dataclass(frozen=True)
class RopePhysics:
    """The rope's and the pusher's physical constants (what rope-v2 moves toward the authors' values)."""

    link_mass: float = 0.01  #: kg per link
    bend_limit: float = BEND_LIMIT  #: rad, per hinge
    bend_damping: float = 0.0005  #: hinge damping
    push_force: float | None = None  #: the pusher's force limit in the plane (N); None: kinematic (mocap)


#: the servoed pusher (push_force set): slide joints in x and y under velocity servos (stiff enough to
#: keep the drag's speed when nothing resists, so that the force limit alone decides how far a resisted
#: poke gets) and z (kinematic: its height is written each step, as it touches nothing while it is lowered
#: and lifted)
PUSHER_MASS, PUSHER_KV = 0.2, 50.0


def _pusher_xml(physics: RopePhysics) -> tuple[str, str]:
    """The pusher body and its actuators: a mocap capsule, or a force-limited servoed one."""
    geom = (f'<geom name="pusher" type="capsule" size="{PUSHER_RADIUS} {PUSHER_HALF}" contype="0" conaffinity="0" '
            f'priority="1" friction="0.2 0.005 0.0001" rgba="0.2 0.4 0.9 1"{{mass}}/>')
    if physics.push_force is None:
        return f'<body name="pusher" mocap="true" pos="0 0 {PUSHER_UP}">{geom.format(mass="")}</body>', ""
    joints = "".join(f'<joint name="push_{a}" type="slide" axis="{ax}"/>'
                     for a, ax in (("x", "1 0 0"), ("y", "0 1 0"), ("z", "0 0 1")))
    mass = f' mass="{PUSHER_MASS}"'
    body = f'<body name="pusher" pos="0 0 {PUSHER_UP}" gravcomp="1">{joints}{geom.format(mass=mass)}</body>'
    f = physics.push_force
    servos = "".join(f'<velocity name="push_{a}" joint="push_{a}" kv="{PUSHER_KV}" forcelimited="true" '
                     f'forcerange="{-f} {f}"/>' for a in "xy")
    return body, f"<actuator>{servos}</actuator>"


def _rope_xml(anchor: tuple[float, float, float] | None = None, physics: RopePhysics = RopePhysics()) -> str:
    """The rope scene; with ``anchor`` (x, y, z) the first link is held there in the plane, pointing along +x."""
    links = []
    for i in range(N_LINKS):
        if i == 0 and anchor is not None:
            # a vertical slide only: the rope rests on the table under gravity (without it, the table's
            # contacts act along no degree of freedom and the chain jitters), but cannot slide or turn.
            # The slide's limit is the pin's play: a link squeezed under the pusher's rounded end presses
            # the rope into the soft table, whose rebound would otherwise throw the whole rope up (up to
            # 17 cm) when the pusher lets go
            joints = (f'<joint name="root_z" type="slide" axis="0 0 1" limited="true" '
                      f'range="{-ANCHOR_PLAY} {ANCHOR_PLAY}"/>')
            pos = " ".join(f"{v:.6g}" for v in anchor)
        elif i == 0:
            joints = (
                '<joint name="root_x" type="slide" axis="1 0 0" damping="0.002"/>'
                '<joint name="root_y" type="slide" axis="0 1 0" damping="0.002"/>'
                '<joint name="root_z" type="slide" axis="0 0 1"/>'
                '<joint name="root_yaw" type="hinge" axis="0 0 1" damping="0.0005"/>'
            )
            pos = f"0 0 {RADIUS}"
        else:
            joints = (
                f'<joint name="bend{i}" type="hinge" axis="0 0 1" limited="true" '
                f'range="{-physics.bend_limit} {physics.bend_limit}" damping="{physics.bend_damping}" '
                f'solreflimit="0.004 1" solimplimit="0.98 0.999 0.001"/>'
            )
            pos = f"{SPACING} 0 0"
        half = SPACING / 2 - RADIUS
        shade = 0.35 + 0.5 * i / (N_LINKS - 1)
        links.append(
            f'<body name="link{i}" pos="{pos}">{joints}'
            f'<geom name="link{i}" type="capsule" size="{RADIUS} {half}" zaxis="1 0 0" mass="{physics.link_mass}" '
            f'contype="2" conaffinity="5" friction="0.8 0.005 0.0001" rgba="{shade:.2f} 0.25 0.1 1"/>'
        )
    chain = "".join(links) + "</body>" * N_LINKS
    pusher, actuators = _pusher_xml(physics)
    return f"""
<mujoco model="rope">
  <compiler angle="radian"/>
  <option timestep="{TIMESTEP}" integrator="implicitfast"/>
  <visual><global offwidth="960" offheight="960"/><quality shadowsize="2048"/></visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.75 0.72 0.65" rgb2="0.7 0.67 0.6"
             width="300" height="300"/>
    <material name="table" texture="grid" texrepeat="6 6"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.4 0.5 0.6" rgb2="0.1 0.1 0.15"
             width="64" height="64"/>
  </asset>
  <worldbody>
    <light pos="0 0 1.5" dir="0 0 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="table" type="plane" size="{TABLE_HALF} {TABLE_HALF} 0.01" material="table"
          contype="1" conaffinity="2"/>
    <geom name="table_body" type="box" pos="0 0 -0.03" size="{TABLE_HALF} {TABLE_HALF} 0.0295"
          rgba="0.45 0.33 0.22 1" contype="0" conaffinity="0"/>
    {pusher}
    {chain}
  </worldbody>
  {actuators}
</mujoco>
"""


def chain_xy(root_xy: np.ndarray, root_yaw: float, bends: np.ndarray) -> np.ndarray:
    """Planar forward kinematics: link positions (N_LINKS, 2) of a rope given root pose and bends."""
    headings = root_yaw + np.concatenate([[0.0], np.cumsum(bends)])
    steps = SPACING * np.stack([np.cos(headings[:-1]), np.sin(headings[:-1])], axis=1)
    return np.asarray(root_xy) + np.concatenate([np.zeros((1, 2)), np.cumsum(steps, axis=0)])


class RopeEnv(PearGoalEnv):
    """Goal-conditioned rope poking: bring the 15 link positions within 0.15 (30-d L2) of the goal rope."""

    name: ClassVar[str] = "rope"
    delta: ClassVar[float] = 0.15
    c: ClassVar[int] = 5
    horizon: ClassVar[int] = 25
    n_substeps: ClassVar[int] = LOWER_STEPS + DRAG_STEPS + LIFT_STEPS + SETTLE_STEPS
    task: ClassVar[str] = "Poke the rope on the table into the goal shape."
    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 4}
    #: half-extents (x, y) of the area where pokes start
    poke_area: ClassVar[tuple[float, float]] = (WORKSPACE, WORKSPACE)
    #: length of a configuration's start rope (the goal pokes' seed follows it)
    start_size: ClassVar[int] = START_SIZE
    #: 30-d L2 distance from the start that the goal pokes continue to
    min_goal_distance: ClassVar[float] = MIN_GOAL_DISTANCE
    #: physics steps per mocap update while lowering and lifting, and while dragging
    lift_chunk: ClassVar[int] = 1
    drag_chunk: ClassVar[int] = 1
    #: link mass, hinges and the pusher's force
    physics: ClassVar[RopePhysics] = RopePhysics()

    def __init__(self, render_mode: str | None = None, width: int = 480, height: int = 480) -> None:
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self._poke: tuple[np.ndarray, float] = (np.zeros(2), 0.0)
        super().__init__(render_mode=render_mode, width=width, height=height)

    # ------------------------------------------------------------------ model
    def _build_model(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        model = mujoco.MjModel.from_xml_string(self._scene_xml())
        data = mujoco.MjData(model)
        self._link_ids = np.array([model.body(f"link{i}").id for i in range(N_LINKS)])
        self._pusher_geom = model.geom("pusher").id
        self._pusher_body = model.body("pusher").id
        self._pusher_mocap = model.body("pusher").mocapid[0]  # -1 for the servoed pusher
        servoed = self.physics.push_force is not None
        self._pusher_qadr = model.joint("push_x").qposadr[0] if servoed else -1
        self._pusher_dof = model.joint("push_x").dofadr[0] if servoed else -1
        self._z_qadr = model.joint("root_z").qposadr[0]
        self._bend_qadr = model.joint("bend1").qposadr[0]
        self._rest_z = self._settled_height(model, data)
        return model, data

    def _scene_xml(self) -> str:
        return _rope_xml(physics=self.physics)

    @staticmethod
    def _settled_height(model: mujoco.MjModel, data: mujoco.MjData) -> float:
        """Root height of a rope resting on the table (contacts are soft: slightly below RADIUS)."""
        mujoco.mj_resetData(model, data)
        mujoco.mj_step(model, data, nstep=300)
        z = float(data.qpos[model.joint("root_z").qposadr[0]])
        mujoco.mj_resetData(model, data)
        return z

    # ------------------------------------------------------------ configurations
    def _sample_config(self, rng: np.random.Generator) -> np.ndarray:
        return np.concatenate([self._random_start(rng), [rng.integers(2**31)]])

    def _goal_for(self, config: np.ndarray) -> np.ndarray:
        """The goal rope (30-d) of a configuration: its seeded random pokes run on its start rope.

        Simulated on first use and cached per process, so drawing the pool costs no simulation.
        """
        key = (type(self).__name__, np.asarray(config, dtype=np.float64).tobytes())
        n = self.start_size
        if key not in _GOALS:
            _GOALS[key] = self._make_goal(config[:n], int(config[n]))
        return _GOALS[key].copy()

    def _make_goal(self, start: np.ndarray, seed: int) -> np.ndarray:
        """Random rope-hitting pokes from the start, continued until the goal is far enough away.

        Random pokes keep the rope near the middle, so its distance from the start wanders rather
        than grows; if MAX_GOAL_POKES pass without reaching MIN_GOAL_DISTANCE, the farthest rope
        seen on the way (also reached by pokes) is the goal.
        """
        rng = np.random.default_rng(seed)
        self._set_rope(start)
        begin = self.links_xy()
        n_pokes = int(rng.integers(GOAL_POKES[0], GOAL_POKES[1] + 1))
        best, best_dist = begin, 0.0
        for n in range(MAX_GOAL_POKES):
            self._run_poke(*self._random_hitting_poke(rng))
            xy = self.links_xy()
            dist = float(np.linalg.norm(xy - begin))
            if n + 1 >= n_pokes and dist >= self.min_goal_distance:
                return xy.ravel()
            if dist > best_dist:
                best, best_dist = xy, dist
        return best.ravel()

    @staticmethod
    def _random_bends(rng: np.random.Generator) -> np.ndarray:
        """Smooth random bends: a random walk within 0.8 of the hinge limit."""
        return np.clip(np.cumsum(rng.normal(0.0, 0.05, N_LINKS - 1)) + rng.uniform(-0.1, 0.1), -0.14, 0.14)

    @staticmethod
    def _random_start(rng: np.random.Generator) -> np.ndarray:
        """A smooth random rope (:meth:`_random_bends`), centred near the middle."""
        bends = RopeEnv._random_bends(rng)
        yaw = rng.uniform(-np.pi, np.pi)
        xy = chain_xy(np.zeros(2), yaw, bends)
        root = rng.uniform(-0.08, 0.08, 2) - xy.mean(axis=0)
        return np.concatenate([root, [yaw], bends])

    def _random_hitting_poke(self, rng: np.random.Generator) -> tuple[np.ndarray, float]:
        """A poke that starts just behind a random link and drags through it."""
        link = self.links_xy()[rng.integers(N_LINKS)]
        theta = rng.uniform(-np.pi, np.pi)
        direction = np.array([np.cos(theta), np.sin(theta)])
        back = rng.uniform(PUSHER_RADIUS + RADIUS + 0.005, 0.05)
        side = rng.uniform(-0.005, 0.005) * np.array([-direction[1], direction[0]])
        area = np.asarray(self.poke_area)
        start = np.clip(link - back * direction + side, -area, area)
        return start, theta

    def _set_rope(self, start: np.ndarray) -> None:
        """Reset the simulation to the rope a configuration starts from, resting on the table, pusher up."""
        mujoco.mj_resetData(self.model, self.data)
        self._place_rope(start)
        self._lift_pusher_to(np.array([0.0, 0.0, PUSHER_UP]))
        mujoco.mj_forward(self.model, self.data)

    def _place_rope(self, start: np.ndarray) -> None:
        """Write a start rope (root x, y, yaw, 14 bends) into qpos, the root at its resting height."""
        a = self._z_qadr - 2  # root x, y, z, yaw
        self.data.qpos[a:a + 2] = start[:2]
        self.data.qpos[a + 2] = self._rest_z
        self.data.qpos[a + 3] = start[2]
        self.data.qpos[a + 4:a + 4 + N_LINKS - 1] = start[3:3 + N_LINKS - 1]

    def _apply_config(self, config: np.ndarray) -> np.ndarray:
        goal = self._goal_for(config)
        self._set_rope(config[:self.start_size])
        return goal

    # ---------------------------------------------------------------- acting
    def action_to_poke(self, action: np.ndarray) -> tuple[np.ndarray, float]:
        """Normalised action in [-1, 1]^3 -> (start xy in the poke area, angle in [-π, π])."""
        action = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        return action[:2] * np.asarray(self.poke_area), float(action[2] * np.pi)

    def poke_to_action(self, start_xy: np.ndarray, theta: float) -> np.ndarray:
        """Inverse of action_to_poke (start clipped to the poke area, angle wrapped)."""
        xy = np.clip(np.asarray(start_xy, dtype=np.float64) / np.asarray(self.poke_area), -1.0, 1.0)
        return np.concatenate([xy, [np.angle(np.exp(1j * theta)) / np.pi]]).astype(np.float32)

    def _set_action(self, action: np.ndarray) -> None:
        self._poke = self.action_to_poke(action)

    def _simulate(self) -> None:
        self._run_poke(*self._poke)

    def _run_poke(self, start: np.ndarray, theta: float) -> None:
        """Lower the pusher at start, drag it POKE_LENGTH along theta (colliding), lift it, settle."""
        end = start + POKE_LENGTH * np.array([np.cos(theta), np.sin(theta)])
        top, low = np.array([*start, PUSHER_UP]), np.array([*start, PUSHER_DOWN])
        self._lift_pusher_to(top)
        self._move_pusher(top, low, LOWER_STEPS, self.lift_chunk)
        self._pusher_contact(True)
        self._move_pusher(low, np.array([*end, PUSHER_DOWN]), DRAG_STEPS, self.drag_chunk)
        self._pusher_contact(False)
        self._move_pusher(np.array([*end, PUSHER_DOWN]), np.array([*end, PUSHER_UP]), LIFT_STEPS, self.lift_chunk)
        mujoco.mj_step(self.model, self.data, nstep=SETTLE_STEPS)

    def _move_pusher(self, a: np.ndarray, b: np.ndarray, steps: int, chunk: int) -> None:
        """Carry the pusher from a to b over ``steps`` physics steps, in straight jumps every ``chunk`` steps
        (fewer calls into MuJoCo per poke; ``chunk`` divides ``steps``). The mocap pusher is where it is
        sent; the servoed one is driven at the speed that would get it there, as far as its force limit
        lets it against the rope, and stopped at the end."""
        m, d = self.model, self.data
        if self._pusher_qadr >= 0:
            d.ctrl[:2] = (b - a)[:2] / (steps * m.opt.timestep)
        for k in range(chunk, steps + 1, chunk):
            self._pusher_to(a + (b - a) * k / steps)
            mujoco.mj_step(m, d, nstep=chunk)
        if self._pusher_qadr >= 0:
            d.ctrl[:2] = 0.0

    def _pusher_to(self, xyz: np.ndarray) -> None:
        """Send the pusher to xyz: the mocap pusher wholly, the servoed one in height only."""
        if self._pusher_qadr < 0:
            self.data.mocap_pos[self._pusher_mocap] = xyz
        else:  # joint values are offsets from the body's rest position (0, 0, PUSHER_UP)
            self.data.qpos[self._pusher_qadr + 2] = xyz[2] - PUSHER_UP
            self.data.qvel[self._pusher_dof + 2] = 0.0

    def _lift_pusher_to(self, xyz: np.ndarray) -> None:
        """Put the lifted pusher at ``xyz`` at once (it touches nothing up there), at rest."""
        self._pusher_to(xyz)
        if self._pusher_qadr >= 0:
            a, v = self._pusher_qadr, self._pusher_dof
            self.data.qpos[a:a + 2] = xyz[:2]
            self.data.qvel[v:v + 3] = 0.0
            self.data.ctrl[:2] = 0.0

    def _pusher_contact(self, on: bool) -> None:
        """Switch pusher-rope collisions (the body-level bits filter the broad phase too)."""
        ct, ca = (4, 2) if on else (0, 0)
        m, g, b = self.model, self._pusher_geom, self._pusher_body
        m.geom_contype[g], m.geom_conaffinity[g], m.body_contype[b], m.body_conaffinity[b] = ct, ca, ct, ca

    # ------------------------------------------------------------ observations
    def links_xy(self) -> np.ndarray:
        """Link positions (N_LINKS, 2) in the table frame."""
        return self.data.xpos[self._link_ids, :2].copy()

    def links_z(self) -> np.ndarray:
        """Link heights (N_LINKS,): all about RADIUS while the rope lies on the table."""
        return self.data.xpos[self._link_ids, 2].copy()

    def bend_angles(self) -> np.ndarray:
        """The 14 hinge angles between consecutive links."""
        a = self._bend_qadr
        return self.data.qpos[a:a + N_LINKS - 1].copy()

    def _observation(self) -> np.ndarray:
        return self.links_xy().ravel()

    def _achieved_goal(self) -> np.ndarray:
        return self.links_xy().ravel()

    @classmethod
    def geometry(cls) -> dict[str, float]:
        """Rope and poke dimensions (for experts and tests)."""
        return {
            "n_links": N_LINKS, "spacing": SPACING, "radius": RADIUS, "bend_limit": cls.physics.bend_limit,
            "poke_length": POKE_LENGTH, "workspace": WORKSPACE, "table_half": TABLE_HALF,
            "pusher_radius": PUSHER_RADIUS,
        }

    # ---------------------------------------------------------------- render
    def _camera(self) -> dict[str, Any]:
        """Steep view from the front: the whole poke workspace, goal links drawn as red spheres."""
        return {"lookat": np.array([0.0, 0.0, 0.0]), "distance": 1.1, "azimuth": 90.0, "elevation": -75.0}

    def _goal_markers(self) -> list[np.ndarray]:
        goal = self._goal.reshape(N_LINKS, 2)
        return [np.array([x, y, RADIUS]) for x, y in goal]



# ---------------------------------------------------------------------- the anchored rope (the authors')
#: the fixed first link: along +x from here, the straight rope spans x in [-0.21, 0.21]
ANCHOR_XY = (-(N_LINKS - 1) * SPACING / 2, 0.0)
#: half-extents of the anchored rope's poke area (the authors' 0.50 x 0.54 m)
ANCHORED_POKE_AREA = (0.25, 0.27)
#: bends that place a link: hinge i turns links i..14 about link i's origin, so the last hinge moves no
#: link origin and 13 bends give the 15 positions (with the anchored first two)
N_BENDS = N_LINKS - 2
ANCHORED_MIN_GOAL_DISTANCE = 0.3
#: a poke from the poke area's far corner outward, where the anchored rope (0.42 long) cannot reach
NOOP_POKE = (np.array(ANCHORED_POKE_AREA), np.pi / 4)


def anchored_chain_xy(bends: np.ndarray) -> np.ndarray:
    """Link positions (..., N_LINKS, 2) of the anchored rope from its first N_BENDS bends (...,
    N_BENDS): the env's own chain kinematics, vectorised over leading axes."""
    bends = np.asarray(bends, dtype=np.float64)
    lead = bends.shape[:-1]
    headings = np.concatenate([np.zeros((*lead, 1)), np.cumsum(bends, axis=-1)], axis=-1)
    steps = SPACING * np.stack([np.cos(headings), np.sin(headings)], axis=-1)
    origin = np.broadcast_to(np.asarray(ANCHOR_XY), (*lead, 1, 2))
    return np.concatenate([origin, origin + np.cumsum(steps, axis=-2)], axis=-2)


class AnchoredRopeEnv(RopeEnv):
    """The authors' rope: the first link is fixed to the table, so the rope bends but never slides or turns.

    Pokes start in the authors' 0.50 x 0.54 m area; starts are smooth random bends and goals come from
    random rope-hitting pokes on the anchored rope, as for the free rope. The high level's subgoals live in
    ``subgoal_space``: 13 bends within the hinges' limits, decoded by the chain's kinematics
    (:meth:`subgoal_to_goal`), so every subgoal is a shape the rope can take. ``noop_action`` is a poke
    that cannot touch the rope (the authors' low level pokes off the rope near its subgoal).
    """

    task: ClassVar[str] = "Poke the anchored rope on the table into the goal shape."
    poke_area: ClassVar[tuple[float, float]] = ANCHORED_POKE_AREA
    start_size: ClassVar[int] = N_LINKS - 1
    min_goal_distance: ClassVar[float] = ANCHORED_MIN_GOAL_DISTANCE
    # the pusher does not collide while it is lowered and lifted: one jump each; a 1.6 mm jump per 2 steps
    # while it drags (the free rope's 0.8 mm per step costs twice the calls for the same poke)
    lift_chunk: ClassVar[int] = LOWER_STEPS
    drag_chunk: ClassVar[int] = 2
    #: the high level's action: bends 1..13 as fractions of the hinge limit
    subgoal_space = spaces.Box(-1.0, 1.0, shape=(N_BENDS,), dtype=np.float32)

    def _scene_xml(self) -> str:
        return _rope_xml((*ANCHOR_XY, RADIUS), self.physics)

    def _sample_config(self, rng: np.random.Generator) -> np.ndarray:
        return np.concatenate([self._random_bends(rng), [rng.integers(2**31)]])

    def _place_rope(self, start: np.ndarray) -> None:
        """Write a start rope (14 bends) into qpos, resting on the table."""
        self.data.qpos[self._z_qadr] = self._rest_z
        self.data.qpos[self._bend_qadr:self._bend_qadr + N_LINKS - 1] = start

    def noop_action(self) -> np.ndarray:
        """A poke that leaves the rope alone (outward from the poke area's far corner)."""
        return self.poke_to_action(*NOOP_POKE)

    def subgoal_to_goal(self, u: np.ndarray) -> np.ndarray:
        """High-level actions (..., 13) in [-1, 1] -> rope shapes (..., 30): bends u * the hinge limit."""
        bends = np.clip(np.asarray(u, dtype=np.float64), -1.0, 1.0) * self.physics.bend_limit
        xy = anchored_chain_xy(bends)
        return xy.reshape(*xy.shape[:-2], 2 * N_LINKS)

    def goal_to_subgoal(self, goal: np.ndarray) -> np.ndarray:
        """Rope shapes (..., 30) -> the high-level actions (..., 13) that name them: the turn between
        consecutive links' directions, clipped to the hinge limit (exact for shapes the rope takes)."""
        xy = np.asarray(goal, dtype=np.float64).reshape(*np.shape(goal)[:-1], N_LINKS, 2)
        d = np.diff(xy, axis=-2)
        headings = np.arctan2(d[..., 1], d[..., 0])
        bends = np.angle(np.exp(1j * np.diff(headings[..., :N_BENDS + 1], axis=-1)))
        return np.clip(bends / self.physics.bend_limit, -1.0, 1.0).astype(np.float32)


# ----------------------------------------------------------- rope-v2: start and goal drawn apart (the authors')
#: random rope-hitting pokes in each trajectory of the pool (the authors' stored trajectories run up to 50)
TRAJECTORY_POKES = 20
#: 30-d distance between the rest shapes of a configuration's two trajectories, at least: the weak pokes of
#: a trajectory move its rope less than this, so no start is already at its goal
REST_APART = 0.3
_TRAJECTORIES: dict[tuple[str, int], np.ndarray] = {}


class DrawnApartRopeEnv(AnchoredRopeEnv):
    """The anchored rope with start and goal drawn apart, as the authors drew them.

    A pool of poked trajectories: each starts from a smooth random rest shape and takes TRAJECTORY_POKES
    random rope-hitting pokes. A configuration's start is the rope at a random time of one trajectory and
    its goal the end of another, so the two are unrelated (the free and anchored ropes make each goal from
    its own start). The 300 trajectories are split 100/100/100 by a fixed seed, and a split's
    configurations draw both trajectories from its own 100: no held-out start or goal rope is ever seen in
    training. The configuration vector is ``[goal trajectory, start trajectory, start time]``.

    The physics moves toward the authors' rope (their links weigh 20 kg, their hinges ±0.176 rad with
    damping 0.005, and a servoed gripper pokes): heavier links and a force-limited pusher, so that a poke
    moves the rope less the more of it resists (``physics``; measured in docs/environments.md).
    """

    task: ClassVar[str] = "Poke the anchored rope from one shape into an unrelated goal shape."
    physics: ClassVar[RopePhysics] = RopePhysics(link_mass=0.1, bend_limit=0.176, bend_damping=0.005, push_force=16.0)

    # ------------------------------------------------------------ configurations
    def _trajectory_seeds(self) -> dict[str, np.ndarray]:
        """The pool's 300 trajectory seeds by split (100 each, a fixed permutation)."""
        seeds = np.random.default_rng(_name_seed(f"{self.name}-v2", "trajectories")).choice(2**31, POOL_SIZE,
                                                                                         replace=False)
        perm = np.random.default_rng(_name_seed(f"{self.name}-v2", "split")).permutation(POOL_SIZE)
        return {s: seeds[perm[i * SPLIT_SIZE:(i + 1) * SPLIT_SIZE]] for i, s in enumerate(SPLITS)}

    def _draw_config(self, rng: np.random.Generator, seeds: np.ndarray, goal: int | None = None) -> np.ndarray:
        """A configuration from one split's trajectories: the goal's (drawn unless given) and the start of
        another whose rest shape is at least REST_APART from the goal's."""
        g = int(rng.integers(len(seeds))) if goal is None else goal
        rest = self._rest_shapes(tuple(int(x) for x in seeds))
        apart = np.flatnonzero(np.linalg.norm(rest - rest[g], axis=1) >= REST_APART)
        return np.array([seeds[g], seeds[int(rng.choice(apart))], rng.integers(TRAJECTORY_POKES + 1)],
                        dtype=np.float64)

    @staticmethod
    @functools.lru_cache(maxsize=8)
    def _rest_shapes(seeds: tuple[int, ...]) -> np.ndarray:
        """The rest shapes (n, 30) the trajectories of these seeds start from (no simulation needed)."""
        bends = np.stack([RopeEnv._random_bends(np.random.default_rng(s))[:N_BENDS] for s in seeds])
        return anchored_chain_xy(bends).reshape(len(seeds), -1)

    def config_pool(self) -> dict[str, np.ndarray]:
        """Each split: the end of each of its 100 trajectories once as a goal, from a random time of another."""
        key = (type(self), self._pool_variant())
        if key not in _POOLS:
            rng = np.random.default_rng(_name_seed(f"{self.name}-v2", "pool"))
            _POOLS[key] = {split: np.stack([self._draw_config(rng, seeds, g) for g in range(len(seeds))])
                           for split, seeds in self._trajectory_seeds().items()}
        return _POOLS[key]

    def _sample_config(self, rng: np.random.Generator) -> np.ndarray:
        return self._draw_config(rng, self._trajectory_seeds()["train"])

    def sample_training_config(self, rng: np.random.Generator) -> np.ndarray:
        """A fresh pairing of the train split's trajectories (never a held-out one's start or goal)."""
        return self._sample_config(rng)

    def trajectory(self, seed: int) -> np.ndarray:
        """The bends (TRAJECTORY_POKES + 1, 14) of one poked trajectory: a rest shape, then its pokes.

        Simulated on first use and cached per process (the pool itself costs no simulation).
        """
        key = (type(self).__name__, int(seed))
        if key not in _TRAJECTORIES:
            rng = np.random.default_rng(int(seed))
            self._set_rope(self._random_bends(rng))
            states = [self.bend_angles()]
            for _ in range(TRAJECTORY_POKES):
                self._run_poke(*self._random_hitting_poke(rng))
                states.append(self.bend_angles())
            _TRAJECTORIES[key] = np.stack(states)
        return _TRAJECTORIES[key]

    def _goal_for(self, config: np.ndarray) -> np.ndarray:
        self._set_rope(self.trajectory(int(config[0]))[-1])
        return self.links_xy().ravel()

    def _apply_config(self, config: np.ndarray) -> np.ndarray:
        goal = self._goal_for(config)
        self._set_rope(self.trajectory(int(config[1]))[int(config[2])])
        return goal
