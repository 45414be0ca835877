"""Scripted experts for the Fetch tasks (pick, bin, hollow): small deterministic state machines.

Each reads the gripper position p and the object reference point o from the first six entries of the
observation (present in both observation modes), and a few privileged facts through the env's public
methods (finger opening, bin and plate geometry). Motion is a saturated proportional controller that
puts the mocap on the target when it is within reach, so the arm moves at near-full speed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: action per metre of position error (1 / Fetch's 0.05 m action scale: the mocap lands on the target)
GAIN = 1.0 / 0.05
#: position error under which a waypoint counts as reached
TOL = 0.006
#: env steps the fingers get to close on the object
CLOSE_STEPS = 3
#: per-finger opening while approaching a block (block half-width 0.025 plus clearance)
BLOCK_OPEN = 0.04
#: the grip site must be this far above the block top for the fingertips to clear it
FINGER_BELOW_GRIP = 0.0185


def _move(p: np.ndarray, target: np.ndarray, grip: float) -> np.ndarray:
    a = np.clip((np.asarray(target) - p) * GAIN, -1.0, 1.0)
    return np.append(a, np.clip(grip, -1.0, 1.0))


class _FetchExpert:
    """Common reset and helpers; subclasses implement ``_act(p, o)``."""

    def reset(self, env: Any, obs: dict[str, np.ndarray]) -> None:
        self.env = env
        self.goal = np.asarray(obs["desired_goal"], dtype=np.float64).copy()
        self.phase = "reach"
        self.count = 0

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        x = np.asarray(obs["observation"], dtype=np.float64)
        return self._act(x[0:3], x[3:6])

    def _act(self, p: np.ndarray, o: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _open_to(self, per_finger: float) -> float:
        """Finger action that drives each finger to ``per_finger`` (the action is relative to it)."""
        return per_finger - self.env.finger_opening() / 2.0

    def _reach_and_grasp(self, p: np.ndarray, grasp: np.ndarray, clearance: float, opening: float) -> np.ndarray | None:
        """Go above ``grasp``, descend onto it with the fingers at ``opening``, close; None once held."""
        if self.phase == "reach":
            xy_err = np.linalg.norm(grasp[:2] - p[:2])
            target = grasp + np.array([0.0, 0.0, clearance if xy_err > TOL else 0.0])
            if xy_err <= TOL and abs(grasp[2] - p[2]) <= TOL:
                self.phase, self.count = "close", 0
            else:
                return _move(p, target, self._open_to(opening))
        if self.phase == "close":
            self.count += 1
            if self.count > CLOSE_STEPS:
                self.phase = "carry"
            else:
                return _move(p, grasp, -1.0)
        return None

    def _release_and_retreat(self, p: np.ndarray, release_grip: float, retreat_grip: float) -> np.ndarray:
        """Hold still with the fingers at ``release_grip`` for 3 steps, then rise 6 cm (phase "release" on)."""
        if self.phase == "release":
            self.count += 1
            if self.count <= 2:
                return _move(p, p, release_grip)
            self.phase, self.retreat = "retreat", p + np.array([0.0, 0.0, 0.06])
        return _move(p, self.retreat, retreat_grip)


class PickExpert(_FetchExpert):
    """Grasp the block at its centre, carry it to the goal and hold it there."""

    def _act(self, p: np.ndarray, o: np.ndarray) -> np.ndarray:
        a = self._reach_and_grasp(p, o, clearance=0.025 + FINGER_BELOW_GRIP + 0.01, opening=BLOCK_OPEN)
        if a is not None:
            return a
        return _move(p, p + (self.goal - o), -1.0)


class BinExpert(_FetchExpert):
    """Grasp the block, lift it above the rim, carry it over the bin, release it and back off."""

    def reset(self, env: Any, obs: dict[str, np.ndarray]) -> None:
        super().reset(env, obs)
        self.bin = env.bin_geometry()
        #: block centre height for carrying: the block's bottom just clears the rim
        self.carry_z = self.bin["rim_z"] + 0.025 + 0.008

    def _act(self, p: np.ndarray, o: np.ndarray) -> np.ndarray:
        a = self._reach_and_grasp(p, o, clearance=0.025 + FINGER_BELOW_GRIP + 0.01, opening=BLOCK_OPEN)
        if a is not None:
            return a
        above = np.array([self.bin["x"], self.bin["y"], self.carry_z])
        if self.phase == "carry":
            if np.linalg.norm((above - o)[:2]) < TOL and abs(above[2] - o[2]) < 0.01:
                self.phase, self.count = "release", 0
            else:
                if o[2] < self.carry_z - 0.01:  # lift before moving sideways so the block clears the rim
                    above = np.array([o[0], o[1], self.carry_z])
                return _move(p, p + (above - o), -1.0)
        return self._release_and_retreat(p, release_grip=1.0, retreat_grip=1.0)


class HollowExpert(_FetchExpert):
    """Grasp the plate's -y bar, lift it above the peg, align the hole, lower it, let go, back off."""

    def reset(self, env: Any, obs: dict[str, np.ndarray]) -> None:
        super().reset(env, obs)
        self.geo = env.plate_geometry()
        t = self.geo["half_thickness"]
        #: plate-top height for carrying: the plate's bottom clears the peg top
        self.carry_z = self.geo["peg_top_z"] + 2 * t + 0.01
        #: per-finger opening while approaching: clears the bar, stays out of the opposite bar
        self.approach_open = 0.025
        self.bar_half = (self.geo["half"] - self.geo["hole_half"]) / 2

    def _act(self, p: np.ndarray, o: np.ndarray) -> np.ndarray:
        # grip site slightly above the plate top: the fingertips stay clear of the table
        grasp = o + np.array([0.0, -self.geo["bar_offset"], 0.003])
        a = self._reach_and_grasp(p, grasp, clearance=FINGER_BELOW_GRIP + 0.012, opening=self.approach_open)
        if a is not None:
            return a
        above = np.array([self.geo["peg_x"], self.geo["peg_y"], self.carry_z])
        if self.phase == "carry":
            if np.linalg.norm((above - o)[:2]) < 0.003 and abs(above[2] - o[2]) < 0.01:
                self.phase = "lower"
            else:
                if o[2] < self.carry_z - 0.005:  # lift first: the plate must pass over the peg top
                    above = np.array([o[0], o[1], self.carry_z])
                return _move(p, p + (above - o), -1.0)
        if self.phase == "lower":
            if o[2] <= self.goal[2] + 0.004:
                self.phase, self.count = "release", 0
            else:
                return _move(p, p + (self.goal - o), -1.0)
        return self._release_and_retreat(p, release_grip=self._open_to(self.bar_half + 0.003), retreat_grip=0.0)
