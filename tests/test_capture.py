"""The LIPM push limit with the next step (walksim.planning.capture) against the pendulum integrated."""

import numpy as np
import pytest

from walksim.planning.capture import capture_point_at_touchdown, largest_capturable_impulse, sole_extent

MASS, OMEGA = 5.3, np.sqrt(9.81 / 0.26)


def _integrated_capture_point(c0, v0, zmp, impulse, duration, tau, steps=20000):
    """xi(tau) of c_ddot = omega^2 (c - zmp) + f / m by RK4, the force constant over [0, duration]
    and zero after (each a whole number of steps)."""
    x = np.array([c0, v0])
    for t0, t1, force in ((0.0, duration, impulse / duration), (duration, tau, 0.0)):
        def rhs(x):
            return np.array([x[1], OMEGA**2 * (x[0] - zmp) + force / MASS])

        n = int(round(steps * (t1 - t0) / tau))
        h = (t1 - t0) / max(n, 1)
        for _ in range(n):
            k1 = rhs(x)
            k2 = rhs(x + h / 2 * k1)
            k3 = rhs(x + h / 2 * k2)
            k4 = rhs(x + h * k3)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x[0] + x[1] / OMEGA


@pytest.mark.parametrize("c0,v0,zmp,impulse,duration,tau", [
    (0.02, 0.0, 0.038, 2.5, 0.1, 0.2),
    (-0.01, 0.05, 0.03, 1.0, 0.05, 0.3),
    (0.0, -0.1, 0.0, 3.0, 0.1, 0.1),
])
def test_closed_form_capture_point_is_the_integrated_pendulum(c0, v0, zmp, impulse, duration, tau):
    xi_0 = c0 + v0 / OMEGA
    closed = capture_point_at_touchdown(xi_0, zmp, impulse, duration, tau, MASS, OMEGA)
    assert closed == pytest.approx(_integrated_capture_point(c0, v0, zmp, impulse, duration, tau), abs=1e-9)


def test_largest_capturable_impulse_puts_the_capture_point_on_the_far_edge():
    xi_0, zmp, duration, tau = 0.025, 0.038, 0.1, 0.2
    for far_edge in (0.15, 0.21):
        J = largest_capturable_impulse(xi_0, zmp, far_edge, duration, tau, MASS, OMEGA)
        assert capture_point_at_touchdown(xi_0, zmp, J, duration, tau, MASS, OMEGA) == pytest.approx(far_edge, abs=1e-12)
        assert capture_point_at_touchdown(xi_0, zmp, 1.001 * J, duration, tau, MASS, OMEGA) > far_edge
    # a capture point already beyond reach: no push is capturable
    assert largest_capturable_impulse(0.5, zmp, 0.15, duration, tau, MASS, OMEGA) == 0.0
    with pytest.raises(ValueError):
        largest_capturable_impulse(xi_0, zmp, 0.15, 0.3, tau, MASS, OMEGA)


def test_sole_extent_is_the_farthest_corner():
    rng = np.random.default_rng(0)
    for _ in range(50):
        pose = np.r_[rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi)]
        centre, half = rng.uniform(-0.05, 0.05, 2), rng.uniform(0.01, 0.1, 2)
        u = rng.normal(size=2)
        u /= np.linalg.norm(u)
        c, s = np.cos(pose[2]), np.sin(pose[2])
        R = np.array([[c, -s], [s, c]])
        corners = [pose[:2] + R @ (centre + half * np.array(sign)) for sign in ((1, 1), (1, -1), (-1, 1), (-1, -1))]
        assert sole_extent(pose, centre, half, u) == pytest.approx(max(u @ p for p in corners), abs=1e-12)
