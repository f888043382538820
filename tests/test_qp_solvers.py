"""walksim's own QP solvers (dual active set, box) against the KKT conditions and proxsuite."""

import numpy as np
import proxsuite
import pytest

from walksim.qp.activeset import inverse_factor, solve_qp
from walksim.qp.boxqp import solve_box_qp
from walksim.qp.problem import QP
from walksim.qp.solve import Solver


def _random_qp(rng, n, m):
    """A strictly convex QP with a known feasible point, some sides infinite."""
    A = rng.normal(size=(n, n))
    H = A @ A.T + 1e-2 * np.eye(n)
    g = rng.normal(size=n) * 5
    C = rng.normal(size=(m, n))
    x0 = rng.normal(size=n)
    c0 = C @ x0
    l, u = c0 - rng.uniform(0, 1, m), c0 + rng.uniform(0, 1, m)
    l[rng.random(m) < 0.2] = -np.inf
    u[rng.random(m) < 0.2] = np.inf
    lb, ub = x0 - rng.uniform(0, 1, n), x0 + rng.uniform(0, 1, n)
    lb[rng.random(n) < 0.3] = -np.inf
    ub[rng.random(n) < 0.3] = np.inf
    return H, g, C, l, u, lb, ub


def _proxsuite(H, g, C, l, u, lb, ub):
    n, m = len(g), len(C)
    qp = proxsuite.proxqp.dense.QP(n, 0, m, True)
    qp.settings.eps_abs = 1e-11
    qp.settings.eps_rel = 0.0
    qp.settings.verbose = False
    big = 1e20
    qp.init(H, g, None, None, C if m else None, np.maximum(l, -big) if m else None, np.minimum(u, big) if m else None,
            np.maximum(lb, -big), np.minimum(ub, big))
    qp.solve()
    assert qp.results.info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
    return np.array(qp.results.x)


@pytest.mark.parametrize("seed", range(40))
def test_dual_active_set_kkt_and_agreement_with_proxsuite(seed):
    """KKT to round-off (stationarity 1e-9 relative, feasibility 1e-10, complementarity and
    multiplier signs exact) and the same optimum as proxsuite (1e-6)."""
    rng = np.random.default_rng(seed)
    H, g, C, l, u, lb, ub = _random_qp(rng, int(rng.integers(2, 40)), int(rng.integers(0, 40)))
    sol = solve_qp(H, g, C, l, u, lb, ub)
    assert sol.solved, sol.status
    x, y, z = sol.x, sol.y, sol.z
    assert np.abs(H @ x + g + C.T @ y + z).max() < 1e-9 * max(1.0, np.abs(g).max())
    Cx = C @ x
    assert np.all(Cx >= l - 1e-10) and np.all(Cx <= u + 1e-10)
    assert np.all(x >= lb - 1e-10) and np.all(x <= ub + 1e-10)
    # A multiplier is nonzero only on its active side, with the sign of that side.
    assert np.all((y >= 0) | (np.abs(Cx - l) < 1e-9)) and np.all((y <= 0) | (np.abs(Cx - u) < 1e-9))
    assert np.all((z >= 0) | (np.abs(x - lb) < 1e-9)) and np.all((z <= 0) | (np.abs(x - ub) < 1e-9))
    np.testing.assert_allclose(x, _proxsuite(H, g, C, l, u, lb, ub), atol=1e-6 * max(1.0, np.abs(x).max()))
    # Given a factor of H instead of H: the same solution.
    again = solve_qp(np.zeros_like(H), g, C, l, u, lb, ub, factor=inverse_factor(H))
    np.testing.assert_allclose(again.x, x, atol=1e-12 * max(1.0, np.abs(x).max()))


@pytest.mark.parametrize("seed", range(20))
def test_box_solver_equals_dual_active_set(seed):
    """On bound-only problems the own solvers reach the same optimum (1e-9): the box solver on
    the free block, the box solver on the active bounds given H^-1 (cold, and warm-started from a
    random point of the box), and the dual active-set solver; the multipliers given with H^-1
    satisfy stationarity and have the sign of their bound."""
    rng = np.random.default_rng(100 + seed)
    H, g, _, _, _, lb, ub = _random_qp(rng, int(rng.integers(2, 40)), 0)
    box = solve_box_qp(H, g, lb, ub)
    dual = solve_qp(H, g, lb=lb, ub=ub)
    assert box.converged and dual.solved
    scale = max(1.0, np.abs(dual.x).max())
    np.testing.assert_allclose(box.x, dual.x, atol=1e-9 * scale)
    inverse = np.linalg.inv(H)
    start = np.clip(rng.normal(size=len(g)), lb, ub)
    for x0 in (None, start):
        sol = solve_box_qp(H, g, lb, ub, x0, inverse=inverse)
        assert sol.converged
        np.testing.assert_allclose(sol.x, dual.x, atol=1e-9 * scale)
        assert np.abs(H @ sol.x + g + sol.z).max() < 1e-9 * max(1.0, np.abs(g).max())
        assert np.all((sol.z <= 0) | (sol.x >= ub)) and np.all((sol.z >= 0) | (sol.x <= lb))


def test_infeasible_and_not_convex_are_reported():
    H = np.eye(2)
    infeasible = solve_qp(H, np.zeros(2), np.array([[1.0, 0.0]]), np.array([1.0]), np.array([2.0]),
                          np.array([-1.0, -1.0]), np.array([0.5, 1.0]))
    assert infeasible.status == "PRIMAL_INFEASIBLE" and not infeasible.solved
    singular = solve_qp(np.diag([1.0, 0.0]), np.ones(2), lb=-np.ones(2), ub=np.ones(2))
    assert singular.status == "NOT_POSITIVE_DEFINITE"


