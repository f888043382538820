"""What a robot could measure, computed from the MuJoCo state: CoM, contact forces, ZMP.

The controller reads the simulated robot only through these functions (joint and base state,
contact forces); it never sees the push schedule. They run at every control tick, so the loops are
compiled kernels (``contact_kernels``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from .._aot import compiled
from .contact_kernels import convex_hull, polygon_margin, sense  # noqa: F401 (convex_hull, polygon_margin: this module's API)

_call_sense = compiled(sense)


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
        zmp, force, hull, margin = _call_sense(c.geom, c.frame, c.efc_address, c.dim, c.friction, c.pos, data.efc_force,
                                          self.pyramidal, self.sole_ids, data.geom_xpos, data.geom_xmat,
                                          self.geom_size)
        has_zmp = math.isfinite(zmp[0])
        return SoleSensing(zmp if has_zmp else None, dict(zip(self.sides, force.tolist())), hull,
                           float(margin) if has_zmp else None)
