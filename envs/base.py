"""The goal-environment contract shared by all PEAR environments.

`PearGoalEnv` owns a fixed `step()` / `reset()` and a fixed pool of 300 configurations split
100/100/100 (train/valid/test) by a fixed seed; subclasses implement a few small hooks:

- ``_build_model()``            -> ``(MjModel, MjData)``
- ``_sample_config(rng)``       -> one configuration as a flat float vector (layout, initial state, goal)
- ``_apply_config(config)``     -> put the simulation in that configuration, return the desired goal
- ``_set_action(action)``       -> write a clipped action into the simulation (mocap, ctrl, ...)
- ``_observation()``            -> the flat observation vector
- ``_achieved_goal()``          -> the achieved goal vector
- optional: ``_simulate()`` (default: ``n_substeps`` calls of ``mj_step``), ``goal_distance``,
  ``success``, ``_camera()``, ``_goal_markers()``.

Goal-conditioned: ``terminated`` is always False (reaching the goal does not end the episode, as in
Gymnasium-Robotics); ``truncated`` becomes True after ``horizon`` steps.
"""

from __future__ import annotations

import functools
import zlib
from typing import Any, ClassVar, Hashable

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from pear.errors import UsageError
from pear.splits import POOL_SIZE, SPLIT_SIZE, SPLITS
# mj_getState spec stored as the "states" of a demo: everything needed to continue bit-exactly.
STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION
#: warnings MuJoCo raises before it resets a blown-up simulation
_BLOWUP_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL)


def _name_seed(name: str, salt: str) -> int:
    """A stable seed per environment name (Python's hash() is salted per process)."""
    return zlib.crc32(f"{name}:{salt}".encode())


