"""RAPS (Dalal et al. 2021): the policy picks a hand-designed primitive and its arguments; a closed-loop
controller runs it on the underlying PEAR goal env.

:class:`PrimitiveEnv` wraps a goal env so that one ``step`` executes one parameterised primitive. The
action is continuous, as in RAPS: one score per primitive (the argmax picks it) followed by the
arguments of every primitive (each reads only its own slice), all in [-1, 1]. Any agent of the goal-env
contract trains on it unchanged; the ``raps`` preset is the flat SAC (+HER) agent over it.

Primitives (the finger command of ``open`` / ``close`` persists, so a closed gripper keeps squeezing
while it moves):

- pick, bin, hollow: ``move_to(x, y, z)`` (absolute, scaled to the env's ``gripper_workspace()``),
  ``move_by(dx, dy, dz)`` (relative, up to ``MOVE_BY`` m per axis), ``open``, ``close``;
- maze: ``move_to(x, y)`` (scaled to the free workspace ``bounds``), ``move_by(dx, dy)``;
- kitchen: ``move_by(dx, dy, dz)`` of the end effector at its current orientation (damped least squares
  on the site Jacobian, gravity feed-forward), ``rotate(θ)`` of the wrist joint (up to π/2), ``open``,
  ``close``. The kitchen's 9-d joint-velocity action has no absolute end-effector target to scale to.

A primitive runs for ``max_steps`` env steps (default: the env's ``c``, what PEAR's low level gets per
subgoal), its controller tracking the target (and holding it once there) all the while; a fixed duration,
as in RAPS, so that a call that has arrived, stalled against a wall or closed on nothing early does not
hand back a decision after one step (the episode would become a long chain of tiny decisions). The
episode is the underlying one split into primitive calls: ``horizon`` = ceil(underlying horizon /
max_steps) calls (maze 15, pick 7, bin 8, hollow 10, kitchen 15), and it truncates when the underlying
env does, its step budget used up (a call running into the limit is cut short). ``info["env_steps"]`` is
the number of env steps a call took (the trainer counts those).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from pear.errors import UsageError

#: largest relative move per axis (m) and wrist turn (rad)
MOVE_BY = 0.15
ROTATE = np.pi / 2


@dataclass(frozen=True)
class Primitive:
    name: str
    n_args: int


def _toward(p: np.ndarray, target: np.ndarray, scale: float) -> np.ndarray:
    """Position action that puts the mocap on the target when in reach, else moves straight at it full speed."""
    v = (target - p) / scale
    return v / max(1.0, float(np.max(np.abs(v))))


def _go_to_target(name: str, args: np.ndarray, p: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Target of ``move_to`` (args scaled into the box [low, high]) or ``move_by`` (p moved by up to MOVE_BY
    per axis, kept in the box): the go-to primitives Fetch and the maze share."""
    if name == "move_to":
        return low + (args + 1.0) * 0.5 * (high - low)
    return np.clip(p + MOVE_BY * args, low, high)


class _FetchPrimitives:
    """Go-to (absolute or relative) and gripper primitives over Fetch's mocap control."""

    primitives = (Primitive("move_to", 3), Primitive("move_by", 3), Primitive("open", 0), Primitive("close", 0))

    def __init__(self, env: Any) -> None:
        self.env = env
        self.low, self.high = env.gripper_workspace()

    def reset(self) -> None:
        self.grip = 1.0  # the robot starts with the open-gripper command

    def begin(self, name: str, args: np.ndarray) -> None:
        p = self.env.gripper_position()
        if name in ("move_to", "move_by"):
            self.target = _go_to_target(name, args, p, self.low, self.high)
        else:
            self.target, self.grip = p, (1.0 if name == "open" else -1.0)

    def action(self) -> np.ndarray:
        return np.append(_toward(self.env.gripper_position(), self.target, self.env.action_scale), self.grip)


class _MazePrimitives:
    """Go-to in the plane (absolute or relative) for the maze's gripper."""

    primitives = (Primitive("move_to", 2), Primitive("move_by", 2))

    def __init__(self, env: Any) -> None:
        self.env = env
        self.low, self.high = (np.asarray(b, np.float64) for b in env.bounds)

    def reset(self) -> None:
        pass

    def begin(self, name: str, args: np.ndarray) -> None:
        self.target = _go_to_target(name, args, self.env.gripper_pos()[:2], self.low, self.high)

    def action(self) -> np.ndarray:
        return np.append(_toward(self.env.gripper_pos()[:2], self.target, self.env.action_scale), [0.0, 0.0])


