"""Whole-body differential inverse kinematics on Pinocchio.

Tasks, all in the world frame: CoM position (3), each sole's pose (6 + 6), torso orientation (3),
and a posture regularisation towards a reference configuration. Each iteration solves the
weighted least-squares step

    minimize_dv   sum_i w_i |J_i dv - e_i|^2 + w_post |dq_joints - (q_ref - q)_joints|^2 + damping |dv|^2
    subject to    q_min <= q_joints + dv_joints <= q_max

a bound-constrained QP (solved exactly by ``boxqp``), so joint limits hold at every iterate,
whatever the targets. An unreachable target is met as closely as the limits allow; the
residuals are reported. Warm-started from the previous tick, it converges in a few iterations.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np
import pinocchio as pin
import proxsuite

from .mpc.boxqp import solve_box_qp

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@numba.njit(cache=True)
def _residuals(e):
    """(com, worst foot position, worst foot orientation, torso) norms of the stacked errors."""
    n_feet = (e.shape[0] - 6) // 6
    com = np.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2)
    pos = rot = 0.0
    for f in range(n_feet):
        r = 3 + 6 * f
        pos = max(pos, np.sqrt(e[r] ** 2 + e[r + 1] ** 2 + e[r + 2] ** 2))
        rot = max(rot, np.sqrt(e[r + 3] ** 2 + e[r + 4] ** 2 + e[r + 5] ** 2))
    r = 3 + 6 * n_feet
    return com, pos, rot, np.sqrt(e[r] ** 2 + e[r + 1] ** 2 + e[r + 2] ** 2)


@dataclass(frozen=True)
class IkWeights:
    """Task weights (per unit of error: m or rad) and regularisation."""

    com: float = 100.0
    foot_position: float = 100.0
    foot_orientation: float = 30.0
    torso: float = 10.0
    posture: float = 1e-4
    damping: float = 1e-8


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
    torso_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))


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
    """

    def __init__(self, model: pin.Model, foot_frames: list[str], torso_frame: str, q_reference: np.ndarray,
                 weights: IkWeights = IkWeights(), tolerance: float = 1e-4, max_iterations: int = 8,
                 qp_solver: str = "box"):
        self.model = model
        self.data = model.createData()
        for name in [*foot_frames, torso_frame]:
            if not model.existFrame(name):
                raise ValueError(f"frame {name!r} does not exist in the model. Available frame names: {[f.name for f in model.frames]}")
        self.foot_ids = {name: model.getFrameId(name) for name in foot_frames}
        self.torso_id = model.getFrameId(torso_frame)
        self.q_reference = np.asarray(q_reference, dtype=float)
        self.weights = weights
        self.tolerance = tolerance
        self.max_iterations = max_iterations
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
        self._diag = np.arange(nv)
        self._lb = np.full(nv, -np.inf)
        self._ub = np.full(nv, np.inf)

    def _errors(self, q: np.ndarray, targets: IkTargets):
        """Forward kinematics at q; the stacked task errors e (3 + 6 n_feet + 3,) and the residuals
        (com, worst foot position, worst foot orientation, torso)."""
        model, data = self.model, self.data
        pin.framesForwardKinematics(model, data, q)
        e = self._e
        e[:3] = targets.com - pin.centerOfMass(model, data, q, False)
        row = 3
        for name, fid in self.foot_ids.items():
            current = data.oMf[fid]
            target = targets.feet[name]
            e[row : row + 3] = target.translation - current.translation
            e[row + 3 : row + 6] = pin.log3(target.rotation @ current.rotation.T)
            row += 6
        e[row:] = pin.log3(targets.torso_rotation @ data.oMf[self.torso_id].rotation.T)
        return e, _residuals(e)

    def _jacobian(self, q: np.ndarray) -> np.ndarray:
        """The stacked task Jacobian (3 + 6 n_feet + 3, nv) at q (world-aligned frames)."""
        model, data = self.model, self.data
        J = self._J
        pin.computeJointJacobians(model, data, q)
        J[:3] = pin.jacobianCenterOfMass(model, data, q, False)
        row = 3
        for fid in self.foot_ids.values():
            J[row : row + 6] = pin.getFrameJacobian(model, data, fid, LWA)
            row += 6
        J[row:] = pin.getFrameJacobian(model, data, self.torso_id, LWA)[3:]
        return J

    def _step(self, H, g, lb, ub) -> np.ndarray | None:
        """The QP step dv, or None if the solver failed."""
        if self.qp_solver == "proxsuite":
            qp = proxsuite.proxqp.dense.QP(self.nv, 0, 0, True)
            qp.settings.eps_abs = 1e-9
            qp.settings.verbose = False
            qp.init(H, g, None, None, None, None, None, lb, ub)
            qp.solve()
            if qp.results.info.status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
                return None
            return np.array(qp.results.x)
        step = solve_box_qp(H, g, lb, ub)
        return step.x if step.converged else None

    def solve(self, q: np.ndarray, targets: IkTargets) -> IkResult:
        """Iterate from q (warm start: the previous tick's solution) towards the targets."""
        q = np.array(q, dtype=float)
        w = self.weights
        diag = self._diag
        it = 0
        e, res = self._errors(q, targets)
        converged = max(res[0], res[1]) < self.tolerance and max(res[2], res[3]) < self.tolerance
        while not converged and it < self.max_iterations:
            J = self._jacobian(q)
            Jw = J * self._task_weights[:, None]
            H = Jw.T @ J
            g = -(Jw.T @ e)
            H[diag, diag] += w.damping
            H[diag[6:], diag[6:]] += w.posture
            g[6:] -= w.posture * (self.q_reference[7:] - q[7:])
            lb, ub = self._lb, self._ub
            lb[6:] = np.minimum(self.lower - q[7:], 0.0)
            ub[6:] = np.maximum(self.upper - q[7:], 0.0)
            dv = self._step(H, g, lb, ub)
            if dv is None:
                break
            it += 1
            q = pin.integrate(self.model, q, dv)
            q[7:] = np.minimum(np.maximum(q[7:], self.lower), self.upper)  # round-off only: the QP kept the bounds
            e, res = self._errors(q, targets)
            converged = max(res[0], res[1]) < self.tolerance and max(res[2], res[3]) < self.tolerance
        return IkResult(q, res[0], res[1], res[2], res[3], it, converged)
