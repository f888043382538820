"""Swing-foot trajectories: lift, carry and land flat on the latest planned footstep."""

from __future__ import annotations

import numpy as np

from ..planning.footsteps import Timeline
from ..planning.timing import peak_slope


def min_jerk(s: float) -> float:
    """Minimum-jerk profile 10 s^3 - 15 s^4 + 6 s^5 on s in [0, 1] (zero velocity and
    acceleration at both ends; peak slope 1.875 at s = 1/2)."""
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10 - 15 * s + 6 * s * s)


def cubic(s: float) -> float:
    """Cubic profile 3 s^2 - 2 s^3 on s in [0, 1] (zero velocity at both ends, an acceleration
    step at each; peak slope 1.5 at s = 1/2, against the minimum jerk's 1.875)."""
    s = min(max(s, 0.0), 1.0)
    return s * s * (3 - 2 * s)


_PROFILES = {"min_jerk": min_jerk, "cubic": cubic}  # by name (``sim.swing_profile``); a KeyError otherwise


def step_profiles(reference_xy: np.ndarray, timeline: Timeline, T: float, sole_speed: float) -> tuple[str, ...]:
    """Per step (n_steps,): ``min_jerk``, or ``cubic`` where its reference swing would peak above
    ``sole_speed`` [m/s] (the servos' bound, ``control.sole_speed``) with the minimum jerk: the
    swing of step m goes from the same sole's reference m - 2 to its reference m (x, y [m] in the
    world, (n_steps, 2)) over the nominal ``timeline`` (``Timeline.swing_samples``; T [s] a
    sample). Decided from the references, so a push does not change a step's
    profile. Steps 0 and 1 (the initial stance) keep the minimum jerk."""
    profiles = []
    for m in range(len(reference_xy)):
        cubic_needed = False
        if m >= 2:
            lift, land = timeline.swing_samples(m)
            duration = (land - lift) * T
            distance = float(np.hypot(*(reference_xy[m] - reference_xy[m - 2])))
            cubic_needed = peak_slope("min_jerk", 0.0) * distance / duration > sole_speed
        profiles.append("cubic" if cubic_needed else "min_jerk")
    return tuple(profiles)


def swing_pose(start_xy: np.ndarray, start_yaw: float, target_xy: np.ndarray, target_yaw: float,
               s: float, height: float, descent: float = 0.0, s_height: float | None = None,
               profile: str = "min_jerk") -> tuple[np.ndarray, float]:
    """Sole position (3,) in the world [m] and yaw [rad] at swing fraction s in [0, 1].

    Horizontal motion and yaw follow ``profile`` (``min_jerk`` or ``cubic``) from the lift-off pose to the target;
    the height is ``height * 16 s^2 (1 - s)^2 + descent * s^2 (1 - s)``: zero vertical velocity
    at lift-off, and at landing ``descent`` [m] per unit of s downwards (0: a tangential landing,
    whose time a sole a millimetre low moves by tens of ms), so the sole lands flat on the target.
    ``s_height`` (default s): the fraction the height follows, where it runs behind s.
    """
    (x0, y0), (x1, y1) = np.asarray(start_xy).tolist(), np.asarray(target_xy).tolist()
    x, y, z, yaw = swing_values(x0, y0, float(start_yaw), x1, y1, float(target_yaw), s, height, descent, s_height,
                                 profile)
    return np.array([x, y, z]), yaw


def swing_target(start_pose: np.ndarray, target_pose: np.ndarray, s: float, height: float, descent: float = 0.0,
                 s_height: float | None = None, profile: str = "min_jerk") -> np.ndarray:
    """``swing_pose`` from the lift-off pose to the target, each (3,) x, y [m], yaw [rad] in the
    world, as one (4,) x, y, z [m], yaw [rad] (the IK's target of the sole)."""
    x0, y0, yaw0 = start_pose.tolist()
    x1, y1, yaw1 = target_pose.tolist()
    return np.array(swing_values(x0, y0, yaw0, x1, y1, yaw1, s, height, descent, s_height, profile))


def swing_values(x0: float, y0: float, yaw0: float, x1: float, y1: float, yaw1: float, s: float, height: float,
                  descent: float, s_height: float | None, profile: str) -> tuple[float, float, float, float]:
    """``swing_pose``'s x, y, z [m] and yaw [rad] on Python floats (the same operations as numpy's
    scalars, at a fraction of their cost)."""
    s = float(s)
    p = _PROFILES[profile](s)
    s = min(max(s if s_height is None else float(s_height), 0.0), 1.0)
    z = height * 16 * s * s * (1 - s) ** 2 + descent * s * s * (1 - s)
    return (1 - p) * x0 + p * x1, (1 - p) * y0 + p * y1, z, (1 - p) * yaw0 + p * yaw1
