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

When H^-1 is known (``fixed`` without a free theta: it costs as little as H), the same iterations
run on the active bounds instead of the free variables (``_solve_box_inverse``): the face minimiser
is x = x_u - H^-1[:, A] z_A with H^-1[A, A] z_A = x_u[A] - b_A, x_u = -H^-1 g, so that one
iteration costs O(n |A|) and a Cholesky of |A| x |A| (a handful of active bounds) instead of
one of the free block (n - |A|)^3.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from .activeset import cholesky, cholesky_solve

BOX_MAX_ITER = 200  # iterations; warm-started windows take one to three
BOX_TOL = 1e-11  # multiplier sign tolerance, in the units of g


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
    max_iter: int = BOX_MAX_ITER,
    tol: float = BOX_TOL,
    inverse: np.ndarray | None = None,
) -> BoxSolution:
    """Solve the box QP. ``tol`` is the multiplier sign tolerance, in the units of g;
    ``inverse``: H^-1 (n, n) if known (H must then be positive definite)."""
    n = len(g)
    start = np.zeros(n) if x0 is None else np.asarray(x0, dtype=np.float64)
    if inverse is not None:
        x, z, it, ok = _solve_box_inverse(inverse, np.asarray(g, dtype=np.float64), np.asarray(lb, dtype=np.float64),
                                          np.asarray(ub, dtype=np.float64), start, x0 is None, max_iter, tol)
        return BoxSolution(x, z, int(it), bool(ok))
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
    Hf = np.zeros(n * n)  # the free block and its factor, C-contiguous nf x nf at the start
    Lf = np.zeros(n * n)
    rhs = np.zeros(n)
    sol = np.zeros(n)
    at_minimiser = False
    for it in range(1, max_iter + 1):
        gradient(H, g, x, grad)
        nf = 0
        for i in range(n):
            if not (at_lb[i] or at_ub[i]):
                free[nf] = i
                nf += 1
        d[:] = 0.0
        dmax = 0.0
        if nf > 0 and not at_minimiser:
            Hs = Hf[: nf * nf].reshape((nf, nf))
            Ls = Lf[: nf * nf].reshape((nf, nf))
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
        at_minimiser = not move_towards(x, d, lb, ub, at_lb, at_ub)
    gradient(H, g, x, grad)
    return x, -grad, max_iter, False


@numba.njit(cache=True)
def gradient(H, g, x, out):
    """out = g + H x, each row summed left to right from g_i; four rows at a time (independent
    sums: their chains of additions overlap)."""
    n = g.shape[0]
    i = 0
    while i + 3 < n:
        a0, a1, a2, a3 = g[i], g[i + 1], g[i + 2], g[i + 3]
        for j in range(n):
            xj = x[j]
            a0 += H[i, j] * xj
            a1 += H[i + 1, j] * xj
            a2 += H[i + 2, j] * xj
            a3 += H[i + 3, j] * xj
        out[i], out[i + 1], out[i + 2], out[i + 3] = a0, a1, a2, a3
        i += 4
    for i in range(i, n):
        acc = g[i]
        for j in range(n):
            acc += H[i, j] * x[j]
        out[i] = acc


@numba.njit(cache=True)
def move_towards(x, d, lb, ub, at_lb, at_ub):
    """x += step d with the largest step <= 1 that keeps every variable within its bounds (d is
    zero on the active ones); the variable that blocks a shorter step goes onto its bound and into
    the active set. Returns whether a bound blocked the step (False: x reached x + d)."""
    step = 1.0
    j = -1
    for i in range(x.shape[0]):
        if d[i] < 0.0:
            t = (lb[i] - x[i]) / d[i]
        elif d[i] > 0.0:
            t = (ub[i] - x[i]) / d[i]
        else:
            continue
        if t < step:
            step = t
            j = i
    for i in range(x.shape[0]):
        x[i] += step * d[i]
    if j < 0:
        return False
    if d[j] < 0.0:
        x[j] = lb[j]
        at_lb[j] = True
    else:
        x[j] = ub[j]
        at_ub[j] = True
    return True


# The compiled solver itself, (x, z, iterations, converged) from (H, g, lb, ub, x0, max_iter, tol)
# with contiguous float64 arrays, for compiled callers (the IK's step: crossing into a kernel
# costs more than this solve on its 24 variables).
solve_box_compiled = _solve_box


@numba.njit(cache=True)
def _solve_box_inverse(M, g, lb, ub, x0, cold, max_iter, tol):
    """``_solve_box`` with M = H^-1 given: the linear algebra runs on the active bounds (see the
    module docstring). ``cold``: start from the unconstrained minimiser clipped to the bounds
    instead of x0. Returns (x, z, iterations, converged) with H x + g + z = 0."""
    n = g.shape[0]
    for i in range(n):
        if lb[i] > ub[i]:
            return np.full(n, np.nan), np.full(n, np.nan), 0, False
    x_u = np.zeros(n)  # unconstrained minimiser -M g
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc -= M[i, j] * g[j]
        x_u[i] = acc
    x = np.minimum(np.maximum(x_u if cold else x0, lb), ub)
    at_lb = x <= lb
    at_ub = x >= ub
    active = np.empty(n, dtype=np.int64)
    z_act = np.zeros(n)
    d = np.zeros(n)
    MAA = np.empty((n, n))
    L = np.empty((n, n))
    rhs = np.zeros(n)
    for it in range(1, max_iter + 1):
        na = 0
        for i in range(n):
            if at_lb[i] or at_ub[i]:
                active[na] = i
                na += 1
        # Face minimiser and the multipliers of its active bounds.
        for a in range(na):
            i = active[a]
            rhs[a] = x_u[i] - (lb[i] if at_lb[i] else ub[i])
            for b in range(na):
                MAA[a, b] = M[i, active[b]]
        if na > 0:
            Ms, Ls = MAA[:na, :na], L[:na, :na]
            Ls[:, :] = 0.0
            if not cholesky(Ms, Ls):
                return x, np.full(n, np.nan), it, False
            cholesky_solve(Ls, rhs[:na], z_act[:na])
        for i in range(n):  # the direction towards it, on the free variables
            acc = x_u[i]
            for a in range(na):
                acc -= M[i, active[a]] * z_act[a]
            d[i] = 0.0 if (at_lb[i] or at_ub[i]) else acc - x[i]
        if move_towards(x, d, lb, ub, at_lb, at_ub):
            continue
        # At the face minimiser: H x + g = -z on the active bounds. Release the one pulling
        # inwards hardest (a lower bound with z > 0, i.e. a negative gradient; an upper one with
        # z < 0): one at a time, so that the next direction moves it strictly inwards.
        worst, worst_a = tol, -1
        for a in range(na):
            pull = z_act[a] if at_lb[active[a]] else -z_act[a]
            if pull > worst:
                worst, worst_a = pull, a
        if worst_a >= 0:
            at_lb[active[worst_a]] = False
            at_ub[active[worst_a]] = False
            continue
        z = np.zeros(n)
        for a in range(na):
            z[active[a]] = z_act[a]
        return x, z, it, bool(np.isfinite(x).all())
    return x, np.full(n, np.nan), max_iter, False
