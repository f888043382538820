"""The exact penalty of Sec. V-E as a first test: a window in which (20) or (21) keeps every step
on its reference is solved without its foot variables.

Strictly above the bound of Sec. V-E (``xibound``: the dual norm of the multipliers of the hard
constraint dF = 0) the optimum of (20) and (21) has dV = 0 exactly, and its ZMP is the optimum of
the same ZMP constraints with the steps at their reference. On the robot walking unpushed the
bound is a quarter to a half of xi at every re-plan, so most re-plans of ``l1`` and ``linf`` are
that smaller QP (2N variables, the ZMP rows) and a few products, not the full one: its dual
active-set solve adds one constraint per iteration, and the full QP starts with every dV bound
(or linf row) to add. ``screen`` solves the smaller QP with the dual active-set solver, computes
the bound from its solution and, if ``xi`` is above it by ``MARGIN``, returns the full QP's
solution: x with dV = 0 (and w = 0), and the multipliers from its KKT conditions, which hold
exactly there. Otherwise (or where dF = 0 is not feasible, or the small QP is not solved) the
caller solves the full QP.
"""

from __future__ import annotations

import numba
import numpy as np

from ...qp.activeset import dual_solve
from .qp import general_qp
from .window import Z_HI, Z_LO, Z_NEXT_FIXED, Z_PREV_FIXED, Z_YAW

MARGIN = 1.05  # xi must exceed the bound by this factor: near it, the full QP decides
DUAL_TOL = 1e-10  # ``activeset.solve_qp``'s default, as the full solve's


@numba.njit(cache=True)
def reference_feasible(swing, swing_box, zone_table):
    """Whether dF = 0 satisfies the swing step's box (``swing`` >= 0) and the safety zones (13)
    (``xibound.reference_feasible``)."""
    if swing >= 0:
        for a in range(2):
            if not (swing_box[0, a] <= 0.0 <= swing_box[1, a]):
                return False
    for z in range(zone_table.shape[0]):
        c, sn = np.cos(zone_table[z, Z_YAW]), np.sin(zone_table[z, Z_YAW])
        dx = zone_table[z, Z_NEXT_FIXED] - zone_table[z, Z_PREV_FIXED]
        dy = zone_table[z, Z_NEXT_FIXED + 1] - zone_table[z, Z_PREV_FIXED + 1]
        base0, base1 = c * dx + sn * dy, -sn * dx + c * dy
        if not (zone_table[z, Z_LO] <= base0 <= zone_table[z, Z_HI]):
            return False
        if not (zone_table[z, Z_LO + 1] <= base1 <= zone_table[z, Z_HI + 1]):
            return False
    return True


@numba.njit(cache=True)
def screen(H_block, g_block, factor_block, samples, coef, ff, swing, swing_box, zone_table, S, weights):
    """(screened, x, y, z, iterations) of the formulation's QP (``qp.general_qp``'s, in the same
    scaled units) when Sec. V-E's bound says that its optimum keeps every step on its reference.

    ``weights`` are ``fused_variable.variable_inputs``' (scaled mu, xi, nu; l1; the number of w of
    linf; the swing box as rows). Not screened (False and empty arrays): ``l2``, xi = 0, dF = 0
    infeasible, the small QP not solved, or xi below ``MARGIN`` times the bound. Screened: x (n,)
    is the small QP's ZMP with dV = 0 and w = 0, y (m,) and z (n,) the multipliers of the full
    QP's rows and bounds (H x + g + C^T y + z = 0), the ZMP rows' those of the small QP.
    """
    xi, is_l1, n_w_groups, swing_rows = weights[1], weights[3] != 0.0, int(weights[4]), weights[5] != 0.0
    empty = np.zeros(0)
    N = samples.shape[0]
    m_v, s = coef.shape[1], S.shape[1]
    if not (is_l1 or n_w_groups > 0) or xi <= 0.0 or m_v == 0:
        return False, empty, empty, empty, 0
    if not reference_feasible(swing, swing_box, zone_table):
        return False, empty, empty, empty, 0
    # The ZMP rows alone (no foot variables): general_qp with no variable step, as build_general
    # poses the fixed-feet problem (15).
    H, g, C, l, u, lb, ub, _, _, factor, factor_ok = general_qp(
        H_block, g_block, factor_block, np.eye(2 * N), np.zeros(2 * N), samples, coef[:, :0], ff, -1, swing_box,
        zone_table, S, weights[0], xi, weights[2], is_l1, n_w_groups, swing_rows,
    )
    if not factor_ok:
        return False, empty, empty, empty, 0
    n_small, m_small = g.shape[0], C.shape[0]
    x_small, y_small, _, it, status = dual_solve(factor, g, C, l, u, lb, ub, DUAL_TOL, 10 * (n_small + m_small) + 10)
    if status != 0:
        return False, empty, empty, empty, it
    for i in range(n_small):
        if not np.isfinite(x_small[i]):
            return False, empty, empty, empty, it
    # lambda_j = -sum_k coef_kj grad_k (xibound.multipliers_from_zmp), a_jb = s_b^T lambda_j.
    grad = np.zeros(2 * N)
    for i in range(2 * N):
        acc = g[i]
        for c in range(2 * N):
            acc += H[i, c] * x_small[c]
        grad[i] = acc
    a = np.zeros(m_v * s)
    for j in range(m_v):
        lx, ly = 0.0, 0.0
        for k in range(N):
            lx -= coef[k, j] * grad[2 * k]
            ly -= coef[k, j] * grad[2 * k + 1]
        for b in range(s):
            a[s * j + b] = S[0, b] * lx + S[1, b] * ly
    # The dual norm (xibound.dual_norm): l1 the largest a (at least 0); linf the sum of |a| over the
    # window, per direction with one w per direction.
    n_w = n_w_groups  # m_v > 0: general_qp's n_w
    sums = np.zeros(max(n_w, 1))
    bound = 0.0
    for e in range(m_v * s):
        if is_l1:
            bound = max(bound, a[e])
        else:
            sums[0 if n_w == 1 else e % s] += abs(a[e])
    if not is_l1:
        for q in range(n_w):
            bound = max(bound, sums[q])
    if not bound * MARGIN < xi:
        return False, empty, empty, empty, it
    # The full QP's layout (general_qp): x = (Z, dV, w); rows: ZMP, F-F slabs, the swing box as rows,
    # linf's -w <= dV <= w, the zones.
    n_foot = s * m_v
    n = 2 * N + n_foot + n_w
    has_swing_rows = swing_rows and swing >= 0
    m = m_small + (2 if has_swing_rows else 0) + (2 * n_foot if n_w else 0) + 2 * zone_table.shape[0]
    x, y, z = np.zeros(n), np.zeros(m), np.zeros(n)
    x[: 2 * N] = x_small
    y[:m_small] = y_small
    # Stationarity in dV_e: the ZMP rows give -a_e (their columns are -coef S), so l1's bound
    # dV >= 0 carries a_e - xi (<= 0: a lower bound, as the solvers sign it), and linf's rows
    # dV - w <= 0 and dV + w >= 0 carry max(a_e, 0) and min(a_e, 0); then w's bound carries
    # sum |a_e| - xi over its directions.
    row = m_small + (2 if has_swing_rows else 0)
    for e in range(n_foot):
        if is_l1:
            z[2 * N + e] = a[e] - xi
        else:
            y[row + 2 * e] = max(a[e], 0.0)
            y[row + 2 * e + 1] = min(a[e], 0.0)
    for q in range(n_w):
        z[2 * N + n_foot + q] = sums[q] - xi
    return True, x, y, z, it
