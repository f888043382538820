"""Swing-foot trajectories: lift, carry and land flat on the latest planned footstep."""

from __future__ import annotations

import numpy as np


def min_jerk(s: float) -> float:
    """Minimum-jerk profile 10 s^3 - 15 s^4 + 6 s^5 on s in [0, 1] (zero velocity and
    acceleration at both ends)."""
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10 - 15 * s + 6 * s * s)


def swing_pose(start_xy: np.ndarray, start_yaw: float, target_xy: np.ndarray, target_yaw: float,
               s: float, height: float, descent: float = 0.0, s_height: float | None = None) -> tuple[np.ndarray, float]:
    """Sole position (3,) in the world [m] and yaw [rad] at swing fraction s in [0, 1].

    Horizontal motion and yaw follow a minimum-jerk profile from the lift-off pose to the target;
    the height is ``height * 16 s^2 (1 - s)^2 + descent * s^2 (1 - s)``: zero vertical velocity
    at lift-off, and at landing ``descent`` [m] per unit of s downwards (0: a tangential landing,
    whose time a sole a millimetre low moves by tens of ms), so the sole lands flat on the target.
    ``s_height`` (default s): the fraction the height follows, where it runs behind s.
    """
    s = float(s)  # (Python floats: the same operations as numpy's scalars, at a fraction of their cost)
    p = min_jerk(s)
    (x0, y0), (x1, y1) = np.asarray(start_xy).tolist(), np.asarray(target_xy).tolist()
    s = min(max(s if s_height is None else float(s_height), 0.0), 1.0)
    z = height * 16 * s * s * (1 - s) ** 2 + descent * s * s * (1 - s)
    yaw = (1 - p) * float(start_yaw) + p * float(target_yaw)
    return np.array([(1 - p) * x0 + p * x1, (1 - p) * y0 + p * y1, z]), yaw
