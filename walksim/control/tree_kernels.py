"""Compiled kinematics of a free-flyer tree of revolute joints (``tree.KinematicTree``'s arrays).

Forward kinematics, centre of mass, task-frame placements, world joint Jacobians, the CoM
Jacobian and the free flyer's integration, each computed as Pinocchio computes it (the same
formulas in the same order of operations: ``forwardKinematics``, ``centerOfMass``,
``computeJointJacobians``, ``jacobianCenterOfMass``, ``getFrameJacobian`` in LOCAL_WORLD_ALIGNED,
``integrate``), so that the IK's numbers do not depend on which of the two computed them beyond
round-off. numpy and numba only (compiled ahead of time, ``walksim._aot``).

Placements are (3, 4) arrays [R | p]: rotation and translation [m] of a frame in its parent's.
Velocities and Jacobian columns are (linear, angular) as in Pinocchio, v = (v, w).
"""

from __future__ import annotations

import numba
import numpy as np

FREE_FLYER = 0  # joint types of ``KinematicTree.joints``
REVOLUTE = 1

_EPS = np.finfo(np.float64).eps
_TAYLOR = _EPS ** (1.0 / 4.0)  # Pinocchio's TaylorSeriesExpansion<double>::precision<3>()


@numba.njit(cache=True)
def dot_row(M, a, x0, x1, x2):
    """Row a of M (3, >=3) times x, summed as Eigen sums a fixed 3x3 product's rows: rows 0 and 1
    in packets, left to right; row 2 by its reduction, (M_20 x_0) + (M_21 x_1 + M_22 x_2)."""
    if a == 2:
        return M[2, 0] * x0 + (M[2, 1] * x1 + M[2, 2] * x2)
    return M[a, 0] * x0 + M[a, 1] * x1 + M[a, 2] * x2


@numba.njit(cache=True)
def se3_mul(A, B, out):
    """out = A B for placements (3, 4) [R | p]: R = R_A R_B, p = p_A + R_A p_B (out distinct from A, B)."""
    for j in range(4):
        b0, b1, b2 = B[0, j], B[1, j], B[2, j]
        for i in range(3):
            out[i, j] = dot_row(A, i, b0, b1, b2)
    for i in range(3):
        out[i, 3] += A[i, 3]


@numba.njit(cache=True)
def quaternion_matrix(x, y, z, w, out):
    """The rotation (3, 3) into out[:, :3] of a unit quaternion, as Eigen's toRotationMatrix."""
    tx, ty, tz = 2.0 * x, 2.0 * y, 2.0 * z
    twx, twy, twz = tx * w, ty * w, tz * w
    txx, txy, txz = tx * x, ty * x, tz * x
    tyy, tyz, tzz = ty * y, tz * y, tz * z
    out[0, 0] = 1.0 - (tyy + tzz)
    out[0, 1] = txy - twz
    out[0, 2] = txz + twy
    out[1, 0] = txy + twz
    out[1, 1] = 1.0 - (txx + tzz)
    out[1, 2] = tyz - twx
    out[2, 0] = txz - twy
    out[2, 1] = tyz + twx
    out[2, 2] = 1.0 - (txx + tyy)


@numba.njit(cache=True)
def forward_kinematics(q, joints, placements, liMi, oMi):
    """Fill liMi and oMi (n, 3, 4): each joint's placement in its parent's frame and in the world
    at the configuration q (nq,) (Pinocchio's q: free flyer position, quaternion x y z w, angles [rad])."""
    M = np.zeros((3, 4))
    for i in range(1, joints.shape[0]):
        parent, kind, axis, iq = joints[i, 0], joints[i, 1], joints[i, 2], joints[i, 3]
        P, L = placements[i], liMi[i]
        if kind == FREE_FLYER:
            quaternion_matrix(q[iq + 3], q[iq + 4], q[iq + 5], q[iq + 6], M)
            for a in range(3):
                M[a, 3] = q[iq + a]
            se3_mul(P, M, L)
        else:
            # SE3 times a rotation about axis a (Pinocchio's TransformRevolute::se3Action): column a
            # kept, the next one c col_b + s col_c, the third their cross product.
            s, c = np.sin(q[iq]), np.cos(q[iq])
            a, b, d = axis, (axis + 1) % 3, (axis + 2) % 3
            if axis == 1:  # Pinocchio's order for y: column z from z and x, then x = y cross z
                for r in range(3):
                    L[r, 2] = c * P[r, 2] + s * P[r, 0]
                    L[r, 1] = P[r, 1]
                _cross_cols(L, 1, 2, 0)
            else:  # x: y = c y + s z, z = x cross y; z: x = c x + s y, y = z cross x
                for r in range(3):
                    L[r, a] = P[r, a]
                    L[r, b] = c * P[r, b] + s * P[r, d]
                _cross_cols(L, a, b, d)
            for r in range(3):
                L[r, 3] = P[r, 3]
        if parent > 0:
            se3_mul(oMi[parent], L, oMi[i])
        else:
            oMi[i, :, :] = L


