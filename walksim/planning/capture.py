"""Push limits of the continuous LIPM with the next step: the yardstick of `scripts/push_limits.py`.

Along one horizontal direction u, the capture point xi = c + c_dot / omega of the pendulum
c_ddot = omega^2 (c - z) + f / m obeys xi_dot = omega (xi - z) + f / (m omega). A push of force f
for D seconds starts at t = 0 with the ZMP held at z (the best a controller can do: the stance
sole's edge along u) until the next sole touches down at t = tau >= D. The pendulum is then
captured if xi(tau) lies inside the next sole (at most its far edge along u): with
xi(0) = xi_0,

    xi(tau) = z + e^(omega tau) (xi_0 - z) + f / (m omega^2) (e^(omega tau) - e^(omega (tau - D))),

so the largest capturable impulse f D is linear in the far edge of the next sole. All positions
[m] along u in the world, times [s], omega [1/s], mass [kg], impulses [N s].
"""

from __future__ import annotations

from math import exp

import numpy as np


def capture_point_at_touchdown(xi_0: float, zmp: float, impulse: float, duration: float, tau: float,
                               mass: float, omega: float) -> float:
    """xi(tau) [m] along u after a push of ``impulse`` [N s] over ``duration`` [s] from t = 0, the
    ZMP held at ``zmp`` [m]; needs duration <= tau."""
    if not 0.0 < duration <= tau:
        raise ValueError(f"the push ({duration} s) must end by the touch-down ({tau} s)")
    force = impulse / duration
    growth = exp(omega * tau)
    return zmp + growth * (xi_0 - zmp) + force / (mass * omega**2) * (growth - exp(omega * (tau - duration)))


def largest_capturable_impulse(xi_0: float, zmp: float, far_edge: float, duration: float, tau: float,
                               mass: float, omega: float) -> float:
    """The impulse [N s] along u for which xi(tau) reaches ``far_edge`` [m] (the next sole's far
    edge along u); 0 if even no push leaves the capture point beyond it. xi(tau) is affine in
    the impulse: its value without a push and its change per N s give the crossing."""
    unpushed = capture_point_at_touchdown(xi_0, zmp, 0.0, duration, tau, mass, omega)
    per_impulse = capture_point_at_touchdown(xi_0, zmp, 1.0, duration, tau, mass, omega) - unpushed
    return max(0.0, (far_edge - unpushed) / per_impulse)


def sole_extent(sole_in_world: np.ndarray, centre_in_sole: np.ndarray, half_size: np.ndarray, u: np.ndarray) -> float:
    """Farthest point [m] along the unit vector u (2,) of a sole rectangle: its frame at
    ``sole_in_world`` (x, y, yaw in the world), its centre at ``centre_in_sole`` (2,) and half
    sizes ``half_size`` (2,) [m] in that frame."""
    c, s = np.cos(sole_in_world[2]), np.sin(sole_in_world[2])
    axes = np.array([[c, s], [-s, c]])  # rows: the sole's x and y axes in the world
    centre = sole_in_world[:2] + axes.T @ centre_in_sole
    return float(u @ centre + abs(u @ axes[0]) * half_size[0] + abs(u @ axes[1]) * half_size[1])
