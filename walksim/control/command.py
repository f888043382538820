"""A tick's joint command in one compiled call: the IK towards flat soles, the joint targets and
their velocity, and the contact loads' torques (``tick_kernels.joint_command``); with the CoM and
ZMP targets from the plan before them (``tick_kernels.tick_command``, ``JointCommand.tick``).

The same numbers as ``WholeBodyIK.solve_poses``, then ``q[q_index]``, ``(targets - oldest) / span``
and ``ContactLoads.torques``: the kernel runs those computations in their order (the loads on the
IK's tree, whose first frames are the soles): one crossing into compiled code instead of two, no
numpy temporaries, the constant arrays packed into two.
"""

from __future__ import annotations

import numpy as np

from .._aot import compiled
from .ik import IkResult, WholeBodyIK
from .load import ContactLoads
from .tick_kernels import joint_command, tick_command

_call_joint_command = compiled(joint_command)
_call_tick_command = compiled(tick_command)
_NONE = np.zeros(0, dtype=np.int64)
_EMPTY = np.zeros(0)


class JointCommand:
    """The IK's solve and the joint command it gives, in one call.

    Args:
        ik: the whole-body IK (compiled kinematics); its arrays, weights and tree are read here,
            once (its tolerance and iterations at each call).
        loads: the contact loads (compiled kinematics, the IK's foot frames as its soles, in the
            same order), or None: no torques.
        q_index: (nu,) the actuated joints' indices in Pinocchio's q, in actuator order.
    """

    def __init__(self, ik: WholeBodyIK, loads: ContactLoads | None, q_index: np.ndarray):
        if ik.tree is None or (loads is not None and loads.kinematics != "compiled"):
            raise ValueError("JointCommand needs the IK's and the loads' compiled kinematics")
        if loads is not None and list(loads.sole_frame_ids.values()) != list(ik.foot_ids.values()):
            raise ValueError(f"the loads' soles {list(loads.sole_frame_ids.values())} must be the IK's foot frames "
                             f"{list(ik.foot_ids.values())}, in that order")
        self.ik, self.loads = ik, loads
        model, t, w = ik.model, ik.tree, ik.weights
        q_index = np.asarray(q_index, dtype=np.int64)
        v_index = np.asarray(loads.v_index, dtype=np.int64) if loads is not None else np.zeros_like(q_index)  # (unread without loads)
        n, n_frames, nu = t.joints.shape[0], t.frame_joints.shape[0], q_index.shape[0]
        self.nq, self.nu = model.nq, nu
        # tick_kernels._unpack's layout
        self._ints = np.concatenate([[n, n_frames, nu, ik.lower.shape[0], ik.task_weights.shape[0]], t.joints.ravel(),
                                     t.frame_joints, q_index, v_index]).astype(np.int64)
        mass, g, gravity = ((loads.mass, loads.gravity, loads.model.gravity.linear) if loads is not None
                            else (0.0, 0.0, np.zeros(3)))
        self._floats = np.concatenate([[w.damping, w.posture, mass, g], gravity, t.placements.ravel(), t.inertias.ravel(),
                                       t.frame_placements.ravel(), ik.task_weights, ik.q_reference, ik.lower,
                                       ik.upper]).astype(np.float64)
        self._scratch = np.zeros(24 * n + 12 * model.nv)
        self._shares: tuple = ((), _NONE, _EMPTY)  # the last shares' items, their frames and values (not written)

    def solve(self, q: np.ndarray, com: np.ndarray, sole_poses: np.ndarray, torso_yaw: float, q_oldest: np.ndarray,
              span: float, zmp_in_world: np.ndarray | None = None, com_acceleration: np.ndarray | None = None,
              shares: dict[str, float] | None = None) -> tuple[IkResult, np.ndarray, np.ndarray, np.ndarray | None]:
        """From the IK's warm start q (nq,): ``ik.solve_poses(q, com, sole_poses, torso_yaw)``'s
        result, the joint targets (nu,) [rad], their velocity (targets - q_oldest) / span [rad/s]
        (q_oldest (nu,) [rad], span [s]) and, with loads, ``loads.torques(result.q, zmp_in_world,
        com_acceleration, shares)`` (nu,) [N m] (else None)."""
        ik, nu = self.ik, self.nu
        q = np.ascontiguousarray(q, dtype=float)
        sole_poses = np.ascontiguousarray(sole_poses, dtype=float)
        q_oldest = np.ascontiguousarray(q_oldest, dtype=float)
        if q.shape != (self.nq,) or sole_poses.shape != (len(ik.foot_ids), 4) or q_oldest.shape != (nu,):
            raise ValueError(f"q, sole_poses and q_oldest have shapes {q.shape}, {sole_poses.shape} and "
                             f"{q_oldest.shape}; expected ({self.nq},), ({len(ik.foot_ids)}, 4) and ({nu},)")
        q_out, targets, velocities = np.empty(self.nq), np.empty(nu), np.empty(nu)
        loads = self.loads
        if loads is not None:
            items = tuple(shares.items())
            kept = self._shares
            if kept[0] != items:  # (a single support's stays for many ticks)
                kept = self._shares = (items, loads.frames(tuple(shares)), np.array(list(shares.values())))
            frames, shares_array, torques = kept[1], kept[2], np.empty(nu)
            zmp = np.ascontiguousarray(zmp_in_world, dtype=float)
            acceleration = np.ascontiguousarray(com_acceleration, dtype=float)
        else:
            frames, shares_array, torques, zmp, acceleration = _NONE, _EMPTY, _EMPTY, _EMPTY, _EMPTY
        com_error, pos, rot, torso, it, converged = _call_joint_command(
            q, self._ints, self._floats, ik.workspace, self._scratch, np.ascontiguousarray(com, dtype=float), sole_poses,
            float(torso_yaw), float(ik.tolerance), int(ik.max_iterations), float(ik.weights.lm_damping), int(ik.halvings),
            q_oldest, float(span), frames, shares_array,
            zmp, acceleration, q_out, targets, velocities, torques)
        return IkResult(q_out, com_error, pos, rot, torso, it, converged), targets, velocities, (
            torques if loads is not None else None)

    def tick(self, plan_state: np.ndarray, jerks: np.ndarray, first_period: float, T: float, tau: float,
             origin: np.ndarray, com_height: float, h_over_g: float, com_measured: np.ndarray | None, feedback: float,
             left: np.ndarray, right: np.ndarray, stance: int, q: np.ndarray, q_oldest: np.ndarray,
             span: float) -> tuple[tuple, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
        """A control tick's command from the plan (``WalkingController.control`` of flat soles):
        the plan's CoM state tau [s] after its start (plan_state (3, 2) in the plan frame, whose
        origin (2,) [m] is in the world, under jerks (N, 2) [m/s^3], the first lasting first_period,
        the others T [s]) gives the CoM target (3,) at com_height [m] and the ZMP (2,) in the world
        (c - h_over_g c_ddot); the IK goes from q (nq,) towards that CoM target corrected by
        feedback times its error to com_measured (3,) [m] (None: uncorrected), the soles' targets
        left and right (4,) x, y, z [m], yaw [rad] in the world and the torso's yaw, their mean; the
        loads (the IK's feet: left, then right) carry the plan's force all on the stance sole (row
        ``stance``: 0 left, 1 right) or, with stance -1, shared as ``load.weight_shares`` shares it.
        Arrays C-contiguous float64 (the controller's own; the tests check it).

        Returns ((com_error, foot_position_error, foot_orientation_error, torso_error, iterations,
        converged) of the IK, its q (nq,), the CoM target (3,) [m], the ZMP (2,) [m], the joint
        targets (nu,) [rad], their velocity (targets - q_oldest) / span [rad/s] and the loads'
        torques (nu,) [N m] (None without loads))."""
        ik, nu = self.ik, self.nu
        com, zmp, q_out, targets, velocities = np.empty(3), np.empty(2), np.empty(self.nq), np.empty(nu), np.empty(nu)
        loads = self.loads is not None
        torques = np.empty(nu) if loads else _EMPTY
        ik_result = _call_tick_command(
            plan_state, jerks, first_period, T, tau, origin, com_height, h_over_g,
            _EMPTY if com_measured is None else com_measured, np.nan if com_measured is None else feedback, left, right,
            stance, q, self._ints, self._floats, ik.workspace, self._scratch, float(ik.tolerance), int(ik.max_iterations),
            float(ik.weights.lm_damping), int(ik.halvings), q_oldest, span, loads, com, zmp, q_out, targets, velocities,
            torques)
        return ik_result, q_out, com, zmp, targets, velocities, torques if loads else None