@numba.njit(cache=True)
def _cross_cols(M, a, b, out):
    """Column ``out`` of M = column a cross column b."""
    M[0, out] = M[1, a] * M[2, b] - M[2, a] * M[1, b]
    M[1, out] = M[2, a] * M[0, b] - M[0, a] * M[2, b]
    M[2, out] = M[0, a] * M[1, b] - M[1, a] * M[0, b]


@numba.njit(cache=True)
def center_of_mass(joints, inertias, liMi):
    """The CoM (3,) [m] in the world from the joint placements liMi, as Pinocchio's centerOfMass:
    each subtree's mass-weighted CoM in its joint's frame, summed towards the root."""
    n = joints.shape[0]
    mass = np.zeros(n)
    com = np.zeros((n, 3))
    for i in range(1, n):
        m = inertias[i, 0]
        mass[i] = m
        for a in range(3):
            com[i, a] = m * inertias[i, 1 + a]
    for i in range(n - 1, 0, -1):
        parent = joints[i, 0]
        L = liMi[i]
        mass[parent] += mass[i]
        for a in range(3):
            com[parent, a] += dot_row(L, a, com[i, 0], com[i, 1], com[i, 2]) + mass[i] * L[a, 3]
    out = np.empty(3)
    for a in range(3):
        out[a] = com[0, a] / mass[0]
    return out


@numba.njit(cache=True)
def joint_jacobians(joints, oMi, J6):
    """Fill J6 (6, nv): each joint's motion subspace in the world frame at the origin (Pinocchio's
    data.J after computeJointJacobians), (linear, angular) rows."""
    for i in range(1, joints.shape[0]):
        kind, axis, iv = joints[i, 1], joints[i, 2], joints[i, 4]
        M = oMi[i]
        if kind == FREE_FLYER:  # the action matrix [R, [p]x R; 0, R]
            for k in range(3):
                for r in range(3):
                    J6[r, iv + k] = M[r, k]
                    J6[3 + r, iv + k] = 0.0
                    J6[3 + r, iv + 3 + k] = M[r, k]
                _cross_into(M[0, 3], M[1, 3], M[2, 3], M[0, k], M[1, k], M[2, k], J6, iv + 3 + k)
        else:
            for r in range(3):
                J6[3 + r, iv] = M[r, axis]
            _cross_into(M[0, 3], M[1, 3], M[2, 3], M[0, axis], M[1, axis], M[2, axis], J6, iv)


@numba.njit(cache=True)
def _cross_into(a0, a1, a2, b0, b1, b2, J, col):
    """J[:3, col] = a cross b."""
    J[0, col] = a1 * b2 - a2 * b1
    J[1, col] = a2 * b0 - a0 * b2
    J[2, col] = a0 * b1 - a1 * b0


