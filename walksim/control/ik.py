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

from ..qp.boxqp import BOX_MAX_ITER, BOX_TOL, solve_box_compiled

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@numba.njit(cache=True)
def log3(R):
    """The rotation vector (3,) [rad] of a rotation matrix R (3, 3): exp([w]x) = R, |w| <= pi.

    theta = atan2(|vee(R - R^T)| / 2, (tr R - 1) / 2). Near 0 a Taylor expansion of
    theta / (2 sin theta); near pi the axis from the diagonal of
    (R + R^T) / 2 = I + (1 - cos theta) (a a^T - I), its sign from the skew part.
    """
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    cos_t = min(max((tr - 1.0) / 2.0, -1.0), 1.0)
    vee = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    sin_t = 0.5 * np.sqrt(vee[0] ** 2 + vee[1] ** 2 + vee[2] ** 2)
    theta = np.arctan2(sin_t, cos_t)  # accurate at both ends, unlike arccos near pi
    if theta < 1e-4:
        return 0.5 * (1.0 + theta * theta / 6.0) * vee
    if theta < np.pi - 1e-4:
        return theta / (2.0 * sin_t) * vee
    # Near pi: a_i^2 = (R_ii - cos theta) / (1 - cos theta); the largest component fixes the others.
    axis = np.empty(3)
    for i in range(3):
        axis[i] = np.sqrt(max((R[i, i] - cos_t) / (1.0 - cos_t), 0.0))
    i = np.argmax(axis)
    sign_i = 1.0 if vee[i] >= 0.0 else -1.0
    axis[i] *= sign_i
    for j in range(3):
        if j != i:
            axis[j] = (R[i, j] + R[j, i]) / (2.0 * (1.0 - cos_t) * axis[i])
    return theta * axis / np.sqrt(axis[0] ** 2 + axis[1] ** 2 + axis[2] ** 2)


@numba.njit(cache=True)
def _task_errors(e, com_target, com, positions_target, rotations_target, frames):
    """Fill e = (com error, per foot: position error and log3(R_target R^T), torso log3) and return
    the residuals (com, worst foot position, worst foot orientation, torso). ``frames`` (n_feet + 1,
    4, 4): the homogeneous placements of the feet and, last, the torso; the last row of
    ``rotations_target`` is the torso's; ``positions_target`` holds the feet only."""
    n_feet = positions_target.shape[0]
    positions = frames[:, :3, 3]
    rotations = np.ascontiguousarray(frames[:, :3, :3])  # (each R[f].T then as in BLAS's product before)
    for a in range(3):
        e[a] = com_target[a] - com[a]
    com_res = np.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2)
    pos = rot = torso = 0.0
    for f in range(n_feet + 1):
        r = 3 + 6 * f
        w = log3(rotations_target[f] @ rotations[f].T)
        if f == n_feet:
            e[r : r + 3] = w
            torso = np.sqrt(w[0] ** 2 + w[1] ** 2 + w[2] ** 2)
            break
        for a in range(3):
            e[r + a] = positions_target[f, a] - positions[f, a]
        e[r + 3 : r + 6] = w
        pos = max(pos, np.sqrt(e[r] ** 2 + e[r + 1] ** 2 + e[r + 2] ** 2))
        rot = max(rot, np.sqrt(w[0] ** 2 + w[1] ** 2 + w[2] ** 2))
    return com_res, pos, rot, torso


@numba.njit(cache=True)
def _normal_equations(J, e, task_weights, damping, posture, q_reference, q, lower, upper, H, g, lb, ub):
    """Fill the step QP of the module docstring: H = J^T W J + damping I + posture on the joints,
    g = -J^T W e - posture (q_ref - q)_joints, and the joint-limit bounds on dv (free flyer: 6 free)."""
    n_tasks, nv = J.shape
    # Row i of H's upper triangle summed over the tasks in order, each entry as (J_ti w_t) J_tj: the
    # inner loop runs along a row of J (contiguous, independent entries) rather than down a column.
    for i in range(nv):
        for j in range(i, nv):
            H[i, j] = 0.0
        acc = 0.0
        for t in range(n_tasks):
            wi = J[t, i] * task_weights[t]
            acc -= wi * e[t]
            for j in range(i, nv):
                H[i, j] += wi * J[t, j]
        g[i] = acc
        for j in range(i + 1, nv):
            H[j, i] = H[i, j]
        H[i, i] += damping
    for i in range(6, nv):
        H[i, i] += posture
        g[i] -= posture * (q_reference[i + 1] - q[i + 1])
        lb[i] = min(lower[i - 6] - q[i + 1], 0.0)
        ub[i] = max(upper[i - 6] - q[i + 1], 0.0)


@numba.njit(cache=True)
def _ik_step(J, e, task_weights, damping, posture, q_reference, q, lower, upper, H, g, lb, ub, x0):
    """The step QP of the module docstring (``_normal_equations``) solved by the box solver from
    x0 (zeros), in one compiled call: (dv (nv,), converged)."""
    _normal_equations(J, e, task_weights, damping, posture, q_reference, q, lower, upper, H, g, lb, ub)
    x, _, _, ok = solve_box_compiled(H, g, lb, ub, x0, BOX_MAX_ITER, BOX_TOL)
    return x, ok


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
        joints at q and the placements of the task frames only (the Jacobians read those)."""
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q)
        com = pin.centerOfMass(model, data, pin.KinematicLevel.POSITION, False)
        frames = self._frames
        for n, fid in enumerate(self._frame_ids):
            frames[n] = pin.updateFramePlacement(model, data, fid).homogeneous
        e = self._e
        return e, _task_errors(e, com_target, com, self._positions_target, self._rotations_target, frames)

    def _jacobian(self, q: np.ndarray) -> np.ndarray:
        """The stacked task Jacobian (3 + 6 n_feet + 3, nv) at q (world-aligned frames)."""
        model, data = self.model, self.data
        J = self._J
        pin.computeJointJacobians(model, data, q)
        J[:3] = pin.jacobianCenterOfMass(model, data, False)  # from the joint Jacobians just computed
        row = 3
        for fid in self.foot_ids.values():
            J[row : row + 6] = pin.getFrameJacobian(model, data, fid, LWA)
            row += 6
        J[row:] = pin.getFrameJacobian(model, data, self.torso_id, LWA)[3:]
        return J

    def _proxsuite_step(self, H, g, lb, ub) -> np.ndarray | None:
        """The QP step dv by proxsuite (the box solver's runs in ``_ik_step``), or None if it failed."""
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
            if box:  # normal equations and box solve in one compiled call
                dv, ok = _ik_step(J, e, self._task_weights, w.damping, w.posture, self.q_reference, q, self.lower,
                                  self.upper, H, g, lb, ub, self._zeros)
                if not ok:
                    break
            else:
                _normal_equations(J, e, self._task_weights, w.damping, w.posture, self.q_reference, q, self.lower,
                                  self.upper, H, g, lb, ub)
                dv = self._proxsuite_step(H, g, lb, ub)
                if dv is None:
                    break
            it += 1
            q = pin.integrate(self.model, q, dv)
            q[7:] = np.minimum(np.maximum(q[7:], self.lower), self.upper)  # round-off only: the QP kept the bounds
            e, res = self._errors_at(q, com_target)
            converged = max(res[0], res[1]) < self.tolerance and max(res[2], res[3]) < self.tolerance
        return IkResult(q, res[0], res[1], res[2], res[3], it, converged)
