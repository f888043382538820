"""The lower bound on xi of Sec. V-E: above it (20) and (21) keep every step on its reference.

The paper (after Nocedal and Wright, Sec. 12.3): "a lower bound on how large xi should be ... can
be computed as the maximum dual norm of the Lagrange multipliers in the solution of the
hard-constrained problem (i.e., when the foot positions are fixed)", and calls its computation
"very complex and time-consuming" because it depends on the disturbances. Here it is computed
for one window, from the state the window starts in, which is what a re-plan needs:

Let V(dF) be the optimal cost of the fixed-feet QP with the variable steps displaced by dF from
their reference. The ZMP regions depend on Z - T dF only ((17); the F-F regions hold landed feet
only), so V(dF) = min over Z' in the regions at dF = 0 of J(Z' + T dF), and by the envelope
theorem the multipliers of the hard constraint dF = 0 are

    lambda = -grad V(0) = -T^T grad J(Z*)          (lambda_j (2,), world frame, cost units / m)

with Z* the fixed-feet optimum. The quadratic terms mu, nu have no gradient at dF = 0, so dF = 0
is optimal in (20) exactly when xi >= max_j max_b s_b^T lambda_j (the dual of the gauge of S: the
l-infinity norm of lambda for S = {x, y, -x, -y}), and in (21) exactly when
xi >= sum_j |S^T lambda_j|_1 (the dual of the l-infinity norm of dV over the whole window: the
l1 norm of lambda for S = I); with one w per direction of S (``Gains.per_direction``), exactly
when xi >= max_b sum_j |s_b^T lambda_j|. Strictly above the bound the steps do not move; below it they do.

dF = 0 may be infeasible (the landing point of the step in swing has already moved farther from
its reference than it may move back in one period, or a safety zone (13) excludes it): then no
xi keeps the steps in place and the bound is infinite. A zone or swing row that is exactly active
at dF = 0 is left out of the multipliers, which can only overstate the bound.
"""

from __future__ import annotations

import numpy as np

from .objective import Objective
from .params import Gains
from .qp import build_general
from ...qp.solve import Solver
from .screen import reference_feasible as _reference_feasible
from .window import Window
from ..._aot import compiled

_FIXED = Gains("fixed")
_call_reference_feasible = compiled(_reference_feasible)


def reference_feasible(window: Window) -> bool:
    """Whether dF = 0 satisfies the swing step's box and the safety zones (13) of ``window``
    (``screen.reference_feasible``, the exact-penalty screen's test)."""
    return bool(_call_reference_feasible(window.swing, window.swing_box, window.zone_table))


def multipliers_from_zmp(window: Window, objective: Objective, state: np.ndarray, zmp: np.ndarray) -> np.ndarray:
    """lambda = -T^T grad J(Z*) (m_v, 2) [cost units / m], world frame, one row per variable step
    of ``window`` (built with variable feet), from the fixed-feet optimum ``zmp`` (N, 2) [m]."""
    grad = objective.H @ zmp.reshape(-1) + objective.g(state, window.zmp_ref)
    return -(window.coef.T @ grad.reshape(-1, 2))


def fixed_feet_multipliers(window: Window, objective: Objective, state: np.ndarray, solver: Solver) -> np.ndarray | None:
    """lambda (m_v, 2) = -grad V(0) of the module docstring [cost units / m], in the world frame,
    one row per variable step of ``window`` (a window built with variable feet), from the
    fixed-feet QP with those steps at their reference, built and solved here (about 70 us); None if it was not
    solved, an (m_v, 2) of inf if dF = 0 is not feasible."""
    if not reference_feasible(window):
        return np.full((len(window.variable_steps), 2), np.inf)
    # The variable steps at their reference, posed with general constraints (15) so that the exact
    # dual active-set solver resolves the optimum: the multipliers are the cost's gradient, ~3e11
    # times the ZMP's error, and the box solver's warm-started iterate (BOX_TOL) left them off by
    # up to 0.4 %.
    qp = build_general(window, objective, state, _FIXED)
    solution = solver.solve(qp)
    if not solution.found:
        return None
    return multipliers_from_zmp(window, objective, state, qp.Z_map @ solution.x + qp.Z_offset)


def dual_norm(gains: Gains, multipliers: np.ndarray) -> float:
    """The least xi that keeps dF = 0 optimal in (20) (``l1``) or (21) (``linf``), from the
    multipliers (m_v, 2) of ``fixed_feet_multipliers`` (see the module docstring)."""
    if gains.formulation not in ("l1", "linf"):
        raise ValueError(f"the xi bound is defined for l1 and linf, not {gains.formulation!r}")
    if not len(multipliers):
        return 0.0
    if not np.all(np.isfinite(multipliers)):
        return float("inf")
    along = multipliers @ gains.directions  # (m_v, s): s_b^T lambda_j
    if gains.formulation == "l1":
        return float(max(along.max(), 0.0))
    if gains.per_direction:
        return float(np.abs(along).sum(axis=0).max())
    return float(np.abs(along).sum())


def xi_bound(window: Window, objective: Objective, state: np.ndarray, gains: Gains, solver: Solver) -> float:
    """The bound of Sec. V-E for this window and state (see the module docstring); NaN if the
    fixed-feet QP was not solved."""
    multipliers = fixed_feet_multipliers(window, objective, state, solver)
    return float("nan") if multipliers is None else dual_norm(gains, multipliers)
