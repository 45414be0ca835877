"""Franka kitchen: open the microwave, then turn on the bottom burner (Gymnasium-Robotics' FrankaKitchen-v1).

The scene is gymnasium-robotics' own ``kitchen_env_model.xml``, loaded from the installed package (no
asset is copied). Control follows ``FrankaKitchen-v1`` exactly: an action in [-1, 1]^9 is a joint
velocity of up to 2 rad/s (m/s for the fingers); the position actuators get ``qpos + 2 a dt`` clipped to
the joint bounds of the package's ``franka_config.xml``; one env step is 40 physics steps (dt 0.08 s).
Two deliberate differences: the observation carries no simulated sensor noise, and the control uses
the true joint positions (FrankaKitchen-v1 uses its noisy observation), so that episodes are
deterministic and replayable from the MuJoCo state. This env drives the MuJoCo model directly rather
than through the gymnasium-robotics env class, so it does not hit that class's mujoco>=3.12 failure.

Vectors are D4RL's 30-d layout: robot qpos (9) + object qpos (21), the whole ``data.qpos``.
Goal: the episode's initial 30-d state with the microwave door (index 22) at -0.75 and the bottom burner
(indices 11, 12) at (-0.88, -0.01). Success (Gymnasium-Robotics' rule): every task element within
``BONUS_THRESH`` = 0.3 (L2 over that element's indices) of its goal; ``goal_distance`` is the largest
of the task elements' errors, so ``success`` is ``goal_distance < 0.3``. The other 27 entries of the goal
are carried along but not scored.

Configurations: the initial robot joint positions, FrankaKitchen-v1's start pose plus uniform noise
(±0.1 rad on the arm joints, fingers within their range); objects start at FrankaKitchen-v1's state.
"""

from __future__ import annotations

import os
import zlib
import xml.etree.ElementTree as ET
from typing import Any, ClassVar

import mujoco
import numpy as np
from gymnasium import spaces

from pear.envs.assets import robotics_assets
from pear.envs.base import PearGoalEnv
from pear.splits import SPLIT_SIZE

N_ROBOT = 9
BONUS_THRESH = 0.3
#: task element -> (indices into the 30-d vector, goal values) (Gymnasium-Robotics' OBS_ELEMENT_*)
TASKS: dict[str, tuple[np.ndarray, np.ndarray]] = {
    "microwave": (np.array([22]), np.array([-0.75])),
    "bottom burner": (np.array([11, 12]), np.array([-0.88, -0.01])),
}
# FrankaKitchen-v1's initial qpos (robot 9 + objects 21)
INIT_QPOS = np.array([
    1.48388023e-01, -1.76848573e00, 1.84390296e00, -2.47685760e00, 2.60252026e-01, 7.12533105e-01,
    1.59515394e00, 4.79267505e-02, 3.71350919e-02, -2.66279850e-04, -5.18043486e-05, 3.12877220e-05,
    -4.51199853e-05, -3.90842156e-06, -4.22629655e-05, 6.28065475e-05, 4.04984708e-05, 4.62730939e-04,
    -2.26906415e-04, -4.65501369e-04, -6.44129196e-03, -1.77048263e-03, 1.08009684e-03, -2.69397440e-01,
    3.50383255e-01, 1.61944683e00, 1.00618764e00, 4.06395120e-03, -6.62095997e-03, -2.68278933e-04,
])
ARM_NOISE = 0.1  # rad, uniform, per arm joint
MAX_JOINT_SPEED = 2.0  # |action| = 1 -> 2 rad/s (FrankaKitchen-v1's act_rng)


def _asset_dir() -> str:
    return str(robotics_assets() / "kitchen_franka")


def _robot_bounds(asset_dir: str) -> tuple[np.ndarray, np.ndarray]:
    """Joint position and velocity bounds of the 9 robot joints from the package's franka_config.xml."""
    root = ET.parse(os.path.join(asset_dir, "franka_assets", "franka_config.xml")).getroot()
    pos = np.array([[float(v) for v in root.find(f"qpos{i}").get("pos_bound").split()] for i in range(N_ROBOT)])
    vel = np.array([[float(v) for v in root.find(f"qpos{i}").get("vel_bound").split()] for i in range(N_ROBOT)])
    return pos, vel


