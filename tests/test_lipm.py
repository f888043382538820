"""Preview matrices of Sec. II."""

import numpy as np
import pytest

from walksim.lipm import Lipm, preview_by_recursion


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