class PearGoalEnv(gym.Env):
    """Base class: fixed step/reset, configuration pool, sparse goal reward, stability check."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 25}

    #: short name used on the command line ("maze", "pick", ...)
    name: ClassVar[str] = ""
    #: success threshold on goal_distance
    delta: ClassVar[float] = 0.05
    #: high-level period (env steps per subgoal)
    c: ClassVar[int] = 1
    #: episode length in env steps
    horizon: ClassVar[int] = 50
    #: physics steps per env step
    n_substeps: ClassVar[int] = 20
    #: a sentence describing the task (LeRobot task string, reports)
    task: ClassVar[str] = ""

    def __init__(self, render_mode: str | None = None, width: int = 480, height: int = 480) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        self.width, self.height = width, height
        self.model, self.data = self._build_model()
        if render_mode is not None:
            limit = (int(self.model.vis.global_.offwidth), int(self.model.vis.global_.offheight))
            for what, value, most in (("width", width, limit[0]), ("height", height, limit[1])):
                if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= most:
                    raise UsageError(f"image {what} must be an integer in [1, {most}] for {type(self).__name__} "
                                     f"(its offscreen framebuffer), got {value!r}")
        self._renderer: mujoco.Renderer | None = None
        self._warn_data: mujoco.MjData | None = None
        self._warn_stats: list = []
        self._t = 0
        self._unstable = False
        self._split, self._index = "train", 0
        self._config = self.config_pool()["train"][0]
        self._goal = self._apply_config(self._config)
        mujoco.mj_forward(self.model, self.data)
        #: extra points drawn by render() (e.g. subgoals): list of (xyz, rgba)
        self.render_markers: list[tuple] = []
        #: draw the scene without the arm (pictures of subgoals, where it would hide the table)
        self.render_hide_arm = False
        obs = self._get_obs()
        self.observation_space = spaces.Dict(
            {k: spaces.Box(-np.inf, np.inf, shape=v.shape, dtype=np.float64) for k, v in obs.items()}
        )
        if not hasattr(self, "action_space"):
            self.action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)

    # ------------------------------------------------------------------ hooks
    def _build_model(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        raise NotImplementedError

    def _sample_config(self, rng: np.random.Generator) -> np.ndarray:
        raise NotImplementedError

    def _apply_config(self, config: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _set_action(self, action: np.ndarray) -> None:
        raise NotImplementedError

    def _observation(self) -> np.ndarray:
        raise NotImplementedError

    def _achieved_goal(self) -> np.ndarray:
        raise NotImplementedError

    def _simulate(self) -> None:
        mujoco.mj_step(self.model, self.data, nstep=self.n_substeps)

    def goal_distance(self, achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
        """Distance between goals along the last axis (vectorised)."""
        return np.linalg.norm(np.asarray(achieved) - np.asarray(desired), axis=-1)

    def success(self, achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
        """Boolean success, vectorised over leading axes."""
        return self.goal_distance(achieved, desired) <= self.delta

    def _camera(self) -> dict[str, Any]:
        """Free-camera settings for render(): lookat, distance, azimuth, elevation."""
        return {"lookat": self.data.xpos[0].copy(), "distance": 2.0, "azimuth": 150.0, "elevation": -30.0}

    def _goal_markers(self) -> list[np.ndarray]:
        """World points that visualise the desired goal (default: the goal itself if it is 3-d)."""
        return [self._goal.copy()] if self._goal.shape == (3,) else []

    # -------------------------------------------------------- configuration pool
    def _pool_variant(self) -> Hashable:
        """Constructor options that change the configurations (e.g. fixed vs random goals)."""
        return ()

    def config_pool(self) -> dict[str, np.ndarray]:
        """The 300 distinct configurations, split 100/100/100 by a fixed per-env seed (cached)."""
        key = (type(self), self._pool_variant())
        if key not in _POOLS:
            _POOLS[key] = _draw_pool(self)
        return _POOLS[key]

    def _layout(self, config: np.ndarray) -> np.ndarray:
        """The part of a configuration that training must not share with a held-out one (default: all of
        it; the maze: its walls and gates, whatever the start and goal cells)."""
        return config

    def sample_training_config(self, rng: np.random.Generator) -> np.ndarray:
        """A fresh configuration from the env's generator whose layout is in neither the valid nor the
        test split: training beyond the 100 train configurations keeps evaluation held out."""
        key = (type(self), self._pool_variant())
        if key not in _HELD_OUT:
            pool = self.config_pool()
            _HELD_OUT[key] = {np.round(self._layout(c), 6).tobytes() for s in ("valid", "test") for c in pool[s]}
        for _ in range(1000):
            config = np.asarray(self._sample_config(rng), dtype=np.float64)
            if np.round(self._layout(config), 6).tobytes() not in _HELD_OUT[key]:
                return config
        raise RuntimeError(f"{self.name}: no configuration outside the held-out splits in 1000 draws")

    @property
    def dt(self) -> float:
        """Simulated seconds per env step (MuJoCo timestep x n_substeps); 1 / dt is the control rate."""
        return float(self.model.opt.timestep) * self.n_substeps

    @property
    def configuration(self) -> tuple[str, int]:
        """(split, index) of the configuration of the current episode."""
        return self._split, self._index

    # ------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode on configuration ``options["index"]`` of ``options["split"]``.

        Without an index, one is drawn from the split with the env's seeded generator, so
        ``reset(seed=s)`` alone is reproducible. ``options["config"]``: an explicit configuration vector
        instead (a layout outside the pool, e.g. a mirrored one); info's split is then "custom".
        """
        super().reset(seed=seed)
        options = dict(options or {})
        if "config" in options:
            return self._start(np.asarray(options["config"], dtype=np.float64), "custom", -1)
        split = options.get("split", "train")
        if split not in SPLITS:
            raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
        index = options.get("index")
        if index is None:
            index = int(self.np_random.integers(SPLIT_SIZE))
        if not 0 <= int(index) < SPLIT_SIZE:
            raise ValueError(f"index must be in [0, {SPLIT_SIZE}), got {index}")
        return self._start(self.config_pool()[split][int(index)], split, int(index))

    def _start(self, config: np.ndarray, split: str, index: int):
        self._split, self._index = split, index
        self._config = config
        mujoco.mj_resetData(self.model, self.data)
        self._goal = np.asarray(self._apply_config(self._config), dtype=np.float64)
        mujoco.mj_forward(self.model, self.data)
        self._t = 0
        self._unstable = False
        obs = self._get_obs()
        info = {"split": split, "index": self._index, "is_success": bool(self.success(obs["achieved_goal"], self._goal))}
        return obs, info

    def step(self, action):
        action = np.asarray(action, dtype=np.float64).reshape(self.action_space.shape)
        if not np.all(np.isfinite(action)):
            raise ValueError(f"non-finite action {action}")
        action = np.clip(action, self.action_space.low, self.action_space.high)
        self._set_action(action)
        self._simulate()
        self._check_stability()
        self._t += 1
        obs = self._get_obs()
        success = bool(self.success(obs["achieved_goal"], self._goal))
        info = {"is_success": success, "unstable": self._unstable}
        reward = 0.0 if success else -1.0  # == compute_reward(), without a second distance computation
        return obs, reward, False, self._t >= self.horizon, info

    def compute_reward(self, achieved_goal, desired_goal, info) -> np.ndarray | float:
        """Sparse reward: 0 on success, -1 otherwise (vectorised over leading axes)."""
        r = self.success(achieved_goal, desired_goal).astype(np.float64) - 1.0
        return r if np.ndim(r) else float(r)

    def _get_obs(self) -> dict[str, np.ndarray]:
        return {
            "observation": np.asarray(self._observation(), dtype=np.float64).copy(),
            "achieved_goal": np.asarray(self._achieved_goal(), dtype=np.float64).copy(),
            "desired_goal": self._goal.copy(),
        }

    def _check_stability(self) -> None:
        """Mark the episode unstable after a MuJoCo blow-up (it may silently reset the sim).

        MuJoCo itself checks qpos/qvel/qacc for NaN, inf and huge values each step and counts a
        warning before resetting, so reading the three counters (views kept per MjData) suffices.
        """
        if self._warn_data is not self.data:
            self._warn_data = self.data
            self._warn_stats = [self.data.warning[int(w)] for w in _BLOWUP_WARNINGS]
        if any(w.number for w in self._warn_stats):
            self._unstable = True

    # ------------------------------------------------------------ state I/O
    def get_state(self) -> np.ndarray:
        """Full integration state (mj_getState, mjSTATE_INTEGRATION): enough to continue exactly."""
        state = np.empty(mujoco.mj_stateSize(self.model, STATE_SPEC))
        mujoco.mj_getState(self.model, self.data, state, STATE_SPEC)
        return state

    def set_state(self, state: np.ndarray) -> None:
        mujoco.mj_setState(self.model, self.data, np.asarray(state, dtype=np.float64), STATE_SPEC)
        mujoco.mj_forward(self.model, self.data)

    # ------------------------------------------------------------ rendering
    def render(self) -> np.ndarray | None:
        """RGB array of the scene with the goal (red) and any ``render_markers`` drawn as spheres
        (``(position, rgba)`` or ``(position, rgba, radius)``)."""
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, self.height, self.width)
        cam = mujoco.MjvCamera()
        for key, value in self._camera().items():
            setattr(cam, key, value)
        hidden = self._arm_geoms if self.render_hide_arm else np.zeros(0, dtype=int)
        alpha = self.model.geom_rgba[hidden, 3].copy()
        self.model.geom_rgba[hidden, 3] = 0.0
        try:
            self._renderer.update_scene(self.data, camera=cam)
        finally:
            self.model.geom_rgba[hidden, 3] = alpha
        markers = [(p, (1.0, 0.1, 0.1, 0.8)) for p in self._goal_markers()] + list(self.render_markers)
        scene = self._renderer.scene
        for pos, rgba, *radius in markers:  # (position, rgba[, radius in m, default 1.5 cm])
            if scene.ngeom >= scene.maxgeom:
                break
            mujoco.mjv_initGeom(
                scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_SPHERE, np.array([radius[0] if radius else 0.015, 0, 0]),
                np.asarray(pos, dtype=np.float64), np.eye(3).flatten(), np.asarray(rgba, dtype=np.float32),
            )
            scene.ngeom += 1
        return self._renderer.render()

    def project(self, points: np.ndarray) -> np.ndarray:
        """Pixel coordinates (u to the right, v down) of world points in the image of the last render(): a
        picture can label what it drew. The scene holds two eye cameras a pupil distance apart; a mono
        image is seen from their midpoint."""
        if self._renderer is None:
            raise RuntimeError("project() needs a render() first")
        left, right_eye = self._renderer.scene.camera[0], self._renderer.scene.camera[1]
        pos = (np.asarray(left.pos) + np.asarray(right_eye.pos)) / 2
        fwd, up = np.asarray(left.forward), np.asarray(left.up)
        right = np.cross(fwd, up)
        d = np.atleast_2d(np.asarray(points, dtype=np.float64)) - pos
        depth = d @ fwd
        x, y = left.frustum_near * (d @ right) / depth, left.frustum_near * (d @ up) / depth
        half_h = (left.frustum_top - left.frustum_bottom) / 2
        half_w = half_h * self.width / self.height
        return np.stack([(x + half_w) / (2 * half_w) * self.width, (left.frustum_top - y) / (2 * half_h) * self.height], -1)

    @functools.cached_property
    def _arm_geoms(self) -> np.ndarray:
        """Geoms that ``render_hide_arm`` hides: the robot's, fingers included (bodies named ``robot0:...``);
        a picture marks where the gripper starts instead."""
        names = [mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, int(b)) or "" for b in self.model.geom_bodyid]
        return np.array([i for i, n in enumerate(names) if n.startswith("robot0:")], dtype=int)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None  # GL contexts do not pickle; recreated on demand
        state["_warn_data"], state["_warn_stats"] = None, []  # views into MjData, rebuilt on demand
        return state


