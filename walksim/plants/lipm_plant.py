"""The ideal plant: the LIPM itself, integrating the first jerk of each plan, with pushes.

A push adds F / m to the CoM acceleration while it acts; its effect over a period is integrated
exactly (the push's acceleration is not part of the pendulum's state, it ends with the push).
"""

from __future__ import annotations

import numpy as np

from ..planning.lipm import Lipm
from .pushes import Push


class LipmPlant:
    """CoM state (3, 2) = (position, velocity, acceleration) x (x, y) in the world [m, m/s, m/s^2].

    Args:
        lipm: the pendulum (T, h, g).
        mass: the robot's mass [kg] (turns push forces into accelerations).
        pushes: the push schedule.
    """

    def __init__(self, lipm: Lipm, mass: float, pushes: list[Push], state: np.ndarray | None = None):
        self.lipm = lipm
        self.mass = mass
        self.pushes = pushes
        self.state = np.zeros((3, 2)) if state is None else np.array(state, dtype=float)

    def step(self, t: float, jerk: np.ndarray) -> np.ndarray:
        """Advance from time t [s] by one period T under a jerk (2,) [m/s^3]; returns the state."""
        T = self.lipm.T
        new = self.lipm.A @ self.state + np.outer(self.lipm.B, jerk)
        end = t + T
        for push in self.pushes:
            s0, s1 = max(t, push.start), min(end, push.end)
            if s1 <= s0:
                continue
            accel = push.force_in_world[:2] / self.mass
            new[1] += accel * (s1 - s0)
            new[0] += accel * ((end - s0) ** 2 - (end - s1) ** 2) / 2
        self.state = new
        return new

    def capture_point(self) -> np.ndarray:
        """Instantaneous capture point c + c_dot / omega, (2,) in the world [m]."""
        return self.state[0] + self.state[1] / self.lipm.omega
