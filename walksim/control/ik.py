"""Whole-body differential inverse kinematics on Pinocchio.

Tasks, all in the world frame: CoM position (3), each sole's pose (6 + 6), torso orientation (3),
and a posture regularisation towards a reference configuration. Each iteration solves the
weighted least-squares step

    minimize_dv   sum_i w_i |J_i dv - e_i|^2 + w_post |dq_joints - (q_ref - q)_joints|^2 + mu |dv|^2
    subject to    q_min <= q_joints + dv_joints <= q_max,    mu = damping + lm_damping sum_i w_i |e_i|^2

a bound-constrained QP (solved exactly by ``boxqp``), so joint limits hold at every iterate,
whatever the targets. An unreachable target is met as closely as the limits allow; the
residuals are reported. A target that a joint at its bound makes unreachable is a problem whose
cost stays large at its minimum, where whole Gauss-Newton steps can raise the cost and the
solution jump from tick to tick; two remedies, both off by default: the Levenberg-Marquardt part
of mu (pink's and mink's ``lm_damping``), large only while the targets are not met, and a
backtracking line search (``halvings``): a step that raises the cost that the QP models at
dv = 0 (``ik_kernels.merit``) is halved, and where no halving lowers it the iterations stop. Warm-started from the previous tick, it converges in a few iterations.

Two implementations of the same iterations: ``kinematics="compiled"`` (the default with the box
QP) runs the whole solve in one compiled call (``ik_kernels.ik_solve``) on the model's tree read
once into arrays (``tree.KinematicTree``: a free-flyer root and revolute x/y/z joints), computing
each quantity as Pinocchio does, so that both give the same numbers (bit for bit where Pinocchio's
Eigen sums as ``tree_kernels`` assumes, to round-off otherwise); ``kinematics="pinocchio"`` calls
Pinocchio from Python at every iteration: the reference, and any model the tree does not support.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
import proxsuite

from .._aot import compiled
from .ik_kernels import (ik_solve, ik_solve_poses, ik_step, lm_damping, log3, merit, normal_equations,  # noqa: F401 (log3: API)
                         task_errors, workspace_size)
from .tree import KinematicTree

_call_task_errors = compiled(task_errors)
_call_ik_step = compiled(ik_step)
_call_ik_solve = compiled(ik_solve)
_call_ik_solve_poses = compiled(ik_solve_poses)
_normal_equations = normal_equations  # the proxsuite path's (numba's JIT: that path is the slow one anyway)

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_IDENTITY = np.eye(3)


@dataclass(frozen=True)
class IkWeights:
    """Task weights (per unit of error: m or rad) and regularisation."""

    com: float = 100.0
    foot_position: float = 100.0
    foot_orientation: float = 30.0
    torso: float = 10.0
    posture: float = 1e-4
    damping: float = 1e-8
    lm_damping: float = 0.0  # times the weighted squared task error, added to damping (module docstring)


@dataclass
class IkTargets:
    """Targets in the world frame.

    Attributes:
        com: (3,) CoM position [m].
        feet: frame name -> SE3 pose of the sole.
        torso_rotation: (3, 3) orientation of the torso frame.
    """

    com: np.ndarray
    feet: dict[str, pin.SE3]
    torso_rotation: np.ndarray = field(default_factory=lambda: _IDENTITY.copy())  # (np.eye takes 1.4 us)


@dataclass
class IkResult:
    """q (nq,) Pinocchio configuration, residuals, iterations and whether it converged."""

    q: np.ndarray
    com_error: float  # [m]
    foot_position_error: float  # [m], worst foot
    foot_orientation_error: float  # [rad], worst foot
    torso_error: float  # [rad]
    iterations: int
    converged: bool

    @property
    def residual(self) -> float:
        """Largest position residual [m] (CoM and feet)."""
        return max(self.com_error, self.foot_position_error)


class WholeBodyIK:
    """Differential IK of a floating-base robot (see the module docstring).

    Args:
        model: Pinocchio model with a free-flyer root joint.
        foot_frames: names of the sole frames.
        torso_frame: frame whose orientation is regulated.
        q_reference: (nq,) posture reference (the ``home`` configuration).
        weights: task weights.
        tolerance: convergence threshold on the position [m] and orientation [rad] residuals.
        max_iterations: Gauss-Newton iterations at most per solve.
        qp_solver: the step QP's solver, "box" (``boxqp``) or "proxsuite".
        halvings: the line search's halvings of a step that raises the cost (0: none, every step whole).
        kinematics: "compiled" (the whole solve in one compiled call; box QP only; ValueError for
            a model with joints other than a free-flyer root and revolute x/y/z joints) or
            "pinocchio" (Pinocchio's algorithms from Python). None: "compiled" with the box QP,
            "pinocchio" with proxsuite.
    """

    def __init__(self, model: pin.Model, foot_frames: list[str], torso_frame: str, q_reference: np.ndarray,
                 weights: IkWeights = IkWeights(), tolerance: float = 1e-4, max_iterations: int = 8,
                 qp_solver: str = "box", kinematics: str | None = None, halvings: int = 0):
        self.model = model
        self.data = model.createData()
        for name in [*foot_frames, torso_frame]:
            if not model.existFrame(name):
                raise ValueError(f"frame {name!r} does not exist in the model. Available frame names: {[f.name for f in model.frames]}")
        self.foot_ids = {name: model.getFrameId(name) for name in foot_frames}
        self.torso_id = model.getFrameId(torso_frame)
        self.q_reference = np.ascontiguousarray(q_reference, dtype=float)
        self.weights = weights
        self.tolerance = tolerance
        self.max_iterations = max_iterations
        self.halvings = int(halvings)
        nv = model.nv
        # Joint limits as bounds on the joint part of dv (the free flyer's 6 are unbounded).
        self.lower = model.lowerPositionLimit[7:].copy()
        self.upper = model.upperPositionLimit[7:].copy()
        self.nv = nv
        self.qp_solver = qp_solver
        n_tasks = 3 + 6 * len(foot_frames) + 3
        self._e = np.zeros(n_tasks)
        self._J = np.zeros((n_tasks, nv))
        w = weights
        self._task_weights = np.concatenate(
            [np.full(3, w.com), *[np.r_[np.full(3, w.foot_position), np.full(3, w.foot_orientation)] for _ in foot_frames],
             np.full(3, w.torso)]
        )
        self._lb = np.full(nv, -np.inf)
        self._ub = np.full(nv, np.inf)
        self._H = np.zeros((nv, nv))
        self._g = np.zeros(nv)
        n_feet = len(foot_frames)
        self._positions_target = np.zeros((n_feet, 3))
        self._rotations_target = np.zeros((n_feet + 1, 3, 3))
        self._frame_ids = [*self.foot_ids.values(), self.torso_id]
        self._frames = np.zeros((n_feet + 1, 4, 4))  # homogeneous placements of the feet, then the torso
        self._zeros = np.zeros(nv)  # the box solver's start (it is not written)
        self._evaluated = b""  # bytes of the q whose kinematics self.data, self._frames and self._com hold
        self._com = np.zeros(3)
        if kinematics is None:
            kinematics = "compiled" if qp_solver == "box" else "pinocchio"
        if kinematics not in ("compiled", "pinocchio"):
            raise ValueError(f"kinematics must be 'compiled' or 'pinocchio', not {kinematics!r}")
        if kinematics == "compiled" and qp_solver != "box":
            raise ValueError("kinematics='compiled' solves the step QP with the box solver only (qp_solver='box')")
        self.kinematics = kinematics
        self.tree = KinematicTree.from_model(model, self._frame_ids) if kinematics == "compiled" else None
        if self.tree is not None:  # ik_solve's scratch, and the kinematics of its last q
            self._work = np.zeros(workspace_size(model.njoints, nv, len(self._frame_ids)))

    @property
    def task_weights(self) -> np.ndarray:
        """(3 + 6 n_feet + 3,) the weight of each task row (CoM, each foot's position and
        orientation, torso), in the order of the stacked task errors."""
        return self._task_weights

    @property
    def workspace(self) -> np.ndarray | None:
        """The compiled solve's workspace (``ik_kernels.workspace_size``; None with Pinocchio's
        kinematics): it keeps the last solve's final kinematics for a warm start from its q."""
        return self._work if self.tree is not None else None

    def _errors(self, q: np.ndarray, targets: IkTargets):
        """Forward kinematics at q; the stacked task errors e (3 + 6 n_feet + 3,) and the residuals
        (com, worst foot position, worst foot orientation, torso)."""
        self._set_targets(targets)
        return self._errors_at(q, np.asarray(targets.com, dtype=float))

    def _set_targets(self, targets: IkTargets) -> None:
        """The feet's and the torso's targets into the arrays that ``_errors_at`` compares with."""
        P_t, R_t = self._positions_target, self._rotations_target
        feet = targets.feet
        for n, name in enumerate(self.foot_ids):
            target = feet[name]
            P_t[n], R_t[n] = target.translation, target.rotation
        R_t[-1] = targets.torso_rotation

    def _errors_at(self, q: np.ndarray, com_target: np.ndarray):
        """``_errors`` against the targets last set (``_set_targets``): forward kinematics of the
        joints at q and the placements of the task frames only (the Jacobians read those). At the
        q of the last call (a warm start from the last solve), its kinematics are kept."""
        model, data = self.model, self.data
        key = q.tobytes()
        if key != self._evaluated:
            pin.forwardKinematics(model, data, q)
            self._com = pin.centerOfMass(model, data, pin.KinematicLevel.POSITION, False).copy()
            frames = self._frames
            for n, fid in enumerate(self._frame_ids):
                frames[n] = pin.updateFramePlacement(model, data, fid).homogeneous
            self._evaluated = key
        e = self._e
        return e, _call_task_errors(e, com_target, self._com, self._positions_target, self._rotations_target,
                                    self._frames)

    def _jacobian(self, q: np.ndarray) -> np.ndarray:
        """The stacked task Jacobian (3 + 6 n_feet + 3, nv) at q (world-aligned frames)."""
        model, data = self.model, self.data
        J = self._J
        if q.tobytes() == self._evaluated:  # the joint placements of q are in data (_errors_at): the same Jacobians
            pin.computeJointJacobians(model, data)
        else:
            pin.computeJointJacobians(model, data, q)
        J[:3] = pin.jacobianCenterOfMass(model, data, False)  # from the joint Jacobians just computed
        row = 3
        for fid in self.foot_ids.values():
            J[row : row + 6] = pin.getFrameJacobian(model, data, fid, LWA)
            row += 6
        J[row:] = pin.getFrameJacobian(model, data, self.torso_id, LWA)[3:]
        return J

    def _proxsuite_step(self, H, g, lb, ub) -> np.ndarray | None:
        """The QP step dv by proxsuite (the box solver's runs in ``ik_kernels.ik_step``), or None if it failed."""
        qp = proxsuite.proxqp.dense.QP(self.nv, 0, 0, True)
        qp.settings.eps_abs = 1e-9
        qp.settings.verbose = False
        qp.init(H, g, None, None, None, None, None, lb, ub)
        qp.solve()
        if qp.results.info.status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
            return None
        return np.array(qp.results.x)

    def solve(self, q: np.ndarray, targets: IkTargets) -> IkResult:
        """Iterate from q (warm start: the previous tick's solution) towards the targets."""
        if self.tree is not None:
            return self._solve_compiled(np.ascontiguousarray(q, dtype=float), targets)
        q = np.array(q, dtype=float)
        w = self.weights
        it = 0
        self._set_targets(targets)
        com_target = np.asarray(targets.com, dtype=float)
        e, res = self._errors_at(q, com_target)
        converged = max(res[0], res[1]) < self.tolerance and max(res[2], res[3]) < self.tolerance
        box = self.qp_solver != "proxsuite"
        while not converged and it < self.max_iterations:
            J = self._jacobian(q)
            H, g, lb, ub = self._H, self._g, self._lb, self._ub
            damping = lm_damping(e, self._task_weights, w.damping, w.lm_damping)
            if box:  # normal equations and box solve in one compiled call
                dv, ok = _call_ik_step(J, e, self._task_weights, damping, w.posture, self.q_reference, q, self.lower,
                                  self.upper, H, g, lb, ub, self._zeros)
                if not ok:
                    break
            else:
                _normal_equations(J, e, self._task_weights, damping, w.posture, self.q_reference, q, self.lower,
                                  self.upper, H, g, lb, ub)
                dv = self._proxsuite_step(H, g, lb, ub)
                if dv is None:
                    break
            it += 1
            cost = merit(e, self._task_weights, w.posture, self.q_reference, q) if self.halvings else 0.0
            for trial in range(self.halvings + 1):
                if trial > 0:
                    dv = dv * 0.5
                q_next = pin.integrate(self.model, q, dv)
                q_next[7:] = np.minimum(np.maximum(q_next[7:], self.lower), self.upper)  # round-off only: the QP kept the bounds
                e, res = self._errors_at(q_next, com_target)
                if not self.halvings or merit(e, self._task_weights, w.posture, self.q_reference, q_next) <= cost:
                    break
            else:  # no step along dv lowers the cost
                it -= 1
                e, res = self._errors_at(q, com_target)
                break
            q = q_next
            converged = max(res[0], res[1]) < self.tolerance and max(res[2], res[3]) < self.tolerance
        return IkResult(q, res[0], res[1], res[2], res[3], it, converged)

    def _solve_compiled(self, q: np.ndarray, targets: IkTargets) -> IkResult:
        """``solve`` in one compiled call (``ik_kernels.ik_solve``)."""
        t, w, feet = self.tree, self.weights, targets.feet
        if q.shape != self.q_reference.shape:  # the compiled kernel does not check its indices
            raise ValueError(f"q has shape {q.shape}, the model's configurations {self.q_reference.shape}")
        q_out = np.empty(q.shape[0])
        com, pos, rot, torso, it, converged = _call_ik_solve(
            q, t.joints, t.placements, t.inertias, t.frame_joints, t.frame_placements,
            np.ascontiguousarray(targets.com, dtype=float), np.array([feet[name].homogeneous for name in self.foot_ids]),
            np.ascontiguousarray(targets.torso_rotation, dtype=float), self._task_weights, w.damping, w.lm_damping, w.posture,
            self.q_reference, self.lower, self.upper, self.tolerance, self.max_iterations, self.halvings, self._work, q_out)
        return IkResult(q_out, com, pos, rot, torso, it, converged)

    def solve_poses(self, q: np.ndarray, com: np.ndarray, sole_poses: np.ndarray, torso_yaw: float) -> IkResult:
        """``solve`` towards flat soles and an upright torso: the CoM at ``com`` (3,) [m], each foot
        frame's sole at ``sole_poses`` (n_feet, 4) x, y, z [m], yaw [rad] in the world (in the order
        of ``foot_frames``), the torso's yaw ``torso_yaw`` [rad]: the targets of
        ``IkTargets(com, {frame: SE3(rpyToMatrix(0, 0, yaw), xyz)}, rpyToMatrix(0, 0, torso_yaw))``,
        without building them (the compiled kinematics in one call; the Pinocchio path builds them)."""
        if self.tree is None:
            rotation = pin.rpy.rpyToMatrix
            feet = {name: pin.SE3(rotation(0.0, 0.0, p[3]), np.array(p[:3])) for name, p in zip(self.foot_ids, sole_poses)}
            return self.solve(q, IkTargets(np.asarray(com, dtype=float), feet, rotation(0.0, 0.0, torso_yaw)))
        sole_poses = np.ascontiguousarray(sole_poses, dtype=float)
        if q.shape != self.q_reference.shape or sole_poses.shape != (len(self.foot_ids), 4):  # (unchecked by the kernel)
            raise ValueError(f"q has shape {q.shape} and sole_poses {sole_poses.shape}; expected "
                             f"{self.q_reference.shape} and ({len(self.foot_ids)}, 4)")
        t, w = self.tree, self.weights
        q, com = np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(com, dtype=float)
        q_out = np.empty(q.shape[0])
        com_error, pos, rot, torso, it, converged = _call_ik_solve_poses(
            q, t.joints, t.placements, t.inertias, t.frame_joints, t.frame_placements, com, sole_poses,
            float(torso_yaw), self._task_weights, w.damping, w.lm_damping, w.posture, self.q_reference, self.lower,
            self.upper, self.tolerance, self.max_iterations, self.halvings, self._work, q_out)
        return IkResult(q_out, com_error, pos, rot, torso, it, converged)