@numba.njit(cache=True)
def com_jacobian(joints, inertias, oMi, J6, Jcom):
    """Fill Jcom (3, nv) [m/rad or 1], the CoM's world Jacobian, from the world joint placements
    and Jacobians, as Pinocchio's jacobianCenterOfMass: column of joint i = (m_i v - c_i x w) / m,
    m_i and c_i the subtree's mass and mass-weighted CoM (world)."""
    n = joints.shape[0]
    mass = np.zeros(n)
    com = np.zeros((n, 3))
    for i in range(1, n):
        m = inertias[i, 0]
        mass[i] = m
        M = oMi[i]
        for a in range(3):
            com[i, a] = m * (dot_row(M, a, inertias[i, 1], inertias[i, 2], inertias[i, 3]) + M[a, 3])
    for i in range(n - 1, 0, -1):
        parent = joints[i, 0]
        for a in range(3):
            com[parent, a] += com[i, a]
        mass[parent] += mass[i]
        iv = joints[i, 4]
        ncols = 6 if joints[i, 1] == FREE_FLYER else 1
        c0, c1, c2 = com[i, 0], com[i, 1], com[i, 2]
        m = mass[i]
        for col in range(iv, iv + ncols):
            w0, w1, w2 = J6[3, col], J6[4, col], J6[5, col]
            Jcom[0, col] = m * J6[0, col] - (c1 * w2 - c2 * w1)
            Jcom[1, col] = m * J6[1, col] - (c2 * w0 - c0 * w2)
            Jcom[2, col] = m * J6[2, col] - (c0 * w1 - c1 * w0)
    total = mass[0]
    for a in range(3):
        for col in range(Jcom.shape[1]):
            Jcom[a, col] /= total


@numba.njit(cache=True)
def frame_jacobian(joints, frame_joint, oMf, J6, J, row, angular_only):
    """Fill J[row:row + 6] (or J[row:row + 3], angular only) with the frame's Jacobian in
    LOCAL_WORLD_ALIGNED (world axes, at the frame's origin oMf[:, 3]): the columns of the joints
    from the frame's joint to the root, the others zero (as getFrameJacobian)."""
    rows = 3 if angular_only else 6
    for r in range(row, row + rows):
        for col in range(J.shape[1]):
            J[r, col] = 0.0
    p0, p1, p2 = oMf[0, 3], oMf[1, 3], oMf[2, 3]
    j = frame_joint
    while j > 0:
        iv = joints[j, 4]
        ncols = 6 if joints[j, 1] == FREE_FLYER else 1
        for col in range(iv, iv + ncols):
            w0, w1, w2 = J6[3, col], J6[4, col], J6[5, col]
            if angular_only:
                J[row, col], J[row + 1, col], J[row + 2, col] = w0, w1, w2
            else:
                J[row, col] = J6[0, col] - (p1 * w2 - p2 * w1)
                J[row + 1, col] = J6[1, col] - (p2 * w0 - p0 * w2)
                J[row + 2, col] = J6[2, col] - (p0 * w1 - p1 * w0)
                J[row + 3, col], J[row + 4, col], J[row + 5, col] = w0, w1, w2
        j = joints[j, 0]


@numba.njit(cache=True)
def quaternion_product(ax, ay, az, aw, bx, by, bz, bw):
    """a b (x, y, z, w), summed as Eigen's SSE2 quaternion product does."""
    return ((aw * bx + ay * bz) - (az * by - ax * bw), (aw * by + ay * bw) + (az * bx - ax * bz),
            (aw * bz - ay * bx) + (az * bw + ax * by), (aw * bw - ay * by) - (az * bz + ax * bx))


