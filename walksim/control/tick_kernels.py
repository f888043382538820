"""Compiled kernels of the controller's tick on ``tree.KinematicTree``'s arrays: the measured
state's kinematics (``measured_state``: Pinocchio's q and v, the CoM and its velocity, the soles'
placements) and the contact loads' joint torques (``contact_torques``), each one call, and the IK's
solve with the joint command it gives (``joint_command``: targets, velocities, those torques).

Each quantity is computed as the Python code it replaces computed it (``Robot.pinocchio_state``,
``pin.centerOfMass``, ``ContactLoads`` on Pinocchio), in its order of operations, found by
comparing bit for bit: Pinocchio's (``tree_kernels``), and numpy's matrix-vector products, whose
OpenBLAS ``dgemv_n`` on this machine's SkylakeX core sums with fused multiply-adds (``_fma``) in
its kernels' order (``_blas_rotate_back``, ``_blas_dot6``). numpy and numba only (compiled ahead
of time, ``walksim._aot``).
"""

from __future__ import annotations

import numba
import numpy as np
from numba import types
from numba.extending import intrinsic

from ..planning.lipm import propagate
from .ik_kernels import ik_solve_poses, workspace_views
from .tree_kernels import (center_of_mass, com_velocity, forward_kinematics, frame_jacobian, generalized_gravity,
                           joint_jacobians, quaternion_matrix, se3_mul)


@intrinsic
def _fma(typingctx, a, b, c):
    """a b + c rounded once (LLVM's fma: the instruction where the CPU has it, else libm's)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        return builder.fma(*args)

    return sig, codegen


@numba.njit(cache=True)
def _blas_rotate_back(R, x0, x1, x2, a):
    """Row a of R^T x for a C-contiguous (3, >=3) R, as numpy's ``R.T.dot(x)``: OpenBLAS's 3-row
    tail of dgemv_n, one fused multiply-add per column from 0."""
    return _fma(R[2, a], x2, _fma(R[1, a], x1, _fma(R[0, a], x0, 0.0)))


@numba.njit(cache=True)
def _blas_dot6(J, col, w):
    """Column col of J (6, nv) times w (6,), as element col of numpy's ``J.T.dot(w)`` for a
    C-contiguous J (OpenBLAS's dgemv_n on the (nv, 6) column-major J^T, nv >= 4): in its 4x4
    kernel's sum (the first product fused into the second's, the next two into it) plus its 4x2
    kernel's, for the rows in blocks of 4; the nv % 4 last rows by its tail, fused from 0."""
    nv = J.shape[1]
    if col >= nv - (nv & 3):
        s = 0.0
        for k in range(6):
            s = _fma(J[k, col], w[k], s)
        return s
    four = _fma(J[3, col], w[3], _fma(J[2, col], w[2], _fma(J[0, col], w[0], J[1, col] * w[1])))
    return four + _fma(J[4, col], w[4], J[5, col] * w[5])


