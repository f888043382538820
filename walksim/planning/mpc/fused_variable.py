"""One compiled call per variable-feet iteration (``l2``, ``l1``, ``linf``): window, QP, dual solve.

As ``fused`` does for (16): posed as separate calls (the window, the QP of ``qp.build_general``,
``qp.solve.Solver`` with the dual active-set solver) a re-plan spent more time crossing into the
kernels, boxing their arrays and in the Python between them than in the kernels. ``solve_variable``
runs the same kernels in the same order on the same inputs, so its solution is the separate calls'
to the bit (the tests compare them); the window and the QP are rebuilt by the ordinary builders
when someone inspects them (``Plan.window``, ``Plan.qp``), and a solve that fails is redone by
them, with proxsuite behind (``PatternGenerator.plan``). Only the swept F-F box (the default
``double_support``) is fused: the F-F polygons are built in Python. For ``l1`` and ``linf`` the
exact-penalty screen (``screen``) comes first, in both paths.
"""

from __future__ import annotations

import numba
import numpy as np

from ...qp.activeset import dual_solve
from .objective import gradient_z, jerks_from_zmp
from .qp import displacement_map, general_qp
from .screen import screen
from .window import ZMP_REF, bound_swing_zone, window_arrays

DUAL_TOL = 1e-10  # ``activeset.solve_qp``'s default, which ``Solver.solve`` uses


