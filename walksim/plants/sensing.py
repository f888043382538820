"""What a robot could measure, computed from the MuJoCo state: CoM, contact forces, ZMP.

The controller reads the simulated robot only through these functions (joint and base state,
contact forces); it never sees the push schedule. They run at every control tick, so the loops are
compiled with numba.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numba
import numpy as np


@dataclass
class SoleSensing:
    """What the soles' contacts measure at one instant (world frame).

    Attributes:
        zmp: (2,) ZMP on the flat floor [m] (the normal-force-weighted mean of the contact
            points), or None without contact force.
        force_by_side: side -> normal force carried by that sole [N].
        hull: (k, 2) support polygon: the convex hull of the outlines of the soles in contact [m].
        margin: signed distance of the ZMP inside the hull [m] (negative outside), or None.
    """

    zmp: np.ndarray | None
    force_by_side: dict[str, float]
    hull: np.ndarray
    margin: float | None


def sense_soles(model: mujoco.MjModel, data: mujoco.MjData, sole_geoms: dict[str, int]) -> SoleSensing:
    """Contact forces of the sole geoms (``side -> geom id``), the ZMP and its support polygon.

    The force of each contact is decoded from the constraint forces as ``mj_contactForce`` does
    (pyramidal or elliptic cones) and projected on the world z axis. One compiled kernel: this
    runs at every control tick (``SoleSensor`` keeps what does not change between calls).
    """
    return SoleSensor(model, sole_geoms).sense(data)


class SoleSensor:
    """``sense_soles`` of one model, with what does not change between ticks kept: the cone
    type, the soles' geom ids and sizes (``model.opt`` alone costs 1-3 us a call)."""

    def __init__(self, model: mujoco.MjModel, sole_geoms: dict[str, int]):
        self.sides = list(sole_geoms)
        self.pyramidal = bool(model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL)
        self.sole_ids = np.array([sole_geoms[s] for s in self.sides], dtype=np.int64)
        self.geom_size = model.geom_size

    def sense(self, data: mujoco.MjData) -> SoleSensing:
        """The soles' contacts of ``data`` now (see ``sense_soles``)."""
        c = data.contact
        zmp, force, hull, margin = _sense(c.geom, c.frame, c.efc_address, c.dim, c.friction, c.pos, data.efc_force,
                                          self.pyramidal, self.sole_ids, data.geom_xpos, data.geom_xmat,
                                          self.geom_size)
        has_zmp = math.isfinite(zmp[0])
        return SoleSensing(zmp if has_zmp else None, dict(zip(self.sides, force.tolist())), hull,
                           float(margin) if has_zmp else None)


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
# contiguous cost 15 us a tick. The signature takes any layout (A) of MuJoCo's dtypes; it is
# compiled (or loaded) when this module is imported, hence defined after the kernels it calls.
@numba.njit("(int32[:, :], float64[:, :], int32[:], int32[:], float64[:, :], float64[:, :], float64[:], boolean, "
            "int64[:], float64[:, :], float64[:, :], float64[:, :])", cache=True)
def _sense(geom, frame, efc_address, dim, friction, pos, efc_force, pyramidal, sole_ids, geom_xpos, geom_xmat,
           geom_size):
    """(zmp (2,) or NaN, normal force per sole (n_soles,), hull (k, 2), margin) of ``sense_soles``."""
    rows, forces, side = _sole_contact_forces(geom, frame, efc_address, dim, friction, efc_force, pyramidal, sole_ids)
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
    hull = convex_hull(_box_bottom_corners(geom_xpos, geom_xmat, geom_size, sole_ids[touching]))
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
