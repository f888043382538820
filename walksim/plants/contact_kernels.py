"""The compiled kernels of ``sensing``: contact forces, ZMP and support polygon from MuJoCo's
contact arrays (they run at every control tick). numpy and numba only, so that the wheel's build
compiles them ahead of time (``walksim._aot``) without MuJoCo."""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def sole_contact_forces(geom, frame, efc_address, dim, friction, efc_force, pyramidal, sole_ids):
    """(contact rows, world-z force of each, index into sole_ids) of the contacts of a sole."""
    n = geom.shape[0]
    rows = np.empty(n, dtype=np.int64)
    forces = np.empty(n)
    side = np.empty(n, dtype=np.int64)
    k = 0
    f = np.zeros(6)
    for i in range(n):
        which = -1
        for s in range(sole_ids.shape[0]):
            if geom[i, 0] == sole_ids[s] or geom[i, 1] == sole_ids[s]:
                which = s
                break
        if which < 0:
            continue
        adr, d = efc_address[i], dim[i]
        f[:] = 0.0
        if d == 1 or not pyramidal:
            for j in range(d):
                f[j] = efc_force[adr + j]
        else:  # mju_decodePyramid: normal = sum of the edges, friction = scaled differences
            for j in range(d - 1):
                a, b = efc_force[adr + 2 * j], efc_force[adr + 2 * j + 1]
                f[0] += a + b
                f[j + 1] = (a - b) * friction[i, j]
        fz = 0.0
        for j in range(3):
            fz += frame[i, 3 * j + 2] * f[j]
        rows[k], forces[k], side[k] = i, abs(fz), which
        k += 1
    return rows[:k].copy(), forces[:k].copy(), side[:k].copy()


@numba.njit(cache=True)
def box_bottom_corners(geom_xpos, geom_xmat, geom_size, geoms):
    out = np.empty((4 * geoms.shape[0], 2))
    signs = ((1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0))
    for n in range(geoms.shape[0]):
        pos, xmat, half = geom_xpos[geoms[n]], geom_xmat[geoms[n]], geom_size[geoms[n]]
        for c in range(4):
            local = (signs[c][0] * half[0], signs[c][1] * half[1], -half[2])
            for a in range(2):
                out[4 * n + c, a] = (pos[a] + xmat[3 * a] * local[0] + xmat[3 * a + 1] * local[1]
                                     + xmat[3 * a + 2] * local[2])
    return out


