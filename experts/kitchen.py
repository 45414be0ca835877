"""Scripted Franka kitchen expert: open the microwave door, then turn the bottom burner knob.

End-effector control through the site Jacobian: a 6-d pose error (position, rotation vector) of the
grasp point between the finger pads becomes joint velocities by damped least squares (joints at a
limit are frozen), plus a feed-forward that cancels gravity; the action is that joint velocity in
FrankaKitchen-v1's units (action 1 = 2 rad/s). Each phase moves the target from the phase's start
pose toward its goal pose at a bounded speed, so the controller tracks a short error.

1. microwave: come in front of the vertical handle bar with the hand upside down (that arm posture
   can follow the door's arc), slide the open fingers around the bar, turn the hand 0.8 rad about the
   bar so that one finger sits between bar and door, and pull along the door's arc while pressing the
   bar into that finger (a hook: the pull does not rely on friction, which MuJoCo's soft contacts
   make too weak for a pinch grasp); withdraw along the fingers so the bar slides out between them;
2. bottom burner: come in front of the knob's vertical fin along the knob axis with the fingers open
   around the fin just below its axis, twist the hand about the knob axis so that a finger (held at its open
   limit, so the arm's strength acts, not the weak finger servo) pushes the damped knob to the goal
   angle, withdraw, hold still.

Phases end when their target is reached or after a step budget. Everything the expert knows comes
from public env methods (site poses, Jacobians, joint angles and axes, bias forces).
"""

from __future__ import annotations

from typing import Any

import numpy as np

