"""The joint torques that carry the planned contact wrench in a configuration.

A position servo of stiffness kp deflects by torque / kp under load: in single support the stance
leg of nao_scale gives by 7-11 mrad, which lowers and rolls the trunk against the IK's own
floating base, so the swing sole lands early and inside (docs/gait_envelope.md). The plant turns
these torques into a target offset torque / kp (``Command.joint_torques``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .._aot import compiled
from .tick_kernels import contact_torques
from .tree import KinematicTree

_call_contact_torques = compiled(contact_torques)


class ContactLoads:
    """Joint torques (nu,) [N m], in actuator order: each link's weight, plus the soles' share of
    the pendulum's contact force, applied at the plan's ZMP.

    The contact force is the LIPM's, m (c_ddot_x, c_ddot_y, g), through the ZMP: all of it on the
    stance sole in single support; in double support each sole carries its share, its centre of
    pressure offset from its centre as the ZMP is from the shares' mean of the two centres. The
    links' own inertia is left out (what remains of the pitch joints' load: docs/gait_envelope.md).

    Args:
        model: the Pinocchio model (free-flyer root).
        sole_frame_ids: side -> frame id of the sole.
        v_index: (nu,) the actuated joints' indices in the tangent space, in actuator order.
        kinematics: "compiled" (one compiled call, ``tick_kernels.contact_torques``, on the model's
            ``KinematicTree``; ValueError for a model it does not support) or "pinocchio"
            (Pinocchio's algorithms from Python). Both give the same torques (bit for bit where
            Pinocchio's Eigen and numpy's BLAS sum as ``tick_kernels`` assumes).
        tree: the compiled kinematics' ``KinematicTree`` of the model with the soles' frames, in
            ``sole_frame_ids``' order (None: read from the model).
    """

    def __init__(self, model: pin.Model, sole_frame_ids: dict[str, int], v_index: np.ndarray,
                 kinematics: str = "compiled", tree: KinematicTree | None = None):
        if kinematics not in ("compiled", "pinocchio"):
            raise ValueError(f"kinematics must be 'compiled' or 'pinocchio', not {kinematics!r}")
        self.model = model
        self.data = model.createData()
        self.sole_frame_ids = sole_frame_ids
        self.v_index = np.asarray(v_index)
        self.mass = float(pin.computeTotalMass(model))
        self.gravity = float(np.linalg.norm(model.gravity.linear))
        self.kinematics = kinematics
        if kinematics == "compiled":
            t = self.tree = KinematicTree.from_model(model, list(sole_frame_ids.values())) if tree is None else tree
            n, nv = model.njoints, model.nv
            self._tree_args = (t.joints, t.placements, t.inertias, t.frame_joints, t.frame_placements,
                               np.ascontiguousarray(model.gravity.linear, dtype=float),
                               np.ascontiguousarray(v_index, dtype=np.int64))
            self._scratch = (np.zeros((n, 3, 4)), np.zeros((n, 3, 4)), np.zeros((6, nv)), np.zeros((6, nv)))
            # the tree frame of each side, and of each single support's and double support's sides
            self._frame_of = {side: k for k, side in enumerate(sole_frame_ids)}
            self._frames: dict[tuple[str, ...], np.ndarray] = {}

    def frames(self, sides: tuple[str, ...]) -> np.ndarray:
        """(k,) int64 the tree frames of these sides' soles (compiled kinematics; kept per tuple)."""
        frames = self._frames.get(sides)
        if frames is None:  # (two or three keys: kept)
            frames = self._frames[sides] = np.array([self._frame_of[s] for s in sides], dtype=np.int64)
        return frames

    def torques(self, q: np.ndarray, zmp_in_world: np.ndarray, com_acceleration: np.ndarray,
                shares: dict[str, float]) -> np.ndarray:
        """(nu,) [N m] at Pinocchio configuration ``q``; ``zmp_in_world`` (2,) [m] and the CoM's
        horizontal acceleration (2,) [m/s^2] of the plan; ``shares``: side -> its share of the
        contact force (summing to 1; ``weight_shares``)."""
        if self.kinematics == "compiled":
            return self._compiled_torques(q, zmp_in_world, com_acceleration, shares)
        model, data = self.model, self.data
        torques = pin.computeGeneralizedGravity(model, data, q)[self.v_index]  # (nu,) the links' weight
        pin.computeJointJacobians(model, data, q)
        # Python floats from here to the wrench (the same IEEE operations as on numpy scalars, at a
        # fraction of their cost)
        mass = self.mass
        ax, ay = com_acceleration.tolist()
        zx, zy = zmp_in_world.tolist()
        fx, fy, fz = mass * ax, mass * ay, mass * self.gravity
        soles = {side: pin.updateFramePlacement(model, data, f).translation.tolist()
                 for side, f in self.sole_frame_ids.items()}
        mean_x = mean_y = 0  # the shares' mean of the soles' centres, summed in the order of ``shares``
        for side, share in shares.items():
            mean_x += share * soles[side][0]
            mean_y += share * soles[side][1]
        for side, share in shares.items():
            if share <= 0.0:
                continue
            sx, sy, _ = soles[side]
            # its centre of pressure, relative to the sole's centre (in the sole's plane)
            rx = (sx + zx - mean_x) - sx
            ry = (sy + zy - mean_y) - sy
            wrench = np.array([share * fx, share * fy, share * fz,
                               share * (ry * fz), share * -(rx * fz), share * (rx * fy - ry * fx)])  # at the sole, world axes
            jacobian = pin.getFrameJacobian(model, data, self.sole_frame_ids[side], pin.LOCAL_WORLD_ALIGNED)
            torques -= jacobian.T.dot(wrench)[self.v_index]  # (ndarray.dot: @'s BLAS call, at a third of its cost)
        return torques

    def _compiled_torques(self, q: np.ndarray, zmp_in_world: np.ndarray, com_acceleration: np.ndarray,
                          shares: dict[str, float]) -> np.ndarray:
        """``torques`` in one compiled call."""
        frames = self.frames(tuple(shares))
        joints, placements, inertias, frame_joints, frame_placements, gravity, v_index = self._tree_args
        liMi, oMi, J6, J = self._scratch
        out = np.empty(v_index.shape[0])
        _call_contact_torques(np.ascontiguousarray(q, dtype=float), joints, placements, inertias, frame_joints,
                              frame_placements, gravity, v_index, frames, np.array(list(shares.values())),
                              np.ascontiguousarray(zmp_in_world, dtype=float),
                              np.ascontiguousarray(com_acceleration, dtype=float), self.mass, self.gravity,
                              liMi, oMi, J6, J, out)
        return out


def weight_shares(zmp_in_world: np.ndarray, soles_in_world: dict[str, np.ndarray], stance: str | None) -> dict[str, float]:
    """Each sole's share of the contact force: all on ``stance`` in single support; else split by
    where the ZMP (2,) [m] lies on the segment between the two soles' centres (x, y first) [m]."""
    if stance is not None:
        return {stance: 1.0}
    left, right = soles_in_world["left"][:2], soles_in_world["right"][:2]
    across = left - right
    # (ndarray.dot: @'s BLAS call, at less cost; min and max: np.clip costs microseconds on a scalar)
    share_left = min(max(float((zmp_in_world - right).dot(across) / across.dot(across)), 0.0), 1.0)
    return {"left": share_left, "right": 1.0 - share_left}
