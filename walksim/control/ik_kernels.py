"""The compiled kernels of the whole-body IK (``ik``): task errors, the box-constrained step QP,
and the whole solve (kinematics of ``tree_kernels`` included) in one call each. numpy and numba
only, so that the wheel's build compiles them ahead of time (``walksim._aot``) without Pinocchio."""

from __future__ import annotations

import numba
import numpy as np

from ..qp.boxqp import BOX_MAX_ITER, BOX_TOL, solve_box_compiled
from .tree_kernels import (center_of_mass, com_jacobian, forward_kinematics, frame_jacobian, integrate, joint_jacobians,
                           quaternion_matrix, quaternion_product, se3_mul)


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
    g = -J^T W e - posture (q_ref - q)_joints, and the joint-limit bounds on dv (free flyer: 6 free).
    ``damping``: the diagonal term (``lm_damping``: its part that grows with the error)."""
    n_tasks, nv = J.shape
    # J is sparse (a foot's rows have the base's and its leg's columns only): each row's products
    # over its nonzero columns only. Every entry of H and g is still the sum over the tasks in
    # order, each term (J_ti w_t) J_tj, from 0.0; the terms skipped are zeros, which do not change
    # a sum (but for the sign of a zero sum).
    for i in range(nv):
        g[i] = 0.0
        for j in range(i, nv):
            H[i, j] = 0.0
    cols = np.empty(nv, dtype=np.int64)
    for t in range(n_tasks):
        n_cols = 0
        for j in range(nv):
            if J[t, j] != 0.0:
                cols[n_cols] = j
                n_cols += 1
        w_t, e_t = task_weights[t], e[t]
        for a in range(n_cols):
            i = cols[a]
            wi = J[t, i] * w_t
            g[i] -= wi * e_t
            for b in range(a, n_cols):
                j = cols[b]
                H[i, j] += wi * J[t, j]
    for i in range(nv):
        for j in range(i + 1, nv):
            H[j, i] = H[i, j]
        H[i, i] += damping
    for i in range(6, nv):
        H[i, i] += posture
        g[i] -= posture * (q_reference[i + 1] - q[i + 1])
        lb[i] = min(lower[i - 6] - q[i + 1], 0.0)
        ub[i] = max(upper[i - 6] - q[i + 1], 0.0)


@numba.njit(cache=True)
def lm_damping(e, task_weights, damping, lm_scale):
    """The step's damping: ``damping`` plus ``lm_scale`` times the weighted squared error
    sum_t w_t e_t^2 (Levenberg-Marquardt, as pink's and mink's ``lm_damping``: large only while
    the targets are not met, so an unreachable target gives a smooth compromise rather than
    full Gauss-Newton steps that jump between ticks). ``lm_scale`` 0: ``damping`` itself."""
    if lm_scale == 0.0:
        return damping
    return damping + lm_scale * weighted_squared_error(e, task_weights)


@numba.njit(cache=True)
def weighted_squared_error(e, task_weights):
    """sum_t w_t e_t^2 over the stacked task errors."""
    total = 0.0
    for t in range(e.shape[0]):
        total += task_weights[t] * e[t] * e[t]
    return total


@numba.njit(cache=True)
def merit(e, task_weights, posture, q_reference, q):
    """The cost that each step's QP models at dv = 0: sum_t w_t e_t^2 + posture |q_ref - q|^2
    over the joints (q (nq,): the free flyer's 7, then the joints)."""
    total = weighted_squared_error(e, task_weights)
    for i in range(7, q.shape[0]):
        d = q_reference[i] - q[i]
        total += posture * d * d
    return total


@numba.njit(cache=True)
def ik_step(J, e, task_weights, damping, posture, q_reference, q, lower, upper, H, g, lb, ub, x0):
    """The step QP of the module docstring (``normal_equations``) solved by the box solver from
    x0 (zeros), in one compiled call: (dv (nv,), converged)."""
    normal_equations(J, e, task_weights, damping, posture, q_reference, q, lower, upper, H, g, lb, ub)
    x, _, _, ok = solve_box_compiled(H, g, lb, ub, x0, BOX_MAX_ITER, BOX_TOL)
    return x, ok


@numba.njit(cache=True)
def _workspace_sizes(n, nv, n_frames):
    """The lengths of the parts of ``ik_solve``'s workspace, in ``workspace_views``' order, for a
    tree of n joints (the universe included), nv velocities and n_frames task frames (the feet and the torso)."""
    nq, n_tasks = nv + 1, 3 + 6 * (n_frames - 1) + 3
    return (1, nq, 3, 12 * n, 12 * n, 16 * n_frames, 6 * nv, n_tasks * nv, n_tasks, nv * nv, nv, nv, nv, nv)


def workspace_size(n_joints, nv, n_frames):
    """The length of ``ik_solve``'s workspace (``_workspace_sizes``, summed; from Python, without
    compiling it)."""
    return sum(_workspace_sizes.py_func(n_joints, nv, n_frames))


@numba.njit(cache=True)
def workspace_views(work, n, nv, n_frames):
    """The views of ``ik_solve``'s workspace (``workspace_size``): (kept, q_kept, com, liMi, oMi,
    frames, J6, J, e, H, g, lb, ub, x0). ``kept`` (1,) is 1 where q_kept (nq,) holds the q whose
    kinematics (com, liMi, oMi, frames) the workspace holds, from the last solve's final step."""
    nq, n_tasks = nv + 1, 3 + 6 * (n_frames - 1) + 3
    sizes = _workspace_sizes(n, nv, n_frames)
    starts = np.zeros(len(sizes) + 1, dtype=np.int64)
    for k in range(len(sizes)):
        starts[k + 1] = starts[k] + sizes[k]
    return (work[starts[0]:starts[1]], work[starts[1]:starts[2]], work[starts[2]:starts[3]],
            work[starts[3]:starts[4]].reshape((n, 3, 4)), work[starts[4]:starts[5]].reshape((n, 3, 4)),
            work[starts[5]:starts[6]].reshape((n_frames, 4, 4)), work[starts[6]:starts[7]].reshape((6, nv)),
            work[starts[7]:starts[8]].reshape((n_tasks, nv)), work[starts[8]:starts[9]],
            work[starts[9]:starts[10]].reshape((nv, nv)), work[starts[10]:starts[11]], work[starts[11]:starts[12]],
            work[starts[12]:starts[13]], work[starts[13]:starts[14]])


@numba.njit(cache=True)
def _kinematics(q, joints, placements, inertias, frame_joints, frame_placements, liMi, oMi, frames, com):
    """Forward kinematics at q into liMi, oMi, the task frames' homogeneous placements ``frames``
    and the CoM ``com`` (3,)."""
    forward_kinematics(q, joints, placements, liMi, oMi)
    com[:] = center_of_mass(joints, inertias, liMi)
    for f in range(frame_joints.shape[0]):
        se3_mul(oMi[frame_joints[f]], frame_placements[f], frames[f])


@numba.njit(cache=True)
def ik_solve(q0, joints, placements, inertias, frame_joints, frame_placements, com_target, feet_target,
             torso_rotation, task_weights, damping, lm_scale, posture, q_reference, lower, upper, tolerance,
             max_iterations, halvings, work, q_out):
    """``WholeBodyIK.solve`` in one compiled call: Gauss-Newton iterations from q0 (nq,) on the
    tree of ``tree.KinematicTree`` (its arrays; frames: the feet, then the torso), each step the box
    QP of ``ik_step``, until the position and orientation residuals are below ``tolerance`` [m, rad]
    or ``max_iterations``. Targets (world): com_target (3,) [m], feet_target (n_feet, 4, 4) the
    soles' homogeneous poses, torso_rotation (3, 3). ``work``: the workspace (``workspace_size``,
    zeros at first), which keeps the final kinematics for the next solve (warm-started from its q,
    it skips the forward kinematics). The solution q goes into q_out (nq,) (filled here: returning
    an array costs more than passing one). Returns the com, worst foot position, worst foot
    orientation and torso residuals, the iterations and whether it converged. ``halvings`` > 0: a
    step that raises the cost (``merit``) is halved up to that many times, and the iterations stop
    where none lowers it (0: every Gauss-Newton step is taken whole)."""
    n, nq = joints.shape[0], q0.shape[0]
    nv = nq - 1
    n_frames = frame_joints.shape[0]
    kept, q_kept, com, liMi, oMi, frames, J6, J, e, H, g, lb, ub, x0 = workspace_views(work, n, nv, n_frames)
    positions_target = np.empty((n_frames - 1, 3))
    rotations_target = np.empty((n_frames, 3, 3))
    for f in range(n_frames):
        for a in range(3):
            for b in range(3):
                rotations_target[f, a, b] = feet_target[f, a, b] if f < n_frames - 1 else torso_rotation[a, b]
            if f < n_frames - 1:
                positions_target[f, a] = feet_target[f, a, 3]
    same = kept[0] == 1.0
    for i in range(nq):
        same = same and q0[i] == q_kept[i]
    if not same:
        for f in range(n_frames):
            frames[f, 3, :] = 0.0
            frames[f, 3, 3] = 1.0
        _kinematics(q0, joints, placements, inertias, frame_joints, frame_placements, liMi, oMi, frames, com)
    for i in range(6):  # the free flyer's 6 are unbounded; normal_equations sets the joints'
        lb[i], ub[i] = -np.inf, np.inf
    x0[:] = 0.0
    q = q0.copy()
    res = task_errors(e, com_target, com, positions_target, rotations_target, frames)
    converged = max(res[0], res[1]) < tolerance and max(res[2], res[3]) < tolerance
    it = 0
    while not converged and it < max_iterations:
        joint_jacobians(joints, oMi, J6)
        com_jacobian(joints, inertias, oMi, J6, J[:3])
        for f in range(n_frames):
            frame_jacobian(joints, frame_joints[f], frames[f], J6, J, 3 + 6 * f, f == n_frames - 1)
        dv, ok = ik_step(J, e, task_weights, lm_damping(e, task_weights, damping, lm_scale), posture, q_reference, q,
                         lower, upper, H, g, lb, ub, x0)
        if not ok:
            break
        it += 1
        cost = merit(e, task_weights, posture, q_reference, q) if halvings > 0 else 0.0
        q_next = np.empty(nq)
        step = dv
        for trial in range(halvings + 1):
            if trial > 0:  # (a copy: dv may be the box solver's own array)
                step = step * 0.5
            integrate(joints, q, step, q_next)
            for i in range(7, nq):  # round-off only: the QP kept the bounds (as np.minimum(np.maximum(...)))
                if q_next[i] < lower[i - 7]:
                    q_next[i] = lower[i - 7]
                if q_next[i] > upper[i - 7]:
                    q_next[i] = upper[i - 7]
            _kinematics(q_next, joints, placements, inertias, frame_joints, frame_placements, liMi, oMi, frames, com)
            res = task_errors(e, com_target, com, positions_target, rotations_target, frames)
            if halvings == 0 or merit(e, task_weights, posture, q_reference, q_next) <= cost:
                break
        else:  # no step along dv lowers the cost: q is where the iterations stop
            it -= 1
            _kinematics(q, joints, placements, inertias, frame_joints, frame_placements, liMi, oMi, frames, com)
            res = task_errors(e, com_target, com, positions_target, rotations_target, frames)
            break
        q = q_next
        converged = max(res[0], res[1]) < tolerance and max(res[2], res[3]) < tolerance
    q_kept[:] = q
    kept[0] = 1.0
    q_out[:] = q
    return res[0], res[1], res[2], res[3], it, converged


@numba.njit(cache=True)
def yaw_rotation(yaw, out):
    """The rotation about z by yaw [rad] into out[:3, :3], as Pinocchio's ``rpyToMatrix(0, 0, yaw)``
    computes it, zeros' signs included: the quaternion of AngleAxis(yaw, z) (sin and cos of yaw / 2,
    the axis' zeros times the sine) times those of the two zero angles, then toRotationMatrix."""
    s, c = np.sin(0.5 * yaw), np.cos(0.5 * yaw)
    x, y, z, w = quaternion_product(s * 0.0, s * 0.0, s * 1.0, c, 0.0, 0.0, 0.0, 1.0)
    x, y, z, w = quaternion_product(x, y, z, w, 0.0, 0.0, 0.0, 1.0)
    quaternion_matrix(x, y, z, w, out)


@numba.njit(cache=True)
def ik_solve_poses(q0, joints, placements, inertias, frame_joints, frame_placements, com_target, sole_poses,
                   torso_yaw, task_weights, damping, lm_scale, posture, q_reference, lower, upper, tolerance,
                   max_iterations, halvings, work, q_out):
    """``ik_solve`` with the soles' targets as poses (n_feet, 4) x, y, z [m], yaw [rad] in the world
    (each sole flat: its rotation ``yaw_rotation``) and the torso's as a yaw [rad]: the SE3 and
    rotation matrices that ``ik_solve`` takes, built here as Pinocchio builds them."""
    n_feet = sole_poses.shape[0]
    feet_target = np.zeros((n_feet, 4, 4))
    for f in range(n_feet):
        yaw_rotation(sole_poses[f, 3], feet_target[f])
        for a in range(3):
            feet_target[f, a, 3] = sole_poses[f, a]
        feet_target[f, 3, 3] = 1.0
    torso_rotation = np.empty((3, 3))
    yaw_rotation(torso_yaw, torso_rotation)
    return ik_solve(q0, joints, placements, inertias, frame_joints, frame_placements, com_target, feet_target,
                    torso_rotation, task_weights, damping, lm_scale, posture, q_reference, lower, upper, tolerance,
                    max_iterations, halvings, work, q_out)
