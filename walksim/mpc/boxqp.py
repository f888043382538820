"""A dedicated solver for bound-constrained QPs: a primal active-set method on the bounds.

    minimize 1/2 x^T H x + g^T x   subject to   lb <= x <= ub,   H positive semidefinite.

In the spirit of Moré & Toraldo (1989): the working set holds the variables fixed at a bound;
each iteration minimises exactly over the free variables (one Cholesky solve, a tiny Levenberg
term covering a semidefinite face), moves as far as the bounds allow towards that minimiser, and
adds the blocking bound; at a face minimiser it releases every bound whose multiplier has the
wrong sign. The objective decreases strictly from one face minimiser to the next, so the method
ends in finitely many iterations, with the optimum to round-off rather than to a tolerance, which
is what the badly conditioned Z-space Hessian (cond ~1e8) needs. Warm-started from the previous
window it usually takes one to three iterations. Compiled with numba (the IK and the ``fixed``
MPC call it hundreds of times per simulated second).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from .activeset import cholesky, cholesky_solve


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
    start = np.zeros(n) if x0 is None else np.asarray(x0, dtype=np.float64)
    x, z, it, ok = _solve_box(np.ascontiguousarray(H, dtype=np.float64), np.asarray(g, dtype=np.float64),
                              np.asarray(lb, dtype=np.float64), np.asarray(ub, dtype=np.float64), start, max_iter, tol)
    return BoxSolution(x, z, int(it), bool(ok))


@numba.njit(cache=True)
def _solve_box(H, g, lb, ub, x0, max_iter, tol):
    n = g.shape[0]
    for i in range(n):
        if lb[i] > ub[i]:
            return np.full(n, np.nan), np.full(n, np.nan), 0, False
    x = np.minimum(np.maximum(x0, lb), ub)
    at_lb = x <= lb
    at_ub = x >= ub
    hmax = 0.0
    for i in range(n):
        for j in range(n):
            hmax = max(hmax, abs(H[i, j]))
    reg = 1e-13 * hmax
    grad = np.zeros(n)
    d = np.zeros(n)
    free = np.zeros(n, dtype=np.int64)
    Hf = np.zeros((n, n))
    Lf = np.zeros((n, n))
    rhs = np.zeros(n)
    sol = np.zeros(n)
    at_minimiser = False
    for it in range(1, max_iter + 1):
        for i in range(n):
            acc = g[i]
            for j in range(n):
                acc += H[i, j] * x[j]
            grad[i] = acc
        nf = 0
        for i in range(n):
            if not (at_lb[i] or at_ub[i]):
                free[nf] = i
                nf += 1
        d[:] = 0.0
        dmax = 0.0
        if nf > 0 and not at_minimiser:
            Hs = Hf[:nf, :nf]
            Ls = Lf[:nf, :nf]
            for a in range(nf):
                for b in range(nf):
                    Hs[a, b] = H[free[a], free[b]]
                Hs[a, a] += reg
                rhs[a] = -grad[free[a]]
            Ls[:, :] = 0.0
            if not cholesky(Hs, Ls):
                return x, -grad, it, False
            cholesky_solve(Ls, rhs[:nf], sol[:nf])
            for a in range(nf):
                d[free[a]] = sol[a]
                dmax = max(dmax, abs(sol[a]))
        xmax = 1.0
        for i in range(n):
            xmax = max(xmax, abs(x[i]))
        if at_minimiser or dmax <= 1e-13 * xmax:
            at_minimiser = False
            # Face minimiser: release the bounds whose multiplier pulls inwards.
            released = False
            for i in range(n):
                if (at_lb[i] and grad[i] < -tol) or (at_ub[i] and grad[i] > tol):
                    at_lb[i] = False
                    at_ub[i] = False
                    released = True
            if not released:
                return x, -grad, it, bool(np.isfinite(x).all())
            continue
        # Largest step towards the face minimiser that keeps the bounds.
        step = 1.0
        j = -1
        for a in range(nf):
            i = free[a]
            if d[i] < 0.0:
                t = (lb[i] - x[i]) / d[i]
            elif d[i] > 0.0:
                t = (ub[i] - x[i]) / d[i]
            else:
                continue
            if t < step:
                step = t
                j = i
        for i in range(n):
            x[i] += step * d[i]
        at_minimiser = j < 0
        if j >= 0:
            if d[j] < 0.0:
                x[j] = lb[j]
                at_lb[j] = True
            else:
                x[j] = ub[j]
                at_ub[j] = True
    for i in range(n):
        acc = g[i]
        for j in range(n):
            acc += H[i, j] * x[j]
        grad[i] = acc
    return x, -grad, max_iter, False