class _KitchenPrimitives:
    """End-effector moves (site Jacobian), a wrist turn and gripper primitives over joint velocities."""

    primitives = (Primitive("move_by", 3), Primitive("rotate", 1), Primitive("open", 0), Primitive("close", 0))
    site = "end_effector"
    #: Cartesian gain (1/s), speed cap (m/s), orientation gain (1/s), joint gain (1/s), DLS damping
    pos_gain, max_speed, rot_gain, joint_gain, damping = 6.0, 0.6, 4.0, 10.0, 0.05

    def __init__(self, env: Any) -> None:
        self.env = env
        self.limits = env.robot_joint_limits()

    def reset(self) -> None:
        self.grip = 1.0

    def begin(self, name: str, args: np.ndarray) -> None:
        self.name = name
        self.q_hold = self.env.robot_qpos()
        pos, self.rot0 = self.env.site_pose(self.site)
        if name == "move_by":
            self.target = pos + MOVE_BY * args
        elif name == "rotate":
            self.q_hold[6] = np.clip(self.q_hold[6] + ROTATE * args[0], *self.limits[6])
        else:
            self.grip = 1.0 if name == "open" else -1.0

    def action(self) -> np.ndarray:
        env = self.env
        q = env.robot_qpos()
        if self.name == "move_by":
            pos, rot = env.site_pose(self.site)
            v = self.pos_gain * (self.target - pos)
            v *= min(1.0, self.max_speed / max(float(np.linalg.norm(v)), 1e-9))
            # small-angle orientation error that brings the site frame back to rot0
            w = self.rot_gain * 0.5 * np.cross(rot, self.rot0, axis=0).sum(axis=1)
            jacp, jacr = env.site_jacobian(self.site)
            jac = np.vstack([jacp[:, :7], jacr[:, :7]])
            qdot = jac.T @ np.linalg.solve(jac @ jac.T + self.damping ** 2 * np.eye(6), np.concatenate([v, w]))
        else:
            qdot = self.joint_gain * (self.q_hold[:7] - q[:7])
        action = np.empty(9)
        action[:7] = qdot / env.max_joint_speed + env.hold_action()[:7]
        action[7:] = self.grip
        return np.clip(action, -1.0, 1.0)


def _primitive_set(env: Any):
    """The primitive set of an env, by the public facts it offers; UsageError where RAPS has none."""
    if hasattr(env, "gripper_workspace"):
        return _FetchPrimitives(env)
    if hasattr(env, "wall_grid"):
        return _MazePrimitives(env)
    if hasattr(env, "site_jacobian"):
        return _KitchenPrimitives(env)
    raise UsageError(f"raps: no primitives for env {getattr(env, 'name', type(env).__name__)!r} (RAPS has "
                     "no rope version); primitives exist for pick, bin, hollow, maze and kitchen")


class PrimitiveEnv(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """A goal env whose step is one parameterised primitive (see the module docstring)."""

    def __init__(self, env: gym.Env, max_steps: int | None = None) -> None:
        gym.utils.RecordConstructorArgs.__init__(self, max_steps=max_steps)  # env.spec can recreate it
        gym.Wrapper.__init__(self, env)
        base = env.unwrapped
        self.prims = _primitive_set(base)
        self.primitives: tuple[Primitive, ...] = self.prims.primitives
        n = len(self.primitives)
        offsets = np.cumsum([n] + [p.n_args for p in self.primitives])
        self._args = [slice(int(a), int(b)) for a, b in zip(offsets[:-1], offsets[1:])]
        self.action_space = spaces.Box(-1.0, 1.0, shape=(int(offsets[-1]),), dtype=np.float32)
        self.max_steps = int(max_steps or base.c)
        if self.max_steps < 1:
            raise UsageError(f"max_steps must be at least 1, got {max_steps}")
        self.name, self.delta = base.name, base.delta
        self.horizon = -(-int(base.horizon) // self.max_steps)
        #: primitive calls per decision (a primitive is the unit of control here)
        self.c = 1
        if isinstance(self.prims, _MazePrimitives) and hasattr(base, "reflect"):
            self.reflect = self._reflect_planar  # augment=reflect/dihedral: every argument is a planar xy

    def _reflect_planar(self, obs: np.ndarray, goals: list[np.ndarray], action: np.ndarray | None,
                        flip: np.ndarray) -> tuple[np.ndarray, list[np.ndarray], np.ndarray | None]:
        """The underlying maze's ``reflect`` for observations and goals; the primitive actions' arguments
        (``move_to``'s point, scaled into bounds symmetric about the grid's centre, and ``move_by``'s
        displacement) are mapped as planar vectors, the scores kept."""
        obs, goals, _ = self.env.unwrapped.reflect(obs, goals, None, flip)
        if action is None:
            return obs, goals, None
        action = np.array(action)
        for sl in self._args:
            self.env.unwrapped.map_vectors(action[:, sl], flip)  # a view: mapped in place
        return obs, goals, action

    def decode(self, action: np.ndarray) -> tuple[Primitive, np.ndarray]:
        """(primitive, its arguments) of an action: argmax of the scores, then that primitive's slice."""
        k = int(np.argmax(action[:len(self.primitives)]))
        return self.primitives[k], np.asarray(action[self._args[k]], np.float64)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self.prims.reset()
        return obs, info

    def step(self, action):
        action = np.asarray(action, dtype=np.float64).reshape(self.action_space.shape)
        if not np.all(np.isfinite(action)):
            raise ValueError(f"non-finite action {action}")
        prim, args = self.decode(np.clip(action, -1.0, 1.0))
        self.prims.begin(prim.name, args)
        unstable = False
        for n in range(1, self.max_steps + 1):
            obs, reward, terminated, truncated, info = self.env.step(self.prims.action())
            unstable = unstable or bool(info.get("unstable", False))
            if terminated or truncated:
                break
        return obs, reward, terminated, truncated, {**info, "unstable": unstable, "env_steps": n,
                                                    "primitive": prim.name}

    # the goal-env contract, as the underlying env's
    def compute_reward(self, achieved_goal, desired_goal, info):
        return self.env.unwrapped.compute_reward(achieved_goal, desired_goal, info)

    def success(self, achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
        return self.env.unwrapped.success(achieved, desired)

    def goal_distance(self, achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
        return self.env.unwrapped.goal_distance(achieved, desired)
