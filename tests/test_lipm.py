"""Preview matrices of Sec. II."""

import numpy as np
import pytest

from walksim.planning.lipm import Lipm, preview_by_recursion


@pytest.mark.parametrize("T,N,h", [(0.1, 15, 0.26), (0.05, 30, 0.8), (0.2, 7, 0.26)])
def test_closed_forms_equal_recursion(T, N, h):
    """The closed forms of P_zs, P_zu, P_ps, P_pu, P_vs, P_vu equal the recursion to 1e-12."""
    lipm = Lipm(T=T, N=N, com_height=h)
    rows = {
        "z": lipm.C_z,
        "p": np.array([1.0, 0.0, 0.0]),
        "v": np.array([0.0, 1.0, 0.0]),
    }
    for name, row in rows.items():
        P_s, P_u = preview_by_recursion(lipm, row)
        np.testing.assert_allclose(getattr(lipm, f"P_{name}s"), P_s, rtol=0, atol=1e-12)
        np.testing.assert_allclose(getattr(lipm, f"P_{name}u"), P_u, rtol=0, atol=1e-12)


def test_step_matches_preview():
    """Integrating the jerks one period at a time reproduces Z = P_zs c + P_zu U."""
    lipm = Lipm()
    rng = np.random.default_rng(0)
    state = rng.normal(size=3)
    jerks = rng.normal(size=lipm.N)
    zmps = []
    s = state.copy()
    for u in jerks:
        s = lipm.step(s, u)
        zmps.append(lipm.zmp(s))
    np.testing.assert_allclose(zmps, lipm.P_zs @ state + lipm.P_zu @ jerks, atol=1e-12)


@pytest.mark.parametrize("first_period", [0.1, 0.07, 0.02, 0.001])
def test_shortened_first_period_matches_integration(first_period):
    """With a shortened first period, Z = P_zs c + P_zu U and the CoM position and velocity rows
    equal integrating the first jerk over first_period and the others over T (1e-12)."""
    from walksim.planning.lipm import transition

    lipm = Lipm(first_period=first_period)
    rng = np.random.default_rng(1)
    state = rng.normal(size=3)
    jerks = rng.normal(size=lipm.N)
    s, rows = state.copy(), []
    for n, u in enumerate(jerks):
        A, B = transition(first_period if n == 0 else lipm.T)
        s = A @ s + B * u
        rows.append(s.copy())
    rows = np.array(rows)
    np.testing.assert_allclose(rows @ lipm.C_z, lipm.P_zs @ state + lipm.P_zu @ jerks, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rows[:, 0], lipm.P_ps @ state + lipm.P_pu @ jerks, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rows[:, 1], lipm.P_vs @ state + lipm.P_vu @ jerks, rtol=0, atol=1e-12)
    # The controller's propagate (both axes at once) lands on the same samples, and between two
    # samples on the transition over the partial period.
    from walksim.planning.lipm import propagate

    both = np.column_stack([state, -state])
    both_jerks = np.column_stack([jerks, -jerks])
    for n in range(lipm.N):
        t = first_period + n * lipm.T
        np.testing.assert_allclose(propagate(both, both_jerks, first_period, lipm.T, t)[:, 0], rows[n], atol=1e-12)
    A, B = transition(0.4 * lipm.T)
    middle = A @ rows[1] + B * jerks[2]
    np.testing.assert_allclose(propagate(both, both_jerks, first_period, lipm.T, first_period + 1.4 * lipm.T)[:, 1],
                               -middle, atol=1e-12)
