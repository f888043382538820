"""One compiled call per ``fixed`` iteration: window, QP (16) and box solve, and the plan's ZMP and jerks.

The fixed-feet problem is simply bounded, so its solve takes a few microseconds; posed as three
calls (window, QP, solve) an iteration spent most of its time crossing from Python into the
compiled kernels and boxing their arrays. ``solve_fixed`` builds the window with the same kernel
(``window_arrays``), the gradient and bounds of (16) with those of ``qp``, and solves it with the
dedicated solver of (16) (``fixedqp``, whose linear algebra is in Z and never forms the 2N x 2N
Hessian), all inside one call, and returns only the solution; the window and the QP themselves
are rebuilt by the ordinary builders when someone inspects them (``Plan.window``, ``Plan.qp``).
The tests check the fused iteration against the general-constraint form (15) of the same problem
and against the generic box solver on the rebuilt QP.
"""

from __future__ import annotations

import numba
import numpy as np

from ...qp.boxqp import BOX_MAX_ITER, BOX_TOL
from ...qp.fixedqp import solve_fixed_qp
from .objective import gradient_z, jerks_from_zmp
from .qp import fixed_bounds
from .window import CENTRE, FF_DIR, YAW, ZMP_REF, window_arrays


def fused_inputs(N: int, timeline, table, params, step_width: float, objective) -> tuple:
    """The arguments of ``solve_fixed`` that stay the same over a walk, packed into six arrays
    (the cost of calling a compiled function grows with its number of arguments: 30 of them took
    2 us, as long as the window and the QP together).

    Args:
        N: samples in the window; timeline, table: ``footsteps.Timeline``, ``window.StepTable``;
        params: ``MpcParams``; step_width: the gait's [m]; objective: ``Objective`` (its first period).
    """
    zone = params.safety_zone
    o = objective
    per_sample = np.vstack([timeline.kind, timeline.step]).astype(np.int64)  # (2, n_samples)
    per_step_int = np.vstack([timeline.liftoff, table.left]).astype(np.int64)  # (2, n_steps)
    per_step = np.column_stack([table.reference, table.yaw, table.box, table.box_centre_offset])  # (n_steps, 9)
    M_axis = o.H_axis_inv / o.cost_scale  # the inverse of the scaled per-axis Hessian
    matrices = np.column_stack([M_axis, o.P_c, o.velocity_gradient, o.lipm.P_zu_inv, o.lipm.P_zs])
    scalars = np.array([N, params.ds_margin, params.theta_max, step_width, zone is not None,
                        *(np.zeros(4) if zone is None else zone), *o.velocity_ref, params.beta, o.cost_scale], dtype=np.float64)
    return per_sample, np.ascontiguousarray(timeline.theta, dtype=np.float64), per_step_int, per_step, matrices, scalars


@numba.njit(cache=True)
def shifted_start(last_x, shift, N, n):
    """(x0 (n,), usable) the previous solution ``last_x`` shifted by ``shift`` samples: its first
    2N entries (one pair per sample) move forward, the new samples repeat the last pair, the rest
    (free thetas) are 0. Not usable (zeros) if last_x is shorter than 2N or the shift is outside
    [0, N)."""
    x0 = np.zeros(n)
    n2 = 2 * N
    if last_x.shape[0] < n2 or not 0 <= shift < N:
        return x0, False
    s2 = 2 * shift
    x0[: n2 - s2] = last_x[s2:n2]
    for j in range(n2 - s2, n2, 2):  # new samples: the last one repeated
        x0[j], x0[j + 1] = last_x[n2 - 2], last_x[n2 - 1]
    return x0, True