def test_solver_falls_back_to_proxsuite_and_says_so():
    """A semidefinite QP with a general row: the active-set solver refuses it, proxsuite solves it,
    and the solution records the retry."""
    n = 3
    qp = QP("t", np.diag([1.0, 1.0, 0.0]), np.array([1.0, -1.0, 0.0]), np.array([[0.0, 0.0, 1.0]]),
            np.array([0.0]), np.array([1.0]), -np.ones(n), np.ones(n), np.eye(n), np.zeros(n), np.zeros((0, n)), 1.0,
            eps_abs=1e-9)
    sol = Solver().solve(qp)
    assert sol.found and sol.retried and sol.status == "PROXQP_SOLVED"
    np.testing.assert_allclose(sol.x[:2], [-1.0, 1.0], atol=1e-6)


@pytest.mark.parametrize("seed", range(6))
def test_fixed_qp_solver_on_random_problems_of_the_shape_of_16(seed):
    """``fixedqp.solve_fixed_qp`` on random problems shaped like (16): yawed boxes in Q, two free
    thetas (one whose direction is parallel to a box axis of its sample, where x is not unique
    once its Q is free), random gradients that push ZMPs onto the bounds. Its solution satisfies
    the KKT conditions of H = P^T H_Z P (stationarity 1e-9 scaled, the multipliers' signs, the
    bounds exactly), and its Z and cost equal proxsuite's (Z is unique: H_Z is definite)."""
    from walksim.qp.fixedqp import solve_fixed_qp

    rng = np.random.default_rng(seed)
    N, n_ff = 8, 2
    A = rng.normal(size=(N, N))
    H_axis = A @ A.T + np.eye(N)
    yaw = rng.uniform(-0.6, 0.6, N)
    c, s = np.cos(yaw), np.sin(yaw)
    f = np.zeros((N, 2))
    f[0] = rng.normal(size=2) * 0.05
    axis = seed % 2  # f_1 along the box's x or y axis of sample 1
    f[1] = 0.04 * (np.array([c[1], s[1]]) if axis == 0 else np.array([-s[1], c[1]]))
    ffv = np.full(N, -1)
    ffv[:n_ff] = np.arange(n_ff)
    n = 2 * N + n_ff
    P = np.zeros((2 * N, n))  # Z = P x
    for i in range(N):
        P[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = [[c[i], -s[i]], [s[i], c[i]]]
        if ffv[i] >= 0:
            P[2 * i : 2 * i + 2, 2 * N + ffv[i]] = f[i]
    H_Z = np.kron(H_axis, np.eye(2))
    g_z = rng.normal(size=2 * N) * 3
    across = np.array([-s[1], c[1]]) if axis == 0 else np.array([c[1], s[1]])
    g_z[2:4] = -50.0 * across  # z_1 pressed onto its bound across f_1, free along it
    H, g = P.T @ H_Z @ P, P.T @ g_z
    centre = rng.uniform(-0.05, 0.05, 2 * N)
    lb = np.r_[centre - rng.uniform(0.005, 0.03, 2 * N), np.zeros(n_ff)]
    ub = np.r_[centre + rng.uniform(0.005, 0.03, 2 * N), np.full(n_ff, 0.85)]
    lb[2 + axis], ub[2 + axis] = centre[2 + axis] - 0.2, centre[2 + axis] + 0.2  # along f_1: wide
    reference = _proxsuite(H, g, np.zeros((0, n)), np.zeros(0), np.zeros(0), lb, ub)
    cost = lambda v: 0.5 * v @ H @ v + g @ v
    scale = max(1.0, np.abs(g).max())
    tol = 1e-9 * scale
    # Cold, and warm from inside the box (the thetas free from the start, so that the face where
    # theta_1 and the Q_1 along f_1 are both free, and x is not unique, is met).
    for x0, cold in ((np.zeros(n), True), (lb + rng.uniform(0.2, 0.8, n) * (ub - lb), False)):
        x, z, Z, iterations, ok = solve_fixed_qp(np.linalg.inv(H_axis), g_z, c, s, ffv, f, lb, ub, x0, cold,
                                                 200, 1e-11)
        assert ok, iterations
        assert np.abs(H @ x + g + z).max() < tol
        assert np.all(x >= lb) and np.all(x <= ub)
        at_lb, at_ub = x <= lb, x >= ub
        assert np.all(z[at_lb] <= tol) and np.all(z[at_ub] >= -tol) and np.all(np.abs(z[~(at_lb | at_ub)]) < tol)
        np.testing.assert_allclose(Z, P @ x, atol=1e-12)
        np.testing.assert_allclose(Z, P @ reference, atol=1e-6)
        assert cost(x) <= cost(reference) + 1e-9 * abs(cost(reference))


def test_row_products_over_the_nonzero_columns_are_the_dense_ones_to_the_bit():
    """The dual solver's row products skip the rows' zero entries (``activeset._row_dot``): on
    rows with +0 and -0 entries and vectors with signed zeros, the same bits as the dense sum."""
    from walksim.qp.activeset import _dot, _nonzero_columns, _row_dot

    rng = np.random.default_rng(3)
    C = rng.normal(size=(200, 40)) * (rng.random((200, 40)) < 0.15)
    C[rng.random(C.shape) < 0.3] *= -1.0  # -0.0 entries among the zeros
    cols, nnz = _nonzero_columns(C)
    for trial in range(20):
        v = rng.normal(size=40) * (rng.random(40) < 0.7)
        v[rng.random(40) < 0.2] = -0.0
        for r in range(len(C)):
            dense, sparse = _dot(C[r], v), _row_dot(C, r, cols, nnz, v)
            assert dense == sparse and np.signbit(dense) == np.signbit(sparse), (trial, r)