@numba.njit(cache=True)
def measured_state(base_position, base_quaternion, base_linear_velocity, base_angular_velocity, joint_positions,
                   joint_velocities, ints, floats, scratch, q, com, com_vel):
    """The measured state's kinematics, into the arrays passed (as ``Robot.pinocchio_state`` then
    ``pin.centerOfMass(model, data, q, v)`` and the frames' placements compute them).

    In: the base's position (3,) [m] and quaternion (4,) w, x, y, z in the world, its linear
    velocity (3,) [m/s] in the world and angular velocity (3,) [rad/s] in the base frame, the
    joints' angles and rates (nu,) in actuator order; the constant arrays packed (one argument
    each instead of seven: every array argument costs its unboxing), ints = (n, n_frames, nu, nv,
    q_index (nu,), v_index (nu,) the joints' indices in Pinocchio's q and v, joints (n, 5),
    frame_joints (n_frames,)) and floats = (placements (n, 3, 4), inertias (n, 4),
    frame_placements (n_frames, 3, 4)), the tree's arrays. Out: scratch = (liMi, oMi (n, 3, 4) the
    joint placements, v (nv,) Pinocchio's velocity (base linear velocity rotated into the base
    frame by the normalised quaternion), soles (n_frames, 4) each frame's x, y [m] in the world and
    its rotation's R_10, R_00 (its yaw is their atan2, taken by the caller with numpy's)); q (nq,)
    Pinocchio's configuration (quaternion x, y, z, w as measured); com, com_vel (3,) [m, m/s] the
    CoM and its velocity in the world."""
    n, n_frames, nu, nv = ints[0], ints[1], ints[2], ints[3]
    at = 4 + 2 * nu
    q_index, v_index = ints[4:4 + nu], ints[4 + nu:at]
    joints = ints[at:at + 5 * n].reshape((n, 5))
    frame_joints = ints[at + 5 * n:at + 5 * n + n_frames]
    placements = floats[:12 * n].reshape((n, 3, 4))
    inertias = floats[12 * n:16 * n].reshape((n, 4))
    frame_placements = floats[16 * n:16 * n + 12 * n_frames].reshape((n_frames, 3, 4))
    liMi, oMi = scratch[:12 * n].reshape((n, 3, 4)), scratch[12 * n:24 * n].reshape((n, 3, 4))
    v = scratch[24 * n:24 * n + nv]
    soles = scratch[24 * n + nv:24 * n + nv + 4 * n_frames].reshape((n_frames, 4))
    for a in range(3):
        q[a] = base_position[a]
        q[3 + a] = base_quaternion[1 + a]
    q[6] = base_quaternion[0]
    x, y, z, w = q[3], q[4], q[5], q[6]
    norm = np.sqrt((x * x + z * z) + (y * y + w * w))  # Eigen's normalized: its packets' sum, a division
    R = np.empty((3, 4))
    quaternion_matrix(x / norm, y / norm, z / norm, w / norm, R)
    u0, u1, u2 = base_linear_velocity[0], base_linear_velocity[1], base_linear_velocity[2]
    for a in range(3):
        v[a] = _blas_rotate_back(R, u0, u1, u2, a)
        v[3 + a] = base_angular_velocity[a]
    for k in range(q_index.shape[0]):
        q[q_index[k]] = joint_positions[k]
        v[v_index[k]] = joint_velocities[k]
    forward_kinematics(q, joints, placements, liMi, oMi)
    com[:] = center_of_mass(joints, inertias, liMi)
    com_velocity(v, joints, inertias, liMi, com_vel)
    M = np.empty((3, 4))
    for f in range(frame_joints.shape[0]):
        se3_mul(oMi[frame_joints[f]], frame_placements[f], M)
        soles[f, 0], soles[f, 1], soles[f, 2], soles[f, 3] = M[0, 3], M[1, 3], M[1, 0], M[0, 0]


@numba.njit(cache=True)
def contact_torques(q, joints, placements, inertias, frame_joints, frame_placements, gravity, v_index, frames,
                    shares, zmp, com_acceleration, mass, g, liMi, oMi, J6, J, out):
    """``ContactLoads.torques`` in one call: into out (nu,) [N m], in actuator order (the joints'
    indices v_index (nu,) in v), the generalized gravity (gravity (3,) [m/s^2], the model's) minus
    J^T of each sole's wrench, at configuration q (nq,).

    frames (k,): the tree frames of the soles that carry the contact force, in the order of
    ``shares`` (k,) (their shares, summing to 1); zmp (2,) [m] in the world and com_acceleration
    (2,) [m/s^2] of the plan; mass [kg] and g [m/s^2] of the force m (c_ddot_x, c_ddot_y, g).
    liMi, oMi (n, 3, 4), J6 and J (6, nv): scratch."""
    forward_kinematics(q, joints, placements, liMi, oMi)
    _torques_at(joints, inertias, frame_joints, frame_placements, gravity, v_index, frames, shares, zmp, com_acceleration,
                mass, g, liMi, oMi, J6, J, out)