@numba.njit(cache=True)
def solve_fixed(per_sample, thetas, per_step_int, per_step, matrices, scalars, touchdown, planned, state, last_x,
                shift, k):
    """(x, z, zmp, jerks, iterations, converged) of (16) at sample k with every step fixed.

    The first six arguments are ``fused_inputs``; then the sample of each landing (n_steps,) and
    where each step is (n_steps, 2) [m] (see ``window.build_window``), the CoM state (3, 2);
    ``last_x``: the previous solution (any length, empty for none), shifted by ``shift`` samples
    as the warm start (see the F-F note in the code). Returns x (n,), the bound multipliers z (n,)
    with H x + g + z = 0, the ZMP (N, 2) in the world [m] and the CoM jerks (N, 2) [m/s^3] of the
    solution.
    """
    N = int(scalars[0])
    ds_margin, theta_max, step_width, has_zone = scalars[1], scalars[2], scalars[3], scalars[4] != 0.0
    zone, velocity_ref, beta, scale = scalars[5:9], scalars[9:11], scalars[11], scalars[12]
    # The kernels shared with the Python builders get the argument types those pass (contiguous
    # arrays, bool steps' sides, a bool that is not a compile-time constant): numba compiled each
    # of them a second time, for this caller's types, otherwise. The copies are a few hundred bytes.
    contiguous = np.ascontiguousarray
    M_axis = matrices[:, :N]
    P_c, velocity_gradient = contiguous(matrices[:, N : N + 3]), contiguous(matrices[:, N + 3])
    P_zu_inv, P_zs = contiguous(matrices[:, N + 4 : 2 * N + 4]), contiguous(matrices[:, 2 * N + 4 :])
    samples, coef, ff, variable, swing, swing_box, zone_table = window_arrays(
        k, N, per_sample[0], per_sample[1], thetas, touchdown, per_step_int[0], contiguous(per_step[:, 0:2]),
        contiguous(per_step[:, 2]), per_step_int[1] != 0, contiguous(per_step[:, 3:7]), contiguous(per_step[:, 7:9]),
        planned, ds_margin, theta_max, np.bool_(False), 0.0, step_width, has_zone, zone,
    )
    g_z = gradient_z(P_c, velocity_gradient, velocity_ref, beta, state, samples[:, ZMP_REF : ZMP_REF + 2])
    for e in range(2 * N):
        g_z[e] *= scale
    ffs = np.flatnonzero(ff)
    yaw = samples[:, YAW]
    c, s = np.cos(yaw), np.sin(yaw)
    lb, ub = fixed_bounds(samples, ffs, theta_max, c, s)
    n = lb.shape[0]
    ffv = np.full(N, -1, dtype=np.int64)
    for t in range(ffs.shape[0]):
        ffv[ffs[t]] = t
    x0, warm = shifted_start(last_x, shift, N, n)
    cold = not warm
    if warm:
        # On an F-F sample the previous plan's z_k (taken as R_k Q_k) is split into a theta, its
        # projection on the sweep, and the rest in Q_k: with theta = 0 instead the start sat on
        # the far side of the box and took 25 iterations instead of 5.
        for t in range(ffs.shape[0]):
            i = ffs[t]
            fx, fy = samples[i, FF_DIR], samples[i, FF_DIR + 1]
            zx = c[i] * x0[2 * i] - s[i] * x0[2 * i + 1]
            zy = s[i] * x0[2 * i] + c[i] * x0[2 * i + 1]
            th = ((zx - samples[i, CENTRE]) * fx + (zy - samples[i, CENTRE + 1]) * fy) / (fx * fx + fy * fy)
            th = min(max(th, 0.0), theta_max)
            zx, zy = zx - fx * th, zy - fy * th
            x0[2 * i], x0[2 * i + 1] = c[i] * zx + s[i] * zy, -s[i] * zx + c[i] * zy
            x0[2 * N + t] = th
    x, z, Z, it, ok = solve_fixed_qp(M_axis, g_z, c, s, ffv, samples[:, FF_DIR : FF_DIR + 2], lb, ub, x0, cold,
                                     BOX_MAX_ITER, BOX_TOL)
    zmp = Z.reshape((N, 2)).copy()
    jerks = jerks_from_zmp(P_zu_inv, P_zs, state, zmp)
    return x, z, zmp, jerks, it, ok
