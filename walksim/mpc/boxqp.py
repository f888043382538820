"""A dedicated solver for bound-constrained QPs: a primal active-set method on the bounds.

    minimize 1/2 x^T H x + g^T x   subject to   lb <= x <= ub,   H positive semidefinite.

In the spirit of Moré & Toraldo (1989): the working set holds the variables fixed at a bound;
each iteration minimises exactly over the free variables (one dense solve, a tiny Levenberg term
covering a semidefinite face), moves as far as the bounds allow towards that minimiser, and adds
the blocking bound; at a face minimiser it releases every bound whose multiplier has the wrong
sign. The objective decreases strictly from one face minimiser to the next, so the method ends
in finitely many iterations, with the optimum to round-off rather than to a tolerance, which is
what the badly conditioned Z-space Hessian (cond ~1e8) needs. Warm-started from the previous
window it usually takes one to three iterations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class BoxSolution:
    """x (n,), the bound multipliers z (n,) with H x + g + z = 0, iterations and convergence."""

    x: np.ndarray
    z: np.ndarray
    iterations: int
    converged: bool


def solve_box_qp(
    H: np.ndarray,
    g: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    x0: np.ndarray | None = None,
    max_iter: int = 200,
    tol: float = 1e-11,
) -> BoxSolution:
    """Solve the box QP. ``tol`` is the multiplier sign tolerance, in the units of g."""
    n = len(g)
    if np.any(lb > ub):
        return BoxSolution(np.full(n, np.nan), np.full(n, np.nan), 0, False)
    x = np.minimum(np.maximum(np.zeros(n) if x0 is None else x0, lb), ub)
    at_lb = x <= lb
    at_ub = x >= ub
    reg = 1e-13 * float(np.abs(H).max())
    diag = np.arange(n)
    at_minimiser = False
    for it in range(1, max_iter + 1):
        grad = H @ x + g
        fixed = at_lb | at_ub
        free = ~fixed
        d = np.zeros(n)
        if free.any() and not at_minimiser:
            Hf = H[free][:, free]
            Hf[diag[: len(Hf)], diag[: len(Hf)]] += reg
            d[free] = np.linalg.solve(Hf, -grad[free])
        if at_minimiser or np.abs(d).max() <= 1e-13 * max(1.0, np.abs(x).max()):
            at_minimiser = False
            # Face minimiser: release the bounds whose multiplier pulls inwards.
            wrong = (at_lb & (grad < -tol)) | (at_ub & (grad > tol))
            if not wrong.any():
                return BoxSolution(x, -grad, it, True)
            at_lb &= ~wrong
            at_ub &= ~wrong
            continue
        # Largest step towards the face minimiser that keeps the bounds.
        with np.errstate(divide="ignore", invalid="ignore"):
            to_bound = np.where(d < 0, (lb - x) / d, np.where(d > 0, (ub - x) / d, np.inf))
        to_bound[fixed] = np.inf
        j = int(np.argmin(to_bound))
        step = min(1.0, float(to_bound[j]))
        x = x + step * d
        at_minimiser = step == 1.0
        if step < 1.0:
            if d[j] < 0:
                x[j] = lb[j]
                at_lb[j] = True
            else:
                x[j] = ub[j]
                at_ub[j] = True
    grad = H @ x + g
    return BoxSolution(x, -grad, max_iter, False)