_POOLS: dict[tuple[type, Hashable], dict[str, np.ndarray]] = {}
#: rounded layouts of the valid and test configurations, per pool (see sample_training_config)
_HELD_OUT: dict[tuple[type, Hashable], set[bytes]] = {}


def _draw_pool(env: PearGoalEnv) -> dict[str, np.ndarray]:
    """Draw POOL_SIZE distinct configurations (rounded to 1e-6) and split them by a fixed permutation."""
    name = env.name
    rng = np.random.default_rng(_name_seed(name, "pool"))
    seen: set[bytes] = set()
    configs: list[np.ndarray] = []
    attempts = 0
    while len(configs) < POOL_SIZE:
        attempts += 1
        if attempts > 100 * POOL_SIZE:
            raise RuntimeError(f"{name}: could not draw {POOL_SIZE} distinct configurations")
        cfg = np.asarray(env._sample_config(rng), dtype=np.float64)
        key = np.round(cfg, 6).tobytes()
        if key not in seen:
            seen.add(key)
            configs.append(cfg)
    pool = np.stack(configs)
    perm = np.random.default_rng(_name_seed(name, "split")).permutation(POOL_SIZE)
    return {s: pool[perm[i * SPLIT_SIZE:(i + 1) * SPLIT_SIZE]] for i, s in enumerate(SPLITS)}