def variable_inputs(objective, gains) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The arguments of ``solve_variable`` fixed by the objective (its first period) and the gains.

    Returns blocks (2, 2N, 2N): the scaled Z-space Hessian cost_scale H and its factor L^-1
    (``Objective.factor``); S (2, s) the directions of dF = S dV (I for ``l2``); weights (6,):
    cost_scale times mu, xi and nu, 1.0 / 0.0 for l1, the number of w of linf (``Gains.linf_groups``)
    and 1.0 / 0.0 for the swing box as rows (``Gains.S``, ``Gains.swing_box_rows``).
    """
    scale = objective.cost_scale
    blocks = np.stack([scale * objective.H, objective.factor])  # scale * H: build_general's product
    weights = np.array([scale * gains.mu, scale * gains.xi, scale * gains.nu, gains.formulation == "l1",
                        gains.linf_groups, gains.swing_box_rows], dtype=np.float64)
    return blocks, np.ascontiguousarray(gains.S, dtype=np.float64), weights


@numba.njit(cache=True)
def solve_variable(per_sample, thetas, per_step_int, per_step, matrices, scalars, blocks, S, weights, touchdown,
                   planned, state, k, swing_step, reach):
    """(x, y, z, iterations, solved, zmp, jerks, dF_map, variable_steps, screened) of the formulation's
    QP at sample k, solved by the dual active-set solver as ``Solver.solve`` does, or, for ``l1`` and
    ``linf`` where Sec. V-E's bound keeps every step on its reference, by ``screen.screen``.

    The first six arguments are ``fused.fused_inputs``, the next three ``variable_inputs``; then the
    sample of each landing (n_steps,), where each step is (n_steps, 2) [m] (``window.build_window``)
    and the CoM state (3, 2) (columns x, y); ``swing_step`` [m]: how far the swing step's landing
    point may move in this plan (``max_swing_speed`` times the time since the last); ``reach`` [m]:
    ``build_window``'s ``swing_reach``, NaN for None. Returns x (n,), the row and bound multipliers
    y (m,), z (n,), the iterations, whether the solve succeeded (solved, x finite), the ZMP (N, 2)
    in the world [m] (Z_map x + Z_offset: x's first 2N entries, plus 0.0 as that sum gives), the
    CoM jerks (N, 2) [m/s^3], dF_map (2 m_v, n) (dF = dF_map x, left to numpy: its BLAS sums in
    its own order), the variable steps (m_v,) and whether the screen answered (dV = 0).
    """
    N = int(scalars[0])
    ds_margin, theta_max, step_width, has_zone = scalars[1], scalars[2], scalars[3], scalars[4] != 0.0
    zone, velocity_ref, beta, scale = scalars[5:9], scalars[9:11], scalars[11], scalars[12]
    # Contiguous copies: the shared kernels get the argument types the Python builders pass
    # (fused.solve_fixed's note); a few hundred bytes.
    contiguous = np.ascontiguousarray
    P_c, velocity_gradient = contiguous(matrices[:, N : N + 3]), contiguous(matrices[:, N + 3])
    P_zu_inv, P_zs = contiguous(matrices[:, N + 4 : 2 * N + 4]), contiguous(matrices[:, 2 * N + 4 :])
    left = per_step_int[1] != 0
    samples, coef, ff, variable, swing, swing_box, zone_table = window_arrays(
        k, N, per_sample[0], per_sample[1], thetas, touchdown, per_step_int[0], contiguous(per_step[:, 0:2]),
        contiguous(per_step[:, 2]), left, contiguous(per_step[:, 3:7]), contiguous(per_step[:, 7:9]),
        planned, ds_margin, theta_max, np.bool_(True), swing_step, step_width, has_zone, zone,
    )
    if not np.isnan(reach) and swing >= 0:
        bound_swing_zone(zone_table, swing, variable[swing], planned, left, reach, swing_step)
    g_block = gradient_z(P_c, velocity_gradient, velocity_ref, beta, state, samples[:, ZMP_REF : ZMP_REF + 2])
    for e in range(2 * N):
        g_block[e] = scale * g_block[e]
    screened, x, y, z, it = screen(blocks[0], g_block, blocks[1], samples, coef, ff, swing, swing_box, zone_table, S,
                                   weights)
    if screened:  # general_qp's dF_map, without building the rest of the full QP
        dF_map = displacement_map(N, coef.shape[1], S, x.shape[0])
        zmp = _zmp(x, N)
        return x, y, z, it, True, zmp, jerks_from_zmp(P_zu_inv, P_zs, state, zmp), dF_map, variable, True
    H, g, C, l, u, lb, ub, Z_map, dF_map, factor, factor_ok = general_qp(
        blocks[0], g_block, blocks[1], np.eye(2 * N), np.zeros(2 * N), samples, coef, ff, swing, swing_box,
        zone_table, S, weights[0], weights[1], weights[2], weights[3] != 0.0, int(weights[4]), weights[5] != 0.0,
    )
    n, m = g.shape[0], C.shape[0]
    if not factor_ok:  # a zero weight: solve_qp would factor H itself; left to the separate calls
        nan = np.full(n, np.nan)
        return nan, np.zeros(m), np.zeros(n), 0, False, np.zeros((N, 2)), np.zeros((N, 2)), dF_map, variable, False
    # solve_qp with a known factor: its copy is rotated in place (this one is not used again).
    x, y, z, it, status = dual_solve(factor, g, C, l, u, lb, ub, DUAL_TOL, 10 * (n + m) + 10)
    ok = status == 0
    for i in range(n):
        ok = ok and np.isfinite(x[i])
    zmp = _zmp(x, N)
    jerks = jerks_from_zmp(P_zu_inv, P_zs, state, zmp)
    return x, y, z, it, ok, zmp, jerks, dF_map, variable, False


@numba.njit(cache=True)
def _zmp(x, N):
    """The ZMP (N, 2) [m] of a solution x: Z_map x + Z_offset with Z_map = [I 0] and Z_offset = 0,
    that is x's first 2N entries plus 0.0 (numpy's sum is exact but for -0)."""
    zmp = np.empty((N, 2))
    for i in range(N):
        for a in range(2):
            zmp[i, a] = x[2 * i + a] + 0.0
    return zmp


@numba.njit(cache=True)
def displaced(planned, reference, steps, dF):
    """A copy of planned (n_steps, 2) [m] with the steps (k,) at their reference (n_steps, 2) plus
    dF (k, 2) [m], the footstep QP's displacements (``Footholds.displace``'s sums). Plan frame."""
    out = planned.copy()
    for j in range(steps.shape[0]):
        for a in range(2):
            out[steps[j], a] = reference[steps[j], a] + dF[j, a]
    return out


@numba.njit(cache=True)
def referenced(planned, reference, steps):
    """(a copy of planned (n_steps, 2) [m] with the steps (k,) at their reference (n_steps, 2),
    exact): ``displaced`` of a screened solution, whose dF = dF_map x is a signed zero (every
    product has a zero factor: dV = 0, the ZMP's columns of dF_map are 0, its x finite), without
    numpy's dot: reference + (+-0) is the reference itself where it is not zero. exact is False
    (and the copy not to be used) where a step's reference has a zero coordinate, whose sum with
    -0 or +0 takes the zero's sign from that of dF."""
    out = planned.copy()
    for j in range(steps.shape[0]):
        for a in range(2):
            r = reference[steps[j], a]
            if r == 0.0:
                return out, False
            out[steps[j], a] = r
    return out, True