@numba.njit(cache=True)
def _torques_at(joints, inertias, frame_joints, frame_placements, gravity, v_index, frames, shares, zmp,
                com_acceleration, mass, g, liMi, oMi, J6, J, out):
    """``contact_torques`` at the configuration whose joint placements liMi, oMi (n, 3, 4) are given
    (read only); J6 and J (6, nv): scratch."""
    nv = J.shape[1]
    gravity_torques = np.empty(nv)
    generalized_gravity(joints, inertias, liMi, gravity, gravity_torques)
    for k in range(v_index.shape[0]):
        out[k] = gravity_torques[v_index[k]]
    joint_jacobians(joints, oMi, J6)
    ax, ay = com_acceleration[0], com_acceleration[1]
    zx, zy = zmp[0], zmp[1]
    fx, fy, fz = mass * ax, mass * ay, mass * g
    n_soles = frames.shape[0]
    oMf = np.empty((n_soles, 3, 4))
    mean_x = mean_y = 0.0  # the shares' mean of the soles' centres, summed in their order
    for s in range(n_soles):
        f = frames[s]
        se3_mul(oMi[frame_joints[f]], frame_placements[f], oMf[s])
        mean_x += shares[s] * oMf[s, 0, 3]
        mean_y += shares[s] * oMf[s, 1, 3]
    wrench = np.empty(6)
    for s in range(n_soles):
        share = shares[s]
        if share <= 0.0:
            continue
        sx, sy = oMf[s, 0, 3], oMf[s, 1, 3]
        rx = (sx + zx - mean_x) - sx  # the centre of pressure from the sole's centre (ContactLoads' sums)
        ry = (sy + zy - mean_y) - sy
        wrench[0], wrench[1], wrench[2] = share * fx, share * fy, share * fz
        wrench[3], wrench[4], wrench[5] = share * (ry * fz), share * -(rx * fz), share * (rx * fy - ry * fx)
        frame_jacobian(joints, frame_joints[frames[s]], oMf[s], J6, J, 0, False)
        for k in range(v_index.shape[0]):
            out[k] -= _blas_dot6(J, v_index[k], wrench)


@numba.njit(cache=True)
def _unpack(ints, floats, scratch):
    """The arrays that ``joint_command``'s packed arguments hold (``command.JointCommand`` packs
    them): ints = (n, n_frames, nu, n_limits, n_tasks, joints (n, 5), frame_joints (n_frames,),
    q_index (nu,), v_index (nu,)), floats = (damping, posture, mass, g, gravity (3,), placements
    (n, 3, 4), inertias (n, 4), frame_placements (n_frames, 3, 4), task_weights (n_tasks,),
    q_reference (nq,), lower, upper (n_limits,)); scratch: liMi, oMi (n, 3, 4), J6, J (6, nv)."""
    n, n_frames, nu, n_limits, n_tasks = ints[0], ints[1], ints[2], ints[3], ints[4]
    nq = n_limits + 7
    nv = nq - 1
    a = 5
    joints = ints[a:a + 5 * n].reshape((n, 5))
    a += 5 * n
    frame_joints = ints[a:a + n_frames]
    a += n_frames
    q_index = ints[a:a + nu]
    a += nu
    v_index = ints[a:a + nu]
    b = 7
    placements = floats[b:b + 12 * n].reshape((n, 3, 4))
    b += 12 * n
    inertias = floats[b:b + 4 * n].reshape((n, 4))
    b += 4 * n
    frame_placements = floats[b:b + 12 * n_frames].reshape((n_frames, 3, 4))
    b += 12 * n_frames
    task_weights = floats[b:b + n_tasks]
    b += n_tasks
    q_reference = floats[b:b + nq]
    b += nq
    lower = floats[b:b + n_limits]
    b += n_limits
    upper = floats[b:b + n_limits]
    c = 12 * n
    liMi, oMi = scratch[:c].reshape((n, 3, 4)), scratch[c:2 * c].reshape((n, 3, 4))
    J6, J = scratch[2 * c:2 * c + 6 * nv].reshape((6, nv)), scratch[2 * c + 6 * nv:2 * c + 12 * nv].reshape((6, nv))
    return (joints, frame_joints, q_index, v_index, placements, inertias, frame_placements, task_weights, q_reference,
            lower, upper, floats[4:7], liMi, oMi, J6, J)


