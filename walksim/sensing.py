"""What a robot could measure, computed from the MuJoCo state: CoM, contact forces, ZMP.

The controller reads the simulated robot only through these functions (joint and base state,
contact forces); it never sees the push schedule. They run at every control tick, so the loops are
compiled with numba.
"""

from __future__ import annotations

import mujoco
import numba
import numpy as np


def sole_contacts(model: mujoco.MjModel, data: mujoco.MjData, sole_geoms: dict[str, int]):
    """Contact points (k, 3) in the world [m], normal forces (k,) [N] and side of each sole contact.

    The force of each contact is decoded from the constraint forces as ``mj_contactForce`` does
    (pyramidal or elliptic cones) and projected on the world z axis.
    """
    if data.ncon == 0:
        return np.zeros((0, 3)), np.zeros(0), []
    sides = list(sole_geoms)
    c = data.contact
    rows, forces, side = _sole_contact_forces(
        c.geom, c.frame, c.efc_address, c.dim, c.friction, data.efc_force,
        model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL, np.array([sole_geoms[s] for s in sides]),
    )
    return c.pos[rows], forces, [sides[i] for i in side]


@numba.njit(cache=True)
def _sole_contact_forces(geom, frame, efc_address, dim, friction, efc_force, pyramidal, sole_ids):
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


def sole_corners(model: mujoco.MjModel, data: mujoco.MjData, geoms) -> np.ndarray:
    """(4 k, 2) planar corners in the world of the bottom faces of k box sole geoms [m]."""
    return _box_bottom_corners(data.geom_xpos, data.geom_xmat, model.geom_size, np.atleast_1d(np.asarray(geoms, dtype=np.int64)))


@numba.njit(cache=True)
def _box_bottom_corners(geom_xpos, geom_xmat, geom_size, geoms):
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


def zmp_from_contacts(points: np.ndarray, forces: np.ndarray) -> np.ndarray | None:
    """ZMP on a flat floor: the normal-force-weighted mean of the contact points, (2,) [m]."""
    total = forces.sum()
    if total <= 1e-6:
        return None
    return (points[:, :2] * forces[:, None]).sum(axis=0) / total


@numba.njit(cache=True)
def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (monotone chain) of planar points (k, 2); collinear points dropped."""
    n = points.shape[0]
    order = np.argsort(points[:, 1], kind="mergesort")
    order = order[np.argsort(points[order, 0], kind="mergesort")]  # by x, then y
    pts = points[order]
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