@numba.njit(cache=True)
def integrate(joints, q, dv, out):
    """out (nq,) = q (+) dv (nv,): the free flyer moved by the exponential of the twist dv[:6]
    (linear, angular; in the base frame), the revolute angles by dv (Pinocchio's integrate, with
    its quaternion exp6, product and first-order renormalisation)."""
    for i in range(1, joints.shape[0]):
        kind, iq, iv = joints[i, 1], joints[i, 3], joints[i, 4]
        if kind != FREE_FLYER:
            out[iq] = q[iq] + dv[iv]
            continue
        v0, v1, v2 = dv[iv], dv[iv + 1], dv[iv + 2]
        w0, w1, w2 = dv[iv + 3], dv[iv + 4], dv[iv + 5]
        # exp6: translation part
        sq = w0 * w0 + w1 * w1 + w2 * w2
        t2 = sq + _EPS * _EPS
        t = np.sqrt(t2)
        st, ct = np.sin(t), np.cos(t)
        inv_t2 = 1.0 / t2
        if t < _TAYLOR:
            alpha_wxv, alpha_w2 = 0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0
        else:
            alpha_wxv, alpha_w2 = (1.0 - ct) * inv_t2, (t - st) * inv_t2 / t
        x0, x1, x2 = w1 * v2 - w2 * v1, w2 * v0 - w0 * v2, w0 * v1 - w1 * v0  # w x v
        y0, y1, y2 = w1 * x2 - w2 * x1, w2 * x0 - w0 * x2, w0 * x1 - w1 * x0  # w x (w x v)
        e0 = v0 + alpha_wxv * x0 + alpha_w2 * y0
        e1 = v1 + alpha_wxv * x1 + alpha_w2 * y1
        e2 = v2 + alpha_wxv * x2 + alpha_w2 * y2
        # exp3: the rotation's quaternion (b)
        if sq > _TAYLOR:
            ta = np.sqrt(sq + _EPS * _EPS)
            ha = 0.5 * ta
            sh = np.sin(ha)
            bw, bx, by, bz = np.cos(ha), sh * (w0 / ta), sh * (w1 / ta), sh * (w2 / ta)
        else:
            h = sq / 4.0
            k = 0.5 * (1.0 - h / 6.0 + h * h / 120.0)
            bw, bx, by, bz = 1.0 - h / 2.0 + h * h / 24.0, k * w0, k * w1, k * w2
        # position: the base quaternion a rotates the exp's translation (Eigen's a * v)
        ax, ay, az, aw = q[iq + 3], q[iq + 4], q[iq + 5], q[iq + 6]
        u0, u1, u2 = ay * e2 - az * e1, az * e0 - ax * e2, ax * e1 - ay * e0
        u0, u1, u2 = u0 + u0, u1 + u1, u2 + u2
        out[iq] = (e0 + aw * u0 + (ay * u2 - az * u1)) + q[iq]
        out[iq + 1] = (e1 + aw * u1 + (az * u0 - ax * u2)) + q[iq + 1]
        out[iq + 2] = (e2 + aw * u2 + (ax * u1 - ay * u0)) + q[iq + 2]
        # orientation: a b as Eigen's SSE2 quaternion product (its order of the sums), the sign
        # towards a, first-order renormalised with the squared norm summed as Eigen's packets do
        rx, ry, rz, rw = quaternion_product(ax, ay, az, aw, bx, by, bz, bw)
        if (rx * ax + rz * az) + (ry * ay + rw * aw) < 0.0:
            rx, ry, rz, rw = -rx, -ry, -rz, -rw
        n2 = (rx * rx + rz * rz) + (ry * ry + rw * rw)
        alpha = (3.0 - n2) / 2.0
        out[iq + 3], out[iq + 4], out[iq + 5], out[iq + 6] = rx * alpha, ry * alpha, rz * alpha, rw * alpha


@numba.njit(cache=True)
def generalized_gravity(joints, inertias, liMi, gravity, g):
    """Fill g (nv,) [N m, N] with the generalized gravity from the joint placements liMi, as
    Pinocchio's computeGeneralizedGravity (RNEA at v = a = 0): forward, each body's acceleration
    -gravity (3,) [m/s^2, world] in its joint's frame (``actInv``) and its weight m a at its CoM;
    backward, each subtree's force summed towards the root (``act``) and projected on the joint's
    axes. The angular accelerations are zero, so the rotational inertias do not enter."""
    n = joints.shape[0]
    a = np.empty((n, 3))  # each joint's linear acceleration, its frame
    f = np.empty((n, 6))  # force (linear, angular) of the body, then of its subtree, its joint's frame
    a[0, 0], a[0, 1], a[0, 2] = -gravity[0], -gravity[1], -gravity[2]
    for i in range(1, n):
        L = liMi[i]
        x0, x1, x2 = a[joints[i, 0], 0], a[joints[i, 0], 1], a[joints[i, 0], 2]
        for r in range(3):  # R^T x, Eigen's transposed 3x3 product: left to right
            a[i, r] = L[0, r] * x0 + L[1, r] * x1 + L[2, r] * x2
        m, c0, c1, c2 = inertias[i, 0], inertias[i, 1], inertias[i, 2], inertias[i, 3]
        f0, f1, f2 = m * a[i, 0], m * a[i, 1], m * a[i, 2]
        f[i, 0], f[i, 1], f[i, 2] = f0, f1, f2
        f[i, 3], f[i, 4], f[i, 5] = c1 * f2 - c2 * f1, c2 * f0 - c0 * f2, c0 * f1 - c1 * f0  # c x f
    for i in range(n - 1, 0, -1):
        parent, kind, axis, iv = joints[i, 0], joints[i, 1], joints[i, 2], joints[i, 4]
        if kind == FREE_FLYER:
            for k in range(6):
                g[iv + k] = f[i, k]
        else:
            g[iv] = f[i, 3 + axis]
        if parent > 0:  # the parent's frame: R f and R tau + p x (R f)
            L = liMi[i]
            l0, l1, l2 = dot_row(L, 0, f[i, 0], f[i, 1], f[i, 2]), dot_row(L, 1, f[i, 0], f[i, 1], f[i, 2]), \
                dot_row(L, 2, f[i, 0], f[i, 1], f[i, 2])
            n0, n1, n2 = dot_row(L, 0, f[i, 3], f[i, 4], f[i, 5]), dot_row(L, 1, f[i, 3], f[i, 4], f[i, 5]), \
                dot_row(L, 2, f[i, 3], f[i, 4], f[i, 5])
            p0, p1, p2 = L[0, 3], L[1, 3], L[2, 3]
            f[parent, 0] += l0
            f[parent, 1] += l1
            f[parent, 2] += l2
            f[parent, 3] += n0 + (p1 * l2 - p2 * l1)
            f[parent, 4] += n1 + (p2 * l0 - p0 * l2)
            f[parent, 5] += n2 + (p0 * l1 - p1 * l0)