@numba.njit(cache=True)
def joint_command(q0, ints, floats, work, scratch, com_target, sole_poses, torso_yaw, tolerance, max_iterations,
                  lm_scale, halvings, q_oldest, span, load_frames, shares, zmp, com_acceleration, q_out, targets,
                  velocities, torques):
    """A tick's joint command in one call: ``ik_kernels.ik_solve_poses`` from q0 (nq,) towards
    com_target (3,), sole_poses (n_feet, 4) and torso_yaw (its arguments, with the IK's tolerance,
    iterations, Levenberg-Marquardt scale and line-search halvings; the IK's workspace ``work``)
    into q_out (nq,); the joint targets (nu,) [rad] q_out[q_index] into ``targets`` and
    their velocity (targets - q_oldest) / span [rad/s] (span [s]) into ``velocities``; and, if
    load_frames (k,) is not empty, ``contact_torques`` at q_out (the soles load_frames, the IK's
    first frames, with their shares (k,), the plan's zmp (2,) [m] and com_acceleration (2,)
    [m/s^2]) into ``torques`` (nu,) [N m]. The constant arrays come packed (``_unpack``).
    Returns ik_solve's residuals, iterations and convergence."""
    (joints, frame_joints, q_index, v_index, placements, inertias, frame_placements, task_weights, q_reference, lower,
     upper, gravity, liMi, oMi, J6, J) = _unpack(ints, floats, scratch)
    res = ik_solve_poses(q0, joints, placements, inertias, frame_joints, frame_placements, com_target, sole_poses,
                         torso_yaw, task_weights, floats[0], lm_scale, floats[1], q_reference, lower, upper, tolerance,
                         max_iterations, halvings, work, q_out)
    for k in range(q_index.shape[0]):
        targets[k] = q_out[q_index[k]]
        velocities[k] = (targets[k] - q_oldest[k]) / span
    if load_frames.shape[0] > 0:  # at q_out, whose joint placements the IK's workspace keeps (its last evaluation)
        views = workspace_views(work, joints.shape[0], q_out.shape[0] - 1, frame_joints.shape[0])
        ik_liMi, ik_oMi = views[3], views[4]
        _torques_at(joints, inertias, frame_joints, frame_placements, gravity, v_index, load_frames, shares, zmp,
                    com_acceleration, floats[2], floats[3], ik_liMi, ik_oMi, J6, J, torques)
    return res


@numba.njit(cache=True)
def _dot2(a0, a1, b0, b1):
    """(a0, a1) . (b0, b1) as numpy's ``ndarray.dot`` of two contiguous 2-vectors: OpenBLAS's ddot
    tail on this machine, the second product fused into the first."""
    return _fma(a1, b1, a0 * b0)