GRASP_OFFSET = 0.03  # grasp centre between the finger pads, ahead of the end_effector site
PRE_GRASP = 0.12  # stand-off in front of a handle before moving in
DOOR_TARGET = -0.8  # microwave angle to pull toward (goal -0.75, completed within 0.3)
DOOR_DONE = -0.72  # stop pulling here: close enough, and the arm nears the end of its reach
HOOK_TURN = 0.8  # rad about the bar that puts one finger behind it
HOOK_PRESS = 0.02  # m the target is offset to keep the bar pressed into the hooking finger
KNOB_TARGET = -1.0  # knob angle to twist toward (goal -0.88)
KNOB_DONE = -0.85  # stop pushing here: the knob coasts on a little
FIN_GRIP = -0.02  # m from the knob axis along the fin (below it) where the fingers push it
KNOB_PLAY = 1.0  # rad the hand leads the fin by (the fin's play between the open fingers)
OPEN = 0.04  # finger opening (each side) when approaching
AROUND_BAR = 0.035  # finger opening around the 2 cm bar while hooking
#: phases in free space, which ``pace`` speeds up
TRANSIT = frozenset({"door_approach", "knob_approach", "door_unhook", "knob_retreat"})
LIMIT_MARGIN = 0.05  # rad: a joint this close to its limit is not driven further into it


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix about an axis (Rodrigues)."""
    x, y, z = axis / np.linalg.norm(axis)
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * k @ k


def _rotvec(r: np.ndarray) -> np.ndarray:
    """Rotation vector (axis * angle, angle in [0, π]) of a rotation matrix."""
    angle = np.arccos(np.clip((np.trace(r) - 1.0) / 2.0, -1.0, 1.0))
    v = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if angle < 1e-6:
        return 0.5 * v
    if np.pi - angle < 1e-3:  # half turn: r + I = 2 n n^T (either sign of n is right)
        sym = r + np.eye(3)
        axis = sym[:, int(np.argmax(np.linalg.norm(sym, axis=0)))]
        return angle * axis / np.linalg.norm(axis)
    return angle * v / (2.0 * np.sin(angle))


def _gripper_frame(up: np.ndarray, approach: np.ndarray) -> np.ndarray:
    """End-effector rotation with site x along `up` and site z (the approach) along `approach`."""
    z = approach / np.linalg.norm(approach)
    x = up - np.dot(up, z) * z
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


class KitchenExpert:
    """Phase machine over a Jacobian pose controller (see the module docstring)."""

    def __init__(self, pos_gain: float = 6.0, rot_gain: float = 4.0, damping: float = 0.05, pace: float = 1.0,
                 hook_steps: int = 14) -> None:
        """``pace``: how many times faster the hand moves and turns in free space (the approaches, unhooking,
        the retreat; their step budgets shrink with it); ``hook_steps``: the step budget for turning the
        hand behind the handle bar (the turn always runs to it)."""
        if not pace > 0 or hook_steps < 1:
            raise ValueError(f"pace must be > 0 and hook_steps >= 1, got {pace}, {hook_steps}")
        self.pos_gain, self.rot_gain, self.damping, self.pace = pos_gain, rot_gain, damping, pace
        self.hook_steps = hook_steps
        self._env: Any = None

    # ------------------------------------------------------------------ API
    def reset(self, env: Any, obs: dict[str, np.ndarray]) -> None:
        self._env = env
        self._limits = env.robot_joint_limits()[:7]
        self._next("door_approach")

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        self._steps += 1
        target, fingers = getattr(self, f"_{self._phase}")()
        return self._control(*(target if target is not None else self._start), fingers)

    @property
    def phase(self) -> str:
        """The current phase (for logs and tests)."""
        return self._phase

    # ------------------------------------------------------------- helpers
    def _next(self, phase: str) -> None:
        self._phase, self._steps = phase, 0
        self._start = self._grasp_point()
        self._delta: np.ndarray | None = None  # the phase's turn, fixed on first use

    def _over(self, steps: int) -> bool:
        """Whether the phase has used its step budget (``steps`` at pace 1)."""
        return self._steps > steps / self._pace()

    def _pace(self) -> float:
        """The current phase's speed-up: ``pace`` in free space, 1 near the handles (precision there)."""
        return self.pace if self._phase in TRANSIT else 1.0

    def _grasp_point(self) -> tuple[np.ndarray, np.ndarray]:
        pos, rot = self._env.site_pose("end_effector")
        return pos + GRASP_OFFSET * rot[:, 2], rot

    def _reached(self, pos: np.ndarray, rot: np.ndarray, tol: float, rot_tol: float = 0.1) -> bool:
        p, r = self._grasp_point()
        return bool(np.linalg.norm(pos - p) < tol and np.linalg.norm(_rotvec(rot @ r.T)) < rot_tol)

    def _turn_between(self, r0: np.ndarray, rot: np.ndarray) -> np.ndarray:
        """Rotation vector (world) from r0 to rot; a near half turn goes the way the wrist joint allows."""
        delta = _rotvec(rot @ r0.T)
        angle = np.linalg.norm(delta)
        if angle > 2.0:
            # the wrist joint (axis ~ site z) would move by about delta . z; take the long way round
            # if the short way runs it past its limit
            q7 = self._env.robot_qpos()[6]
            along = float(np.dot(delta, r0[:, 2]))
            lo, hi = self._limits[6]
            if not lo + 0.2 < q7 + along < hi - 0.2:
                delta = -delta / angle * (2.0 * np.pi - angle)
        return delta

    def _toward(self, pos: np.ndarray, rot: np.ndarray, speed: float = 0.4, turn: float = 2.2):
        """A pose part of the way from the phase's start pose to (pos, rot), advancing at `speed` m/s
        and `turn` rad/s, and whether it has got there."""
        p0, r0 = self._start
        speed, turn = speed * self._pace(), turn * self._pace()
        if self._delta is None:
            self._delta = self._turn_between(r0, rot)
        angle = np.linalg.norm(self._delta)
        span = max(np.linalg.norm(pos - p0) / speed, angle / turn, 1e-9)
        frac = min(1.0, self._steps * self._env.dt / span)
        step = _rot(self._delta, frac * angle) if angle > 1e-9 else np.eye(3)
        if frac >= 1.0:
            return (pos, rot), True
        return (p0 + frac * (pos - p0), step @ r0), False

    # ------------------------------------------------------------ microwave
    def _door_front(self, turn: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Grasp pose on the handle bar: from the front, hand upside down, turned `turn` about the bar."""
        handle, frame = self._env.site_pose("microhandle_site")
        # handle frame: x from the hinge toward the free edge, y into the microwave, z up (the bar)
        return handle, _rot(frame[:, 2], turn) @ _gripper_frame(-frame[:, 2], frame[:, 1])

    def _door_approach(self):
        pos, rot = self._door_front()
        pre = pos - PRE_GRASP * rot[:, 2]
        target, done = self._toward(pre, rot)
        if (done and self._reached(pre, rot, 0.015)) or self._over(40):
            self._next("door_reach")
        return target, OPEN

    def _door_reach(self):
        pos, rot = self._door_front()
        target, done = self._toward(pos, rot, speed=0.2)
        if (done and self._reached(pos, rot, 0.008)) or self._over(20):
            self._next("door_hook")
        return target, AROUND_BAR

    def _door_hook(self):
        pos, rot = self._door_front(HOOK_TURN)
        target, done = self._toward(pos, rot)
        if (done and self._reached(pos, rot, 0.015, 0.15)) or self._steps > self.hook_steps:
            self._next("door_pull")
        return target, AROUND_BAR

    def _door_pull(self):
        angle = self._env.joint_value("microwave")
        if angle <= DOOR_DONE or self._over(60):
            self._next("door_unhook")
            return None, AROUND_BAR
        anchor, axis = self._env.joint_frame("microwave")
        ahead = _rot(axis, max(DOOR_TARGET - angle, -0.25))
        pos, rot = self._door_front(HOOK_TURN)
        pos, rot = anchor + ahead @ (pos - anchor), ahead @ rot
        # the hooking finger is the one on the door's side of the bar: press the bar into it
        inward = self._env.site_pose("microhandle_site")[1][:, 1]
        finger = rot[:, 1] if np.dot(rot[:, 1], inward) > 0 else -rot[:, 1]
        return (pos - HOOK_PRESS * finger, rot), AROUND_BAR

    def _door_unhook(self):
        # slide the bar out between the open fingers: straight back along the hooked approach axis
        pos, rot = self._door_front(HOOK_TURN)
        out = pos - PRE_GRASP * rot[:, 2]
        target, done = self._toward(out, rot)
        if (done and self._reached(out, rot, 0.03, 0.3)) or self._over(14):
            self._next("knob_approach")
        return target, OPEN

    # -------------------------------------------------------------- burner
    def _knob_front(self) -> tuple[np.ndarray, np.ndarray]:
        """Grasp pose on the knob fin: along the knob axis, fingers across the fin, hand either way up
        (the fin is symmetric), whichever is nearer the hand's current orientation."""
        knob, frame = self._env.site_pose("knob2_site")
        # knob site: x across the fin, y along the fin (up at angle 0), z the knob axis toward the robot
        rot = _gripper_frame(frame[:, 1], -frame[:, 2])
        flipped = _gripper_frame(-frame[:, 1], -frame[:, 2])
        r = self._start[1]
        if np.linalg.norm(_rotvec(flipped @ r.T)) < np.linalg.norm(_rotvec(rot @ r.T)):
            rot = flipped
        # hold the fin off its axis so that the twist pushes on its faces instead of relying on friction
        return knob + FIN_GRIP * frame[:, 1] - 0.015 * rot[:, 2], rot

    def _knob_approach(self):
        pos, rot = self._knob_front()
        pre = pos - PRE_GRASP * rot[:, 2]
        target, done = self._toward(pre, rot)
        if (done and self._reached(pre, rot, 0.015)) or self._over(40):
            self._next("knob_reach")
        return target, OPEN

    def _knob_reach(self):
        pos, rot = self._knob_front()
        target, done = self._toward(pos, rot, speed=0.2)
        if (done and self._reached(pos, rot, 0.006)) or self._over(20):
            self._next("knob_twist")
        return target, OPEN


    def _knob_twist(self):
        angle = self._env.joint_value("knob_Joint_2")
        if angle <= KNOB_DONE or self._over(40):
            self._next("knob_retreat")
            return None, OPEN
        anchor, axis = self._env.joint_frame("knob_Joint_2")
        # the fin sits loose between the open fingers: lead it by the play, push it with a finger held
        # at its open limit (the arm's force, not the weak finger servo, turns the damped knob)
        ahead = _rot(axis, max(KNOB_TARGET - angle, -0.3) - KNOB_PLAY)
        pos, rot = self._knob_front()
        return (anchor + ahead @ (pos - anchor), ahead @ rot), OPEN

    def _knob_retreat(self):
        pos, rot = self._start
        if self._over(12):
            self._next("done")
        return (pos - 0.1 * rot[:, 2], rot), OPEN

    def _done(self):
        return None, OPEN

    # ------------------------------------------------------------- control
    def _control(self, pos: np.ndarray, rot: np.ndarray, fingers: float) -> np.ndarray:
        """Joint-velocity action moving the grasp point toward (pos, rot) and each finger to `fingers` (m)."""
        env = self._env
        p, r = self._grasp_point()
        jacp, jacr = env.site_jacobian("end_effector")
        # the grasp point moves like the site plus the lever arm GRASP_OFFSET * z
        lever = p - env.site_pose("end_effector")[0]
        jacp = jacp - np.cross(lever, jacr.T).T
        jac = np.vstack([jacp[:, :7], jacr[:, :7]])
        v = np.concatenate([self.pos_gain * (pos - p), self.rot_gain * _rotvec(rot @ r.T)])
        top, spin = 0.6 * self._pace(), 2.0 * self._pace()  # at most 0.6 m/s and 2 rad/s at pace 1
        v[:3] *= min(1.0, top / max(np.linalg.norm(v[:3]), 1e-9))
        v[3:] *= min(1.0, spin / max(np.linalg.norm(v[3:]), 1e-9))
        q = env.robot_qpos()[:7]
        # damped least squares; joints at a limit that the solution would push further are frozen
        free = np.ones(7, dtype=bool)
        qdot = np.zeros(7)
        for _ in range(3):
            j = jac[:, free]
            qdot = np.zeros(7)
            qdot[free] = j.T @ np.linalg.solve(j @ j.T + self.damping**2 * np.eye(6), v)
            blocked = ((q < self._limits[:, 0] + LIMIT_MARGIN) & (qdot < 0)) | (
                (q > self._limits[:, 1] - LIMIT_MARGIN) & (qdot > 0))
            if not (blocked & free).any():
                break
            free &= ~blocked
        qdot[~free] = 0.0
        action = np.empty(9)
        action[:7] = qdot / 2.0 + env.hold_action()[:7]  # FrankaKitchen-v1: action 1 = 2 rad/s
        action[7:] = (fingers - env.robot_qpos()[7:]) / (2.0 * env.dt)
        return np.clip(action, -1.0, 1.0)