@numba.njit(cache=True)
def com_velocity(v, joints, inertias, liMi, out):
    """Fill out (3,) [m/s] with the CoM's velocity in the world at the velocity v (nv,)
    (Pinocchio's: the free flyer's linear and angular velocity in the base frame, the joints'
    rates [rad/s]) and the joint placements liMi, as Pinocchio's forwardKinematics (each joint's
    spatial velocity, its frame) and centerOfMass at the velocity level: sum of m_i (w_i x c_i +
    v_i), rotated towards the root, over the total mass."""
    n = joints.shape[0]
    vel = np.zeros((n, 6))  # each joint's velocity (linear, angular), its frame
    vcom = np.zeros((n, 3))
    mass = np.zeros(n)
    for i in range(1, n):
        parent, kind, axis, iv = joints[i, 0], joints[i, 1], joints[i, 2], joints[i, 4]
        if kind == FREE_FLYER:
            for k in range(6):
                vel[i, k] = v[iv + k]
        else:
            vel[i, 3 + axis] = v[iv]
        if parent > 0:  # += the parent's velocity in this frame: R^T (v - p x w), R^T w
            L, w = liMi[i], vel[parent]
            p0, p1, p2 = L[0, 3], L[1, 3], L[2, 3]
            d0 = w[0] - (p1 * w[5] - p2 * w[4])
            d1 = w[1] - (p2 * w[3] - p0 * w[5])
            d2 = w[2] - (p0 * w[4] - p1 * w[3])
            for r in range(3):
                vel[i, r] += L[0, r] * d0 + L[1, r] * d1 + L[2, r] * d2
                vel[i, 3 + r] += L[0, r] * w[3] + L[1, r] * w[4] + L[2, r] * w[5]
        m, c0, c1, c2 = inertias[i, 0], inertias[i, 1], inertias[i, 2], inertias[i, 3]
        mass[i] = m
        w0, w1, w2 = vel[i, 3], vel[i, 4], vel[i, 5]
        vcom[i, 0] = m * ((w1 * c2 - w2 * c1) + vel[i, 0])
        vcom[i, 1] = m * ((w2 * c0 - w0 * c2) + vel[i, 1])
        vcom[i, 2] = m * ((w0 * c1 - w1 * c0) + vel[i, 2])
    for i in range(n - 1, 0, -1):
        parent = joints[i, 0]
        L = liMi[i]
        mass[parent] += mass[i]
        x0, x1, x2 = vcom[i, 0], vcom[i, 1], vcom[i, 2]
        for a in range(3):
            vcom[parent, a] += dot_row(L, a, x0, x1, x2)
    for a in range(3):
        out[a] = vcom[0, a] / mass[0]