@numba.njit(cache=True)
def tick_command(plan_state, jerks, first_period, T, tau, origin, com_height, h_over_g, com_measured, feedback,
                 left, right, stance, q0, ints, floats, work, scratch, tolerance, max_iterations, lm_scale, halvings,
                 q_oldest, span, loads, com, zmp, q_out, targets, velocities, torques):
    """A tick's command from the plan, as ``WalkingController.control`` computes it for flat soles:
    the plan's CoM state (3, 2) tau [s] after its start (``lipm.propagate`` of plan_state (3, 2) under
    jerks (N, 2), the first period first_period [s], then T), in the plan frame of origin (2,) [m] in
    the world; into com (3,) the CoM target at com_height [m] and into zmp (2,) the plan's ZMP
    c - h_over_g c_ddot [m], both in the world; the IK's CoM target com plus feedback times its error
    to com_measured (3,) [m] (not read where feedback is NaN: the target itself); the soles' targets
    left, right (4,) x, y, z [m], yaw [rad] in the world, the torso's yaw their mean; the contact
    force's shares (``load.weight_shares``: all on the sole of row ``stance``, 0 left or 1 right, or
    split by where the ZMP lies between the soles where stance is -1); then ``joint_command`` with
    them (its other arguments; the loads' torques where ``loads``). Returns ``joint_command``'s."""
    planned = propagate(plan_state, jerks, first_period, T, tau)
    px, py, ax, ay = planned[0, 0], planned[0, 1], planned[2, 0], planned[2, 1]
    ox, oy = origin[0], origin[1]
    cx, cy = px + ox, py + oy
    com[0], com[1], com[2] = cx, cy, com_height
    zmp[0], zmp[1] = px - h_over_g * ax + ox, py - h_over_g * ay + oy
    com_ik = com.copy()
    if not np.isnan(feedback):
        com_ik[0] = cx + feedback * (cx - com_measured[0])
        com_ik[1] = cy + feedback * (cy - com_measured[1])
    sole_poses = np.empty((2, 4))
    for a in range(4):
        sole_poses[0, a], sole_poses[1, a] = left[a], right[a]
    yaw = (0.0 + left[3] + right[3]) / 2  # (Python's sum from 0, in either order the same)
    if not loads:
        frames, shares = np.zeros(0, dtype=np.int64), np.zeros(0)
    elif stance >= 0:
        frames, shares = np.full(1, stance, dtype=np.int64), np.ones(1)
    else:
        ux, uy = left[0] - right[0], left[1] - right[1]
        share = _dot2(zmp[0] - right[0], zmp[1] - right[1], ux, uy) / _dot2(ux, uy, ux, uy)
        if 0.0 > share:  # (Python's min(max(share, 0.0), 1.0), NaN kept)
            share = 0.0
        if 1.0 < share:
            share = 1.0
        frames, shares = np.arange(2), np.empty(2)
        shares[0], shares[1] = share, 1.0 - share
    acceleration = np.empty(2)
    acceleration[0], acceleration[1] = ax, ay
    return joint_command(q0, ints, floats, work, scratch, com_ik, sole_poses, yaw, tolerance, max_iterations, lm_scale,
                         halvings, q_oldest, span, frames, shares, zmp, acceleration, q_out, targets, velocities,
                         torques)


@numba.njit(cache=True)
def replan_states(com, com_velocity, origin, plan_state, jerks, first_period, T, tau, w_steps, w_state, stance, lateral,
                  feedback, predicted, steps_state, state):
    """A re-plan's initial states, as ``WalkingController.replan`` and ``_blend`` compute them: into
    predicted (3, 2) the plan's CoM state tau [s] after its start (``lipm.propagate`` of plan_state
    (3, 2) under jerks (N, 2), the first period first_period [s], then T); into steps_state and
    state (3, 2) its position and velocity moved towards the measured ones (com, com_velocity (3,)
    [m, m/s] in the world, the position into the plan frame of origin (2,) [m]) by the weights
    w_steps and w_state (the footstep QP's and the CoM plan's), its acceleration kept. Plan frame.

    Returns the swing reach's CoM offset [m] (``WalkingController.swing_reach``): the predicted CoM
    in the world, corrected by feedback times its error to com, from the stance sole (stance (>= 2,)
    x, y [m] in the world) along ``lateral`` (2,) (NaN where lateral is empty: no swing reach)."""
    predicted[:, :] = propagate(plan_state, jerks, first_period, T, tau)
    for a in range(2):
        m, n = com[a] - origin[a], com_velocity[a]
        p, v, acceleration = predicted[0, a], predicted[1, a], predicted[2, a]
        steps_state[0, a], steps_state[1, a], steps_state[2, a] = p + w_steps * (m - p), v + w_steps * (n - v), acceleration
        state[0, a], state[1, a], state[2, a] = p + w_state * (m - p), v + w_state * (n - v), acceleration
    if lateral.shape[0] == 0:
        return np.nan
    px, py = predicted[0, 0] + origin[0], predicted[0, 1] + origin[1]
    return _dot2(lateral[0], lateral[1], px + feedback * (px - com[0]) - stance[0], py + feedback * (py - com[1]) - stance[1])