@numba.njit(cache=True)
def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (monotone chain) of planar points (k, 2); collinear points dropped."""
    n = points.shape[0]
    # Sorted by x, then y, ties in input order: an insertion sort (at most 8 points here), since
    # numba's stable argsort took a tenth of the cold compile time.
    pts = points.copy()
    for i in range(1, n):
        x, y = pts[i, 0], pts[i, 1]
        j = i - 1
        while j >= 0 and (pts[j, 0] > x or (pts[j, 0] == x and pts[j, 1] > y)):
            pts[j + 1, 0], pts[j + 1, 1] = pts[j, 0], pts[j, 1]
            j -= 1
        pts[j + 1, 0], pts[j + 1, 1] = x, y
    if n <= 2:
        return pts.copy()
    hull = np.empty((2 * n, 2))
    m = 0
    for rev in range(2):
        start = m
        for j in range(n):
            p = pts[n - 1 - j] if rev else pts[j]
            while m >= start + 2:
                o, a = hull[m - 2], hull[m - 1]
                if (a[0] - o[0]) * (p[1] - o[1]) - (a[1] - o[1]) * (p[0] - o[0]) > 1e-18:
                    break
                m -= 1
            hull[m] = p
            m += 1
        m -= 1  # the last point of each chain starts the other
    return hull[:m].copy()


@numba.njit(cache=True)
def polygon_margin(point: np.ndarray, hull: np.ndarray) -> float:
    """Signed distance [m] of a point inside a convex CCW polygon (positive inside, negative outside)."""
    n = hull.shape[0]
    if n < 3:
        return -np.inf
    inside = np.inf
    outside = np.inf
    is_outside = False
    for i in range(n):
        ax, ay = hull[i, 0], hull[i, 1]
        ex, ey = hull[(i + 1) % n, 0] - ax, hull[(i + 1) % n, 1] - ay
        length = np.hypot(ex, ey)
        px, py = point[0] - ax, point[1] - ay
        signed = (px * ey - py * ex) / length  # > 0 outside the edge's line
        if signed > 0:
            is_outside = True
        inside = min(inside, -signed)
        t = min(max((px * ex + py * ey) / (length * length), 0.0), 1.0)
        outside = min(outside, np.hypot(px - t * ex, py - t * ey))
    return -outside if is_outside else inside


# The contact fields are strided views of MuJoCo's contact structs, contiguous only with 0 or 1
# contact: without a signature numba compiled the kernel twice (one per layout); copying them
# contiguous cost 15 us a tick. Its signature in ``walksim._aot`` takes any layout (A) of MuJoCo's dtypes.
@numba.njit(cache=True)
def sense(geom, frame, efc_address, dim, friction, pos, efc_force, pyramidal, sole_ids, geom_xpos, geom_xmat,
           geom_size):
    """(zmp (2,) or NaN, normal force per sole (n_soles,), hull (k, 2), margin) of ``sense_soles``."""
    rows, forces, side = sole_contact_forces(geom, frame, efc_address, dim, friction, efc_force, pyramidal, sole_ids)
    n_soles = sole_ids.shape[0]
    force = np.zeros(n_soles)
    touching = np.zeros(n_soles, dtype=np.bool_)
    zmp = np.zeros(2)
    total = 0.0
    for c in range(rows.shape[0]):
        force[side[c]] += forces[c]
        touching[side[c]] = True
        zmp[0] += forces[c] * pos[rows[c], 0]
        zmp[1] += forces[c] * pos[rows[c], 1]
        total += forces[c]
    hull = convex_hull(box_bottom_corners(geom_xpos, geom_xmat, geom_size, sole_ids[touching]))
    if total <= 1e-6:
        zmp[:] = np.nan
        return zmp, force, hull, np.nan
    zmp /= total
    return zmp, force, hull, polygon_margin(zmp, hull)


@numba.njit(cache=True)
def floor_touch(pairs, floor, soles):
    """The first geom other than a sole in contact with the floor, or -1 (``pairs``: (ncon, 2)
    geom ids of the contacts; ``soles``: (ngeom,) bool mask). Compiled: it runs every control
    tick (1 us; 15 us as a Python loop)."""
    for i in range(pairs.shape[0]):
        a, b = pairs[i, 0], pairs[i, 1]
        other = b if a == floor else (a if b == floor else -1)
        if other >= 0 and not soles[other]:
            return other
    return -1


# One crossing from Python per control tick (``MujocoPlant._measure``): the soles' sensing, the
# measurement's arrays and the fall criteria's inputs cost one call instead of three, and the
# MjData views are read once each. Its signature in ``walksim._aot``: the contact fields any layout
# (as ``sense``'s), MuJoCo's state arrays C-contiguous (views of MjData's own buffer).
@numba.njit(cache=True)
def plant_state(geom, frame, efc_address, dim, friction, pos, efc_force, pyramidal, sole_ids, geom_xpos, geom_xmat,
                geom_size, qpos, qvel, qpos_index, qvel_index, floor, soles, xmat, subtree_com, torso):
    """What ``MujocoPlant`` reads of MuJoCo's state after its steps, in one call.

    Args:
        geom ... geom_size: as ``sense``.
        qpos, qvel: (nq,), (nv,) MuJoCo's state [m, rad; m/s, rad/s] (a free joint first).
        qpos_index, qvel_index: (nu,) the actuated joints' entries in qpos and qvel.
        floor, soles: as ``floor_touch`` (the floor's geom id; (ngeom,) True for a sole).
        xmat: (nbody, 9) the bodies' rotations in the world; subtree_com: (nbody, 3) [m].
        torso: the torso's body id.

    Returns:
        zmp, force, hull, margin: as ``sense``;
        base_position (3,) [m], base_quaternion (4,) w x y z, base_linear_velocity (3,) [m/s] in
        the world, base_angular_velocity (3,) [rad/s] in the base, joint_positions (nu,) [rad],
        joint_velocities (nu,) [rad/s]: copies of qpos and qvel's entries;
        finite: whether every qpos is finite; touch: ``floor_touch``'s geom (or -1);
        torso_z: xmat[torso, 8], the cosine of the torso's tilt; com_z: subtree_com[1, 2] [m].
    """
    zmp, force, hull, margin = sense(geom, frame, efc_address, dim, friction, pos, efc_force, pyramidal, sole_ids,
                                     geom_xpos, geom_xmat, geom_size)
    base_position, base_quaternion = qpos[0:3].copy(), qpos[3:7].copy()
    base_linear_velocity, base_angular_velocity = qvel[0:3].copy(), qvel[3:6].copy()
    nu = qpos_index.shape[0]
    joint_positions, joint_velocities = np.empty(nu), np.empty(nu)
    for j in range(nu):
        joint_positions[j] = qpos[qpos_index[j]]
        joint_velocities[j] = qvel[qvel_index[j]]
    finite = True
    for i in range(qpos.shape[0]):
        if not np.isfinite(qpos[i]):
            finite = False
            break
    return (zmp, force, hull, margin, base_position, base_quaternion, base_linear_velocity, base_angular_velocity,
            joint_positions, joint_velocities, finite, floor_touch(geom, floor, soles), xmat[torso, 8],
            subtree_com[1, 2])


@numba.njit(cache=True)
def tilt_degrees(torso_z: float) -> float:
    """Angle [deg] between the torso's z axis and the world's, from the former's world z (clipped
    to [-1, 1]); math.degrees' product, so that Python (``tilt_degrees.py_func``) and kernels agree
    to the bit."""
    return math.acos(min(max(torso_z, -1.0), 1.0)) * (180.0 / math.pi)
