"""What a robot could measure, computed from the MuJoCo state: CoM, contact forces, ZMP.

The controller reads the simulated robot only through these functions (joint and base state,
contact forces); it never sees the push schedule.
"""

from __future__ import annotations

import mujoco
import numpy as np


def sole_contacts(model: mujoco.MjModel, data: mujoco.MjData, sole_geoms: dict[str, int]):
    """Contact points (k, 3) in the world [m], normal forces (k,) [N] and side of each sole contact."""
    if data.ncon == 0:
        return np.zeros((0, 3)), np.zeros(0), []
    pairs = data.contact.geom
    side_of = {g: s for s, g in sole_geoms.items()}
    rows = [i for i in range(data.ncon) if pairs[i, 0] in side_of or pairs[i, 1] in side_of]
    wrench = np.zeros(6)
    forces = np.empty(len(rows))
    frames = data.contact.frame
    for n, i in enumerate(rows):
        mujoco.mj_contactForce(model, data, i, wrench)
        forces[n] = abs(frames[i].reshape(3, 3)[:, 2] @ wrench[:3])  # world z of the contact force
    sides = [side_of.get(pairs[i, 0], side_of.get(pairs[i, 1])) for i in rows]
    return data.contact.pos[rows].copy(), forces, sides


def sole_corners(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> np.ndarray:
    """(4, 2) planar corners in the world of a box sole geom's bottom face [m]."""
    half = model.geom_size[geom]
    R = data.geom_xmat[geom].reshape(3, 3)
    local = np.array([[sx * half[0], sy * half[1], -half[2]] for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))])
    return (data.geom_xpos[geom] + local @ R.T)[:, :2]


def zmp_from_contacts(points: np.ndarray, forces: np.ndarray) -> np.ndarray | None:
    """ZMP on a flat floor: the normal-force-weighted mean of the contact points, (2,) [m]."""
    total = forces.sum()
    if total <= 1e-6:
        return None
    return (points[:, :2] * forces[:, None]).sum(axis=0) / total


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (monotone chain) of planar points (k, 2)."""
    pts = sorted(map(tuple, np.round(points, 12)))
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def polygon_margin(point: np.ndarray, hull: np.ndarray) -> float:
    """Signed distance [m] of a point inside a convex CCW polygon (positive inside, negative outside)."""
    if len(hull) < 3:
        return -np.inf
    edges = np.roll(hull, -1, axis=0) - hull
    normals = np.column_stack([edges[:, 1], -edges[:, 0]]) / np.linalg.norm(edges, axis=1)[:, None]
    signed = np.einsum("ij,ij->i", normals, point - hull)  # > 0 outside an edge's line
    if np.all(signed <= 0):
        return float(-signed.max())
    t = np.clip(np.einsum("ij,ij->i", point - hull, edges) / np.einsum("ij,ij->i", edges, edges), 0.0, 1.0)
    return -float(np.min(np.linalg.norm(point - (hull + t[:, None] * edges), axis=1)))
