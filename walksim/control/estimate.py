"""The kinematics of the measured state, once per control tick: Pinocchio's configuration, the CoM
and its velocity, and the soles' poses, of a ``Measurement``."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .._aot import compiled
from ..plants.base import Measurement
from ..plants.robot import Robot
from .tick_kernels import measured_state
from .tree import KinematicTree

_call_measured_state = compiled(measured_state)


class MeasuredKinematics:
    """The measured state's kinematics (``update``), and its soles' poses on demand (``sole_poses``).

    Args:
        robot: the model.
        sole_frame_ids: side -> frame id of the sole.
        kinematics: "compiled" (one compiled call, ``tick_kernels.measured_state``, on the model's
            ``KinematicTree``; ValueError for a model it does not support) or "pinocchio"
            (``Robot.pinocchio_state`` and Pinocchio's ``centerOfMass``). Both give the same
            numbers (bit for bit where Pinocchio's Eigen and numpy's BLAS sum as the kernels assume).
        tree: the compiled kinematics' ``KinematicTree`` of the model with the soles' frames, in
            ``sole_frame_ids``' order (None: read from the model).
    """

    def __init__(self, robot: Robot, sole_frame_ids: dict[str, int], kinematics: str = "compiled",
                 tree: KinematicTree | None = None):
        if kinematics not in ("compiled", "pinocchio"):
            raise ValueError(f"kinematics must be 'compiled' or 'pinocchio', not {kinematics!r}")
        model = robot.pin_model
        self.robot = robot
        self.kinematics = kinematics
        self.sole_frame_ids = sole_frame_ids
        self.data = model.createData()  # the Pinocchio path's: the last update's joint placements
        self._nq = model.nq
        if kinematics == "compiled":
            t = KinematicTree.from_model(model, list(sole_frame_ids.values())) if tree is None else tree
            n, n_frames, nu, nv = model.njoints, len(sole_frame_ids), len(robot.pin_q_index), model.nv
            # tick_kernels.measured_state's layout
            self._ints = np.concatenate([[n, n_frames, nu, nv], robot.pin_q_index, robot.pin_v_index, t.joints.ravel(),
                                         t.frame_joints]).astype(np.int64)
            self._floats = np.concatenate([t.placements.ravel(), t.inertias.ravel(),
                                           t.frame_placements.ravel()]).astype(np.float64)
            self._scratch = np.zeros(24 * n + nv + 4 * n_frames)  # liMi, oMi, v, soles
            self._soles = self._scratch[24 * n + nv:].reshape(n_frames, 4)  # per side: x, y, R_10, R_00 of the last update

    def update(self, m: Measurement) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pinocchio's q (nq,) of the measured state (``Robot.pinocchio_state``), its CoM (3,) [m] and
        the CoM's velocity (3,) [m/s] in the world (new arrays each call)."""
        if self.kinematics == "pinocchio":
            q, v = self.robot.pinocchio_state(m.base_position_in_world, m.base_quaternion_in_world,
                                              m.base_linear_velocity_in_world, m.base_angular_velocity_in_base,
                                              m.joint_positions, m.joint_velocities)
            com = pin.centerOfMass(self.robot.pin_model, self.data, q, v)  # (a copy of data.com[0])
            return q, com, self.data.vcom[0].copy()
        q, com, com_velocity = np.empty(self._nq), np.empty(3), np.empty(3)
        f = np.ascontiguousarray
        _call_measured_state(f(m.base_position_in_world, dtype=float), f(m.base_quaternion_in_world, dtype=float),
                             f(m.base_linear_velocity_in_world, dtype=float),
                             f(m.base_angular_velocity_in_base, dtype=float), f(m.joint_positions, dtype=float),
                             f(m.joint_velocities, dtype=float), self._ints, self._floats, self._scratch, q, com,
                             com_velocity)
        return q, com, com_velocity

    def sole_positions(self) -> dict[str, tuple[float, float]]:
        """Each sole's x, y [m] in the world at the last ``update``, as Python floats (``sole_poses``'
        first two, without their yaw)."""
        if self.kinematics == "pinocchio":
            return {side: tuple(pose[:2].tolist()) for side, pose in self.sole_poses().items()}
        return {side: (x, y) for side, (x, y, _, _) in zip(self.sole_frame_ids, self._soles.tolist())}

    def sole_poses(self) -> dict[str, np.ndarray]:
        """Each sole's pose (x, y, yaw) [m, m, rad] in the world at the last ``update`` (new arrays)."""
        if self.kinematics == "pinocchio":
            model, data = self.robot.pin_model, self.data
            soles = {}
            for side, frame in self.sole_frame_ids.items():
                placement = pin.updateFramePlacement(model, data, frame)
                R = placement.rotation
                t = placement.translation
                soles[side] = np.array([t[0], t[1], np.arctan2(R[1, 0], R[0, 0])])
            return soles
        # (numpy's arctan2, as on the placement's numpy scalars: libm's atan2 differs in the last bit;
        # one call on the columns: the same ufunc loop per element as on scalars, at half their cost)
        soles = self._soles
        yaws = np.arctan2(soles[:, 2], soles[:, 3]).tolist()
        return {side: np.array([x, y, yaw])
                for side, (x, y, _, _), yaw in zip(self.sole_frame_ids, soles.tolist(), yaws)}