class KitchenEnv(PearGoalEnv):
    """FrankaKitchen-v1 with tasks microwave then bottom burner, as a flat 30-d goal env."""

    name: ClassVar[str] = "kitchen"
    delta: ClassVar[float] = BONUS_THRESH
    c: ClassVar[int] = 15
    horizon: ClassVar[int] = 225
    n_substeps: ClassVar[int] = 40
    task: ClassVar[str] = "Open the microwave door, then turn the bottom burner knob."
    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 12}
    #: joint speed (rad/s, m/s for the fingers) of a unit action
    max_joint_speed: ClassVar[float] = MAX_JOINT_SPEED
    #: task element -> its entries in the goal vector
    task_cols: ClassVar[dict[str, np.ndarray]] = {name: idx for name, (idx, _) in TASKS.items()}

    def __init__(self, render_mode: str | None = None, width: int = 480, height: int = 480) -> None:
        self.action_space = spaces.Box(-1.0, 1.0, shape=(N_ROBOT,), dtype=np.float32)
        super().__init__(render_mode=render_mode, width=width, height=height)

    # ------------------------------------------------------------------ model
    def _build_model(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        assets = _asset_dir()
        model = mujoco.MjModel.from_xml_path(os.path.join(assets, "kitchen_assets", "kitchen_env_model.xml"))
        self._pos_bound, self._vel_bound = _robot_bounds(assets)
        return model, mujoco.MjData(model)

    # ------------------------------------------------------------ configurations
    def _sample_config(self, rng: np.random.Generator) -> np.ndarray:
        q = INIT_QPOS[:N_ROBOT].copy()
        q[:7] += rng.uniform(-ARM_NOISE, ARM_NOISE, 7)
        q[7:] = rng.uniform(0.02, 0.04, 2)
        return np.clip(q, self._pos_bound[:, 0], self._pos_bound[:, 1])

    def _apply_config(self, config: np.ndarray) -> np.ndarray:
        self.data.qpos[:] = INIT_QPOS
        self.data.qpos[:N_ROBOT] = config
        self.data.qvel[:] = 0.0
        self.data.ctrl[:] = config
        goal = self.data.qpos.copy()
        for idx, value in TASKS.values():
            goal[idx] = value
        return goal

    # ---------------------------------------------------------------- acting
    def _set_action(self, action: np.ndarray) -> None:
        velocity = np.clip(MAX_JOINT_SPEED * action, self._vel_bound[:, 0], self._vel_bound[:, 1])
        target = self.data.qpos[:N_ROBOT] + velocity * self.dt
        self.data.ctrl[:] = np.clip(target, self._pos_bound[:, 0], self._pos_bound[:, 1])

    # ------------------------------------------------------------ observations
    def _observation(self) -> np.ndarray:
        return self.data.qpos.copy()

    def _achieved_goal(self) -> np.ndarray:
        return self.data.qpos.copy()

    def task_errors(self, achieved: np.ndarray, desired: np.ndarray) -> dict[str, np.ndarray]:
        """Per task element, the L2 error over its indices (vectorised over leading axes)."""
        a, d = np.asarray(achieved), np.asarray(desired)
        return {name: np.linalg.norm(a[..., idx] - d[..., idx], axis=-1) for name, idx in self.task_cols.items()}

    def goal_distance(self, achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
        """The largest task-element error (microwave, bottom burner); the other entries are not scored."""
        return np.max(np.stack(list(self.task_errors(achieved, desired).values())), axis=0)

    def success(self, achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
        """Every task element strictly within BONUS_THRESH (Gymnasium-Robotics' completion test)."""
        return self.goal_distance(achieved, desired) < BONUS_THRESH

    # ------------------------------------------- privileged facts for the expert
    def robot_qpos(self) -> np.ndarray:
        """The 9 robot joint positions (7 arm, 2 fingers)."""
        return self.data.qpos[:N_ROBOT].copy()

    def robot_joint_limits(self) -> np.ndarray:
        """(9, 2) lower/upper limits of the robot joints (the model's joint ranges)."""
        return self.model.jnt_range[:N_ROBOT].copy()

    def hold_action(self) -> np.ndarray:
        """The action whose position offset balances the current bias forces (gravity, Coriolis).

        The position actuators need ``ctrl - qpos = bias / kp`` to hold the arm still; a controller
        that adds this to its action does not sag under gravity.
        """
        offset = self.data.qfrc_bias[:N_ROBOT] / self.model.actuator_gainprm[:N_ROBOT, 0]
        return offset / (MAX_JOINT_SPEED * self.dt)

    def joint_value(self, name: str) -> float:
        """Position of a 1-dof joint (e.g. "microwave", "knob_Joint_2")."""
        return float(self.data.qpos[self.model.joint(name).qposadr[0]])

    def joint_frame(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """World anchor point and unit axis of a joint."""
        j = self.data.joint(name)
        return j.xanchor.copy(), j.xaxis.copy()

    def site_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) and rotation matrix (3, 3) of a site ("end_effector", "microhandle_site", ...)."""
        s = self.data.site(name)
        return s.xpos.copy(), s.xmat.reshape(3, 3).copy()

    def site_jacobian(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Translational and rotational Jacobians (3, 9) of a site w.r.t. the robot joint velocities."""
        jacp, jacr = np.zeros((3, self.model.nv)), np.zeros((3, self.model.nv))
        mujoco.mj_jacSite(self.model, self.data, jacp, jacr, self.model.site(name).id)
        return jacp[:, :N_ROBOT], jacr[:, :N_ROBOT]

    # ---------------------------------------------------------------- render
    def _camera(self) -> dict[str, Any]:
        """Front-right view: microwave (left), burner knobs (top) and the arm (right) all in frame."""
        return {"lookat": np.array([-0.4, 0.5, 2.0]), "distance": 2.2, "azimuth": 70.0, "elevation": -35.0}

    def _goal_markers(self) -> list[np.ndarray]:
        return []


# ------------------------------------------------------------------ the authors' kitchen
#: the 30-d entries the authors' goal keeps: bottom burner (11, 12) and microwave (22)
TASK_DIMS = np.array([11, 12, 22])
#: arm noise (rad) of the held-out (valid, test) starts of the authors' kitchen: the harder kitchen's
HELDOUT_NOISE = ARM_NOISE
_SINGLE_START_POOLS: dict[tuple, dict[str, np.ndarray]] = {}


class TaskKitchenEnv(KitchenEnv):
    """The authors' kitchen: the goal is task progress alone, from one start, with their c and horizon.

    The goal and achieved goal are the three task joints (bottom burner qpos 11, 12; microwave qpos 22),
    so no other dimension takes part in a subgoal or the low level's reward; c = 17, horizon 17 x 17 = 289.
    Train starts have ``start_noise`` rad of uniform noise on the arm joints: 0, the default, is the authors'
    one deterministic start (every train configuration is it). The valid and test starts always have
    ±0.1 rad (the harder kitchen's), so test success measures the policy on held-out perturbed starts and
    train success on the authors' protocol.
    """

    c: ClassVar[int] = 17
    horizon: ClassVar[int] = 289
    task_cols: ClassVar[dict[str, np.ndarray]] = {name: np.searchsorted(TASK_DIMS, idx)
                                                  for name, (idx, _) in TASKS.items()}

    def __init__(self, render_mode: str | None = None, width: int = 480, height: int = 480,
                 start_noise: float = 0.0) -> None:
        if not 0.0 <= start_noise <= 0.5:
            raise ValueError(f"start_noise must be in [0, 0.5] rad, got {start_noise}")
        self.start_noise = float(start_noise)
        super().__init__(render_mode=render_mode, width=width, height=height)

    def _pool_variant(self) -> tuple:
        return (self.start_noise,)

    def _noisy_start(self, noise: float, rng: np.random.Generator) -> np.ndarray:
        q = INIT_QPOS[:N_ROBOT].copy()
        if noise:
            q[:7] += rng.uniform(-noise, noise, 7)
        return np.clip(q, self._pos_bound[:, 0], self._pos_bound[:, 1])

    def _sample_config(self, rng: np.random.Generator) -> np.ndarray:
        return self._noisy_start(self.start_noise, rng)

    def config_pool(self) -> dict[str, np.ndarray]:
        """100 train starts (all the one start when ``start_noise`` is 0) and 200 distinct held-out
        perturbed ones, split 100 valid / 100 test (cached)."""
        key = self._pool_variant()
        if key not in _SINGLE_START_POOLS:
            rng = np.random.default_rng(zlib.crc32(b"kitchen-v1:pool"))
            train = np.stack([self._sample_config(rng) for _ in range(SPLIT_SIZE)])
            held: dict[bytes, np.ndarray] = {}
            while len(held) < 2 * SPLIT_SIZE:
                q = self._noisy_start(HELDOUT_NOISE, rng)
                held.setdefault(np.round(q, 6).tobytes(), q)
            rows = np.stack(list(held.values()))
            _SINGLE_START_POOLS[key] = {"train": train, "valid": rows[:SPLIT_SIZE], "test": rows[SPLIT_SIZE:]}
        return _SINGLE_START_POOLS[key]

    def _apply_config(self, config: np.ndarray) -> np.ndarray:
        super()._apply_config(config)
        goal = np.zeros(len(TASK_DIMS))
        for name, (_, value) in TASKS.items():
            goal[self.task_cols[name]] = value
        return goal

    def _achieved_goal(self) -> np.ndarray:
        return self.data.qpos[TASK_DIMS].copy()
