"""The compiled kernels of the whole-body IK (``ik``): task errors and the box-constrained step
QP in one call each. numpy and numba only, so that the wheel's build compiles them ahead of time
(``walksim._aot``) without Pinocchio."""

from __future__ import annotations

import numba
import numpy as np

from ..qp.boxqp import BOX_MAX_ITER, BOX_TOL, solve_box_compiled


@numba.njit(cache=True)
def log3(R):
    """The rotation vector (3,) [rad] of a rotation matrix R (3, 3): exp([w]x) = R, |w| <= pi.

    theta = atan2(|vee(R - R^T)| / 2, (tr R - 1) / 2). Near 0 a Taylor expansion of
    theta / (2 sin theta); near pi the axis from the diagonal of
    (R + R^T) / 2 = I + (1 - cos theta) (a a^T - I), its sign from the skew part.
    """
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    cos_t = min(max((tr - 1.0) / 2.0, -1.0), 1.0)
    vee = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    sin_t = 0.5 * np.sqrt(vee[0] ** 2 + vee[1] ** 2 + vee[2] ** 2)
    theta = np.arctan2(sin_t, cos_t)  # accurate at both ends, unlike arccos near pi
    if theta < 1e-4:
        return 0.5 * (1.0 + theta * theta / 6.0) * vee
    if theta < np.pi - 1e-4:
        return theta / (2.0 * sin_t) * vee
    # Near pi: a_i^2 = (R_ii - cos theta) / (1 - cos theta); the largest component fixes the others.
    axis = np.empty(3)
    for i in range(3):
        axis[i] = np.sqrt(max((R[i, i] - cos_t) / (1.0 - cos_t), 0.0))
    i = np.argmax(axis)
    sign_i = 1.0 if vee[i] >= 0.0 else -1.0
    axis[i] *= sign_i
    for j in range(3):
        if j != i:
            axis[j] = (R[i, j] + R[j, i]) / (2.0 * (1.0 - cos_t) * axis[i])
    return theta * axis / np.sqrt(axis[0] ** 2 + axis[1] ** 2 + axis[2] ** 2)


@numba.njit(cache=True)
def task_errors(e, com_target, com, positions_target, rotations_target, frames):
    """Fill e = (com error, per foot: position error and log3(R_target R^T), torso log3) and return
    the residuals (com, worst foot position, worst foot orientation, torso). ``frames`` (n_feet + 1,
    4, 4): the homogeneous placements of the feet and, last, the torso; the last row of
    ``rotations_target`` is the torso's; ``positions_target`` holds the feet only."""
    n_feet = positions_target.shape[0]
    positions = frames[:, :3, 3]
    rotations = np.ascontiguousarray(frames[:, :3, :3])  # (each R[f].T then as in BLAS's product before)
    for a in range(3):
        e[a] = com_target[a] - com[a]
    com_res = np.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2)
    pos = rot = torso = 0.0
    for f in range(n_feet + 1):
        r = 3 + 6 * f
        w = log3(rotations_target[f] @ rotations[f].T)
        if f == n_feet:
            e[r : r + 3] = w
            torso = np.sqrt(w[0] ** 2 + w[1] ** 2 + w[2] ** 2)
            break
        for a in range(3):
            e[r + a] = positions_target[f, a] - positions[f, a]
        e[r + 3 : r + 6] = w
        pos = max(pos, np.sqrt(e[r] ** 2 + e[r + 1] ** 2 + e[r + 2] ** 2))
        rot = max(rot, np.sqrt(w[0] ** 2 + w[1] ** 2 + w[2] ** 2))
    return com_res, pos, rot, torso


@numba.njit(cache=True)
def normal_equations(J, e, task_weights, damping, posture, q_reference, q, lower, upper, H, g, lb, ub):
    """Fill the step QP of the module docstring: H = J^T W J + damping I + posture on the joints,
    g = -J^T W e - posture (q_ref - q)_joints, and the joint-limit bounds on dv (free flyer: 6 free)."""
    n_tasks, nv = J.shape
    # Row i of H's upper triangle summed over the tasks in order, each entry as (J_ti w_t) J_tj: the
    # inner loop runs along a row of J (contiguous, independent entries) rather than down a column.
    for i in range(nv):
        for j in range(i, nv):
            H[i, j] = 0.0
        acc = 0.0
        for t in range(n_tasks):
            wi = J[t, i] * task_weights[t]
            acc -= wi * e[t]
            for j in range(i, nv):
                H[i, j] += wi * J[t, j]
        g[i] = acc
        for j in range(i + 1, nv):
            H[j, i] = H[i, j]
        H[i, i] += damping
    for i in range(6, nv):
        H[i, i] += posture
        g[i] -= posture * (q_reference[i + 1] - q[i + 1])
        lb[i] = min(lower[i - 6] - q[i + 1], 0.0)
        ub[i] = max(upper[i - 6] - q[i + 1], 0.0)


@numba.njit(cache=True)
def ik_step(J, e, task_weights, damping, posture, q_reference, q, lower, upper, H, g, lb, ub, x0):
    """The step QP of the module docstring (``normal_equations``) solved by the box solver from
    x0 (zeros), in one compiled call: (dv (nv,), converged)."""
    normal_equations(J, e, task_weights, damping, posture, q_reference, q, lower, upper, H, g, lb, ub)
    x, _, _, ok = solve_box_compiled(H, g, lb, ub, x0, BOX_MAX_ITER, BOX_TOL)
    return x, ok
