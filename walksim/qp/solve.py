"""Solving a formulation's QP, with the status checked on every solve.

Three solvers, all exact enough for the badly conditioned Z-space problems: the dedicated box
solver (``boxqp``) for bound-only QPs, the dual active-set solver (``activeset``) for the others,
and proxsuite's dense QP, which backs both up (and can be chosen for everything).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import proxsuite

from .activeset import solve_qp
from .boxqp import solve_box_qp
from .problem import QP

_SOLVED = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
PROXSUITE_MAX_ITER_IN = 100  # inner iterations per outer one


@dataclass
class Solution:
    """The outcome of one QP solve.

    Attributes:
        found: whether a solver reported the problem solved (after the retries below).
        x: (n,) primal solution (NaN when not found).
        y: (n_in,) multipliers of the general constraints; z: (n,) of the bounds.
        status: the status name of the accepted (or last) solve: BOX_SOLVED, SOLVED (active set),
            SCREENED (l1 or linf keeping every step on its reference by Sec. V-E's bound,
            ``planning.mpc.screen``) or proxsuite's PROXQP_*.
        iterations: iterations of the accepted solve.
        retried: whether the first solver failed and another one (proxsuite, possibly with a larger
            rho and a looser tolerance) was needed.
        solve_us: wall time of build-independent solving [us].
    """

    found: bool
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    status: str
    iterations: int
    retried: bool
    solve_us: float


class Solver:
    """The box solver for bound-only QPs, the dual active-set solver (or proxsuite) for the others.

    Args:
        backend: "activeset" or "proxsuite", for the QPs with general constraints.
        box_solver: whether bound-only QPs go to the dedicated box solver.

    A failure of the box or active-set solver falls back to proxsuite. A fresh proxsuite object is
    initialised for every solve (this avoids proxsuite 0.8's trap of a second ``solve()`` without
    ``update()``, and re-using an object stalled); a failed proxsuite solve is retried from scratch
    with a larger proximal step and a looser tolerance, and a failure after that is reported,
    never used.
    """

    def __init__(
        self, eps_abs: float | None = None, max_iter: int = 1000, box_solver: bool = True, backend: str = "activeset"
    ) -> None:
        if backend not in ("activeset", "proxsuite"):
            raise ValueError(f"backend must be 'activeset' or 'proxsuite', got {backend!r}")
        self.backend = backend
        self.box_solver = box_solver
        self.eps_abs = eps_abs
        self.max_iter = max_iter

    def _new(self, n: int, n_in: int, eps_abs: float) -> proxsuite.proxqp.dense.QP:
        qp = proxsuite.proxqp.dense.QP(n, 0, n_in, True)
        st = qp.settings
        st.eps_abs = eps_abs
        st.eps_rel = 0.0
        st.eps_primal_inf = 1e-12
        st.eps_dual_inf = 1e-12
        st.max_iter = self.max_iter
        # Bounds the work of a solve: 1000 outer x 1500 inner (proxsuite's default) is minutes on
        # an infeasible or singular problem; converging solves take under 60 iterations in all.
        st.max_iter_in = PROXSUITE_MAX_ITER_IN
        st.verbose = False
        st.initial_guess = proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS
        return qp

    def solve(self, problem: QP, x0: np.ndarray | None = None) -> Solution:
        """Solve ``problem``; see ``Solution``. ``x0`` warm-starts the dedicated box solver.

        A problem with bounds only goes to the box solver when ``box_solver`` is set, the others
        to ``backend``; proxsuite takes over if either does not solve it.
        """
        n, n_in = problem.n, len(problem.l)
        eps_abs = self.eps_abs if self.eps_abs is not None else problem.eps_abs
        start = time.perf_counter()
        retried = False
        if n_in == 0 and self.box_solver:
            box = solve_box_qp(problem.H, problem.g, problem.lb, problem.ub, x0, inverse=problem.inverse)
            if box.converged and np.logical_and.reduce(np.isfinite(box.x)):
                elapsed = (time.perf_counter() - start) * 1e6
                return Solution(True, box.x, np.zeros(0), box.z, "BOX_SOLVED", box.iterations, False, elapsed)
            retried = True
        elif self.backend == "activeset":
            dual = solve_qp(problem.H, problem.g, problem.C, problem.l, problem.u, problem.lb, problem.ub,
                            factor=problem.factor)
            if dual.solved and np.logical_and.reduce(np.isfinite(dual.x)):
                elapsed = (time.perf_counter() - start) * 1e6
                return Solution(True, dual.x, dual.y, dual.z, dual.status, dual.iterations, False, elapsed)
            retried = True
        # Own solvers are iteration-bounded and their answers checked above; proxsuite may not return
        # on non-finite data (a diverged state), so it is not asked then. Checked here only: it
        # costs about as much as a warm-started box solve.
        if not _finite_data(problem):
            return Solution(False, np.full(n, np.nan), np.zeros(n_in), np.zeros(n), "NON_FINITE_DATA", 0, retried,
                            (time.perf_counter() - start) * 1e6)
        # A fresh object each solve (re-using one after init() stalled for seconds). On failure,
        # retry with a larger proximal step and a looser tolerance (at most 100x: ~1e-6 m of ZMP).
        for eps_factor, rho in ((1.0, 1e-9), (10.0, 1e-7), (100.0, 1e-6)):
            qp = self._new(n, n_in, eps_abs * eps_factor)
            qp.init(
                problem.H, problem.g, None, None,
                problem.C if n_in else None,
                problem.l if n_in else None,
                problem.u if n_in else None,
                problem.lb, problem.ub,
                compute_preconditioner=problem.precondition,
                rho=rho,
            )
            qp.solve()
            info = qp.results.info
            if info.status == _SOLVED:
                break
            retried = True
        elapsed = (time.perf_counter() - start) * 1e6
        found = info.status == _SOLVED
        res = qp.results
        x = np.array(res.x) if found else np.full(n, np.nan)
        return Solution(
            found, x, np.array(res.z[:n_in]), np.array(res.z[n_in:]), info.status.name, int(info.iter), retried, elapsed,
        )


def _finite_data(problem: QP) -> bool:
    """H, g and C finite, and no bound NaN (an infinite bound is none)."""
    return bool(np.isfinite(problem.H).all() and np.isfinite(problem.g).all() and np.isfinite(problem.C).all()
                and not any(np.isnan(b).any() for b in (problem.l, problem.u, problem.lb, problem.ub)))


def kkt_residual(problem: QP, solution: Solution) -> dict[str, float]:
    """Scaled KKT residuals of a solution: stationarity, primal feasibility, complementarity.

    Stationarity is ``|H x + g + C^T y + z|_inf`` relative to ``max(1, |g|_inf)``; primal
    feasibility the largest violation of ``l <= Cx <= u`` and ``lb <= x <= ub`` [variable units];
    complementarity the largest ``|multiplier| * distance to its active bound``, scaled likewise.
    """
    x, y, z = solution.x, solution.y, solution.z
    C = problem.C
    grad = problem.H @ x + problem.g + (C.T @ y if len(y) else 0.0) + z
    scale = max(1.0, np.abs(problem.g).max())
    Cx = C @ x if len(y) else np.zeros(0)
    viol = max(
        np.max(np.r_[problem.l - Cx, Cx - problem.u, 0.0]),
        np.max(np.r_[problem.lb - x, x - problem.ub, 0.0]),
    )

    def comp(mult, val, lo, hi):
        if not len(mult):
            return 0.0
        gap = np.where(mult < 0, np.abs(val - lo), np.abs(hi - val))
        return float(np.max(np.abs(mult) * np.minimum(gap, 1e3)))

    return {
        "stationarity": float(np.abs(grad).max() / scale),
        "primal": float(viol),
        "complementarity": max(comp(y, Cx, problem.l, problem.u), comp(z, x, problem.lb, problem.ub)) / scale,
    }
