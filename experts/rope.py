"""The paper's rope poker: push the link farthest from its goal toward its goal, one poke at a time.

Each poke starts just behind that link (on the side away from its goal position) and points at its
goal position. The pusher always travels the env's fixed 0.08; when the link needs less than that,
the poke starts farther behind so that the pusher reaches the link later and stops near its goal
(the paper's "small fixed-length pokes", without overshooting the last few millimetres). On a rope with a
no-op poke (the anchored one), the poker holds still once the rope is within ``stop_within`` of the goal,
as the authors' low level does near its subgoal: an episode is judged at its end.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class RopePoker:
    """Greedy farthest-link poker (paper, appendix "Rope Manipulation Environment")."""

    def __init__(self, margin: float = 0.003, stop_within: float = 0.1) -> None:
        self.margin, self.stop_within = margin, stop_within
        self._env: Any = None

    def reset(self, env: Any, obs: dict[str, np.ndarray]) -> None:
        self._env = env
        geo = env.geometry()
        self._contact = geo["radius"] + geo["pusher_radius"]
        self._length = geo["poke_length"]

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        links = obs["achieved_goal"].reshape(-1, 2)
        goal = obs["desired_goal"].reshape(-1, 2)
        gap = np.linalg.norm(goal - links, axis=1)
        if hasattr(self._env, "noop_action") and np.linalg.norm(goal - links) < self.stop_within:
            return self._env.noop_action()
        m = int(np.argmax(gap))
        direction = (goal[m] - links[m]) / max(gap[m], 1e-9)
        # the pusher starts `back` behind the link centre, touches it after `back - contact` and pushes it
        # for the rest of its fixed travel: length + contact - back = gap
        back = float(np.clip(self._length + self._contact - gap[m], self._contact + self.margin, self._length))
        start = links[m] - back * direction
        return self._env.poke_to_action(start, float(np.arctan2(direction[1], direction[0])))
