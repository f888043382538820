"""The ideal plant: the LIPM itself, integrating the commanded jerk over each period, with pushes.

A push adds F / m to the CoM acceleration while it acts; its effect over a period is integrated
exactly (the push's acceleration is not part of the pendulum's state, it ends with the push). The
ideal plant has no feet: it falls once its capture point is farther than
``fall.capture_point_margin`` outside every foot that the plan puts down over its horizon.
"""

from __future__ import annotations

import numpy as np

from ..planning.footsteps import rotation
from ..planning.lipm import Lipm
from .base import Command, Measurement
from .pushes import Push


def distance_to_box(point: np.ndarray, centre: np.ndarray, yaw: float, box: np.ndarray) -> float:
    """Distance [m] from a point (2,) to a foot box (x_min, x_max, y_min, y_max) placed at
    ``centre`` with ``yaw``; 0 inside."""
    local = rotation(yaw).T @ (point - centre)
    out = np.maximum(np.maximum(box[[0, 2]] - local, local - box[[1, 3]]), 0.0)
    return float(np.linalg.norm(out))


class LipmPlant:
    """CoM state (3, 2) = (position, velocity, acceleration) x (x, y) in the world [m, m/s, m/s^2].

    Args:
        lipm: the pendulum (T, h, g); a command lasts one period T.
        mass: the robot's mass [kg] (turns push forces into accelerations).
        pushes: the push schedule.
        capture_point_margin: [m] the fall criterion (see the module docstring).
        state: the initial state (default: at rest at the origin).
    """

    def __init__(self, lipm: Lipm, mass: float, pushes: list[Push], capture_point_margin: float = np.inf,
                 state: np.ndarray | None = None):
        self.lipm = lipm
        self.mass = mass
        self.pushes = pushes
        self.capture_point_margin = capture_point_margin
        self.timestep = lipm.T
        self.initial_state = np.zeros((3, 2)) if state is None else np.array(state, dtype=float)
        self.state = self.initial_state.copy()
        self.time = 0.0
        self.footholds: list[tuple[np.ndarray, float, np.ndarray]] = []

    def reset(self) -> Measurement:
        self.state, self.time, self.footholds = self.initial_state.copy(), 0.0, []
        return Measurement(0.0, com_state_in_world=self.state.copy())

    def step(self, command: Command, until: float) -> Measurement:
        """One period T from the current time under ``command.com_jerk`` (2,) [m/s^3]."""
        self.integrate(self.time, command.com_jerk)
        self.time = until
        self.footholds = command.footholds_in_world
        return Measurement(until, com_state_in_world=self.state.copy())

    def integrate(self, t: float, jerk: np.ndarray) -> np.ndarray:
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

    def fallen(self) -> str | None:
        if not np.all(np.isfinite(self.state)):
            return "non-finite CoM state"
        if not self.footholds:
            return None
        cp = self.capture_point()
        gap = min(distance_to_box(cp, centre, yaw, box) for centre, yaw, box in self.footholds)
        if gap > self.capture_point_margin:
            return (f"capture point {gap:.3f} m outside every foot of the horizon "
                    f"(limit {self.capture_point_margin:.3f} m): the CoM diverges")
        return None

    def contact(self) -> None:
        return None

    def com_in_world(self) -> np.ndarray:
        """(2,) [m]."""
        return self.state[0].copy()
