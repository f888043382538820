"""One compiled call per ``fixed`` iteration: window, QP (16) and box solve, and the plan's ZMP and jerks.

The fixed-feet problem is simply bounded, so its solve takes a few microseconds; posed as three
calls (window, QP, solve) an iteration spent most of its time crossing from Python into the
compiled kernels and boxing their arrays. ``solve_fixed`` runs the same kernels (``_window_arrays``,
``_fixed_qp``, the box solver) inside one call and returns only the solution; the window and the
QP themselves are rebuilt by the ordinary builders when someone inspects them (``Plan.window``,
``Plan.qp``), which gives the same arrays (the tests check the two paths against each other).
"""

from __future__ import annotations

import numba
import numpy as np

from .boxqp import BOX_MAX_ITER, BOX_TOL, _solve_box, _solve_box_inverse
from .qp import _fixed_qp
from .window import _window_arrays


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
    matrices = np.column_stack([o.H_axis, o.H_axis_inv, o.P_c, o.velocity_gradient, o.lipm.P_zu_inv, o.lipm.P_zs])
    scalars = np.array([N, params.ds_margin, params.theta_max, step_width, zone is not None,
                        *(np.zeros(4) if zone is None else zone), *o.velocity_ref, params.beta, o.cost_scale], dtype=np.float64)
    return per_sample, np.ascontiguousarray(timeline.theta, dtype=np.float64), per_step_int, per_step, matrices, scalars


@numba.njit(cache=True)
def solve_fixed(per_sample, thetas, per_step_int, per_step, matrices, scalars, touchdown, planned, state, last_x,
                shift, k):
    """(x, z, zmp, jerks, iterations, converged) of (16) at sample k with every step fixed.

    The first six arguments are ``fused_inputs``; then the sample of each landing (n_steps,) and
    where each step is (n_steps, 2) [m] (see ``window.build_window``), the CoM state (3, 2);
    ``last_x``: the previous solution (any length, empty for none), shifted by ``shift`` samples
    as the warm start (its free thetas start at 0). Returns x (n,), the bound multipliers z (n,)
    with H x + g + z = 0, the ZMP (N, 2) in the world [m] and the CoM jerks (N, 2) [m/s^3] of the
    solution.
    """
    N = int(scalars[0])
    ds_margin, theta_max, step_width, has_zone = scalars[1], scalars[2], scalars[3], scalars[4] != 0.0
    zone, velocity_ref, beta, scale = scalars[5:9], scalars[9:11], scalars[11], scalars[12]
    H_axis, H_axis_inv = matrices[:, :N], matrices[:, N : 2 * N]
    P_c, velocity_gradient = matrices[:, 2 * N : 2 * N + 3], matrices[:, 2 * N + 3]
    P_zu_inv, P_zs = matrices[:, 2 * N + 4 : 3 * N + 4], matrices[:, 3 * N + 4 :]
    samples, coef, ff, variable, swing, swing_box, zone_table = _window_arrays(
        k, N, per_sample[0], per_sample[1], thetas, touchdown, per_step_int[0], per_step[:, 0:2], per_step[:, 2],
        per_step_int[1], per_step[:, 3:7], per_step[:, 7:9], planned, ds_margin, theta_max, False, 0.0, step_width,
        has_zone, zone,
    )
    H, g, lb, ub, Z_map, H_inv = _fixed_qp(H_axis, H_axis_inv, P_c, velocity_gradient, velocity_ref, beta, state,
                                           samples, ff, theta_max, scale, False)
    n, n2 = g.shape[0], 2 * N
    x0 = np.zeros(n)
    cold = True
    if last_x.shape[0] >= n2 and 0 <= 2 * shift < n2:
        cold = False
        s2 = 2 * shift
        x0[: n2 - s2] = last_x[s2:n2]
        for j in range(n2 - s2, n2, 2):  # new samples: the last one repeated
            x0[j], x0[j + 1] = last_x[n2 - 2], last_x[n2 - 1]
    if H_inv.shape[0] == n:
        x, z, it, ok = _solve_box_inverse(H_inv, g, lb, ub, x0, cold, BOX_MAX_ITER, BOX_TOL)
    else:
        x, z, it, ok = _solve_box(H, g, lb, ub, x0, BOX_MAX_ITER, BOX_TOL)
    zmp = np.empty((N, 2))
    for i in range(N):
        for a in range(2):
            acc = 0.0
            for j in range(n):
                acc += Z_map[2 * i + a, j] * x[j]
            zmp[i, a] = acc
    rel = np.empty((N, 2))  # Z - P_zs c_hat
    for j in range(N):
        for a in range(2):
            rel[j, a] = zmp[j, a] - (P_zs[j, 0] * state[0, a] + P_zs[j, 1] * state[1, a] + P_zs[j, 2] * state[2, a])
    jerks = np.empty((N, 2))
    for i in range(N):
        for a in range(2):
            acc = 0.0
            for j in range(N):
                acc += P_zu_inv[i, j] * rel[j, a]
            jerks[i, a] = acc
    return x, z, zmp, jerks, it, ok
