"""A dense dual active-set QP solver (Goldfarb & Idnani 1983), compiled with numba.

    minimize 1/2 x^T H x + g^T x   subject to   l <= C x <= u,   lb <= x <= ub,   H positive definite.

Every QP of walksim is small (n <= ~60) and dense, and is solved many times per second: the MPC of
each formulation and the IK's joint-limit box. The dual method starts from the unconstrained
minimiser ``-H^-1 g`` and adds the most violated constraint at each iteration, keeping the
factorisation ``J^T N = [R; 0]`` of the active normals ``N`` (``J = L^-T``, ``H = L L^T``) up to date
with Givens rotations, so each iteration costs O(n^2) and needs no feasible start, no warm start
and no tolerance on the optimality of the iterate: it ends at the exact optimum (to round-off)
once no constraint is violated by more than ``tol`` (in the constraint's units; metres for the
ZMP boxes). Bounds are handled as unit rows without forming them.

A bound or a row with an infinite side is skipped on that side. Multipliers follow proxsuite's
convention: ``H x + g + C^T y + z = 0``, with y, z >= 0 at an upper and <= 0 at a lower bound.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from .._aot import compiled

SOLVED, INFEASIBLE, MAX_ITER, NOT_CONVEX = 0, 1, 2, 3
STATUS = ("SOLVED", "PRIMAL_INFEASIBLE", "MAX_ITER_REACHED", "NOT_POSITIVE_DEFINITE")


@dataclass
class QpSolution:
    """x (n,), y (m,) multipliers of the rows, z (n,) of the bounds, iterations, status name."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    iterations: int
    status: str

    @property
    def solved(self) -> bool:
        return self.status == "SOLVED"


def solve_qp(
    H: np.ndarray,
    g: np.ndarray,
    C: np.ndarray | None = None,
    l: np.ndarray | None = None,
    u: np.ndarray | None = None,
    lb: np.ndarray | None = None,
    ub: np.ndarray | None = None,
    tol: float = 1e-10,
    max_iter: int = 0,
    factor: np.ndarray | None = None,
) -> QpSolution:
    """Solve the QP of the module docstring. ``max_iter`` 0 means 10 (n + number of rows).

    ``factor`` (n, n), if given, is any J^T with J J^T = H^-1 (for instance ``inverse_factor(H)``
    cached across calls with the same H, or rotated with the variables); H is then not read.
    """
    n = len(g)
    if C is None or len(C) == 0:
        C, l, u = np.zeros((0, n)), np.zeros(0), np.zeros(0)
    lb = np.full(n, -np.inf) if lb is None else lb
    ub = np.full(n, np.inf) if ub is None else ub
    if max_iter <= 0:
        max_iter = 10 * (n + len(C)) + 10
    if factor is None:
        factor = _call_inverse_factor(np.ascontiguousarray(H, dtype=np.float64))
        if factor.shape[0] != n:
            return QpSolution(np.full(n, np.nan), np.zeros(len(C)), np.zeros(n), 0, STATUS[NOT_CONVEX])
    else:
        factor = np.array(factor, dtype=np.float64)  # the solver rotates it in place
    x, y, z, it, status = _call_solve(
        factor, np.ascontiguousarray(g, dtype=np.float64),
        np.ascontiguousarray(C, dtype=np.float64), np.asarray(l, dtype=np.float64),
        np.asarray(u, dtype=np.float64), np.asarray(lb, dtype=np.float64),
        np.asarray(ub, dtype=np.float64), tol, max_iter,
    )
    return QpSolution(x, y, z, int(it), STATUS[status])


@numba.njit(cache=True)
def _dot(a, b):
    """a^T b in a fixed order (no BLAS: its result may depend on the arrays' alignment)."""
    acc = 0.0
    for i in range(a.shape[0]):
        acc += a[i] * b[i]
    return acc


@numba.njit(cache=True)
def cholesky(H, L):
    """L (lower, n x n) with L L^T = H; False if H is not positive definite."""
    n = H.shape[0]
    for j in range(n):
        s = H[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return False
        d = np.sqrt(s)
        L[j, j] = d
        # The rows below: independent sums, four at a time (a sum's chain of subtractions is what
        # takes the time; each is still summed over k in order, so L is the same to the bit).
        i = j + 1
        while i + 3 < n:
            s0, s1, s2, s3 = H[i, j], H[i + 1, j], H[i + 2, j], H[i + 3, j]
            for k in range(j):
                ljk = L[j, k]
                s0 -= L[i, k] * ljk
                s1 -= L[i + 1, k] * ljk
                s2 -= L[i + 2, k] * ljk
                s3 -= L[i + 3, k] * ljk
            L[i, j], L[i + 1, j], L[i + 2, j], L[i + 3, j] = s0 / d, s1 / d, s2 / d, s3 / d
            i += 4
        for i in range(i, n):
            s = H[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
    return True


@numba.njit(cache=True)
def cholesky_solve(L, b, out):
    """out = (L L^T)^-1 b."""
    n = L.shape[0]
    # Forward: out_i = (b_i - L_i0 out_0 - L_i1 out_1 - ...) / L_ii, each sum in that order, the
    # terms subtracted as each out_k is known (the sums of the rows below then run side by side).
    for i in range(n):
        out[i] = b[i]
    for k in range(n):
        out[k] /= L[k, k]
        ok = out[k]
        for i in range(k + 1, n):
            out[i] -= L[i, k] * ok
    for i in range(n - 1, -1, -1):
        acc = out[i]
        for k in range(i + 1, n):
            acc -= L[k, i] * out[k]
        out[i] = acc / L[i, i]


@numba.njit(cache=True, inline="always")  # called for every row each iteration: a call passed 4 arrays
def _row_dot(C, r, cols, nnz, v):
    """C[r]^T v over the row's nonzero columns cols[r, :nnz[r]], in order: a zero entry adds a
    zero product, which leaves the sum as it is (it starts at +0 and so is never -0), so this is
    ``_dot(C[r], v)`` to the bit for a finite v."""
    acc = 0.0
    for t in range(nnz[r]):
        j = cols[r, t]
        acc += C[r, j] * v[j]
    return acc


@numba.njit(cache=True)
def _nonzero_columns(C):
    """(cols (m, n), nnz (m,)): the columns of each row of C that are not zero, in order."""
    m, n = C.shape
    cols = np.empty((m, n), dtype=np.int64)
    nnz = np.zeros(m, dtype=np.int64)
    for r in range(m):
        c = 0
        for j in range(n):
            if C[r, j] != 0.0:
                cols[r, c] = j
                c += 1
        nnz[r] = c
    return cols, nnz


@numba.njit(cache=True)
def _constraint_value(i, x, C, cols, nnz, lb, ub, l, u, n):
    """(a_i^T x - b_i, sign, index) of constraint i: 0..n-1 lower bounds, n..2n-1 upper bounds,
    then the rows' lower sides and upper sides, all as a_i^T x >= b_i."""
    m = C.shape[0]
    if i < n:
        return x[i] - lb[i]
    if i < 2 * n:
        return ub[i - n] - x[i - n]
    r = i - 2 * n
    if r < m:
        return _row_dot(C, r, cols, nnz, x) - l[r]
    r -= m
    return u[r] - _row_dot(C, r, cols, nnz, x)


@numba.njit(cache=True)
def _normal_dot_J(i, Jt, C, cols, nnz, n, out):
    """out = J^T a_i (a_i the normal of constraint i, see ``_constraint_value``); Jt = J^T. A row's
    product over its nonzero columns only (``_row_dot``: the same sums)."""
    m = C.shape[0]
    if i < n:
        for k in range(n):
            out[k] = Jt[k, i]
    elif i < 2 * n:
        for k in range(n):
            out[k] = -Jt[k, i - n]
    else:
        r = i - 2 * n
        sign = 1.0
        if r >= m:
            r -= m
            sign = -1.0
        for k in range(n):
            acc = 0.0
            for t in range(nnz[r]):
                j = cols[r, t]
                acc += Jt[k, j] * C[r, j]
            out[k] = sign * acc


@numba.njit(cache=True)
def _normal_dot(i, v, C, cols, nnz, n):
    """a_i^T v."""
    m = C.shape[0]
    if i < n:
        return v[i]
    if i < 2 * n:
        return -v[i - n]
    if i < 2 * n + m:
        return _row_dot(C, i - 2 * n, cols, nnz, v)
    return -_row_dot(C, i - 2 * n - m, cols, nnz, v)


@numba.njit(cache=True)
def inverse_factor(H):
    """L^-1 (lower triangular) with L L^T = H, so that J = L^-T has J J^T = H^-1; an empty array
    if H is not positive definite."""
    n = H.shape[0]
    L = np.zeros((n, n))
    if not cholesky(H[:n, :n], L[:n, :n]):  # sliced: the layout the box solvers pass (one compile)
        return np.zeros((0, 0))
    Linv = np.zeros((n, n))
    for j in range(n):
        Linv[j, j] = 1.0 / L[j, j]
        for i in range(j + 1, n):
            s = 0.0
            for k in range(j, i):
                s -= L[i, k] * Linv[k, j]
            Linv[i, j] = s / L[i, i]
    return Linv


@numba.njit(cache=True)
def dual_solve(Jt, g, C, l, u, lb, ub, tol, max_iter):
    """The dual active-set iterations from any Jt = J^T with J J^T = H^-1 (modified in place)."""
    n = g.shape[0]
    m = C.shape[0]
    n_con = 2 * n + 2 * m
    x = np.zeros(n)
    y = np.zeros(m)
    zb = np.zeros(n)
    # Which constraint sides exist (finite).
    exists = np.zeros(n_con, dtype=np.bool_)
    for i in range(n):
        exists[i] = np.isfinite(lb[i])
        exists[n + i] = np.isfinite(ub[i])
    for r in range(m):
        exists[2 * n + r] = np.isfinite(l[r])
        exists[2 * n + m + r] = np.isfinite(u[r])
    # Unconstrained minimiser x = -J J^T g.
    Jtg = np.zeros(n)
    for k in range(n):
        Jtg[k] = _dot(Jt[k], g)
    for i in range(n):
        acc = 0.0
        for k in range(n):
            acc += Jt[k, i] * Jtg[k]
        x[i] = -acc
    Cx = np.zeros(m)
    # The rows are sparse (a ZMP row has a few of the n columns): their products skip the zeros.
    cols, nnz = _nonzero_columns(C)
    R = np.zeros((n, n))
    active = np.zeros(n, dtype=np.int64)  # constraint index of each active column
    mult = np.zeros(n + 1)  # multipliers of the active set (+1 for the one being added)
    is_active = np.zeros(n_con, dtype=np.bool_)
    q = 0
    d = np.zeros(n)
    zdir = np.zeros(n)
    r = np.zeros(n)
    it = 0
    while True:
        # Step 1: the most violated constraint.
        p = np.int64(-1)  # not the literal -1: numba compiled the helpers called with p for it too
        worst = -tol
        for row in range(m):
            Cx[row] = _row_dot(C, row, cols, nnz, x)
        for i in range(n_con):
            if exists[i] and not is_active[i]:
                if i < n:
                    s = x[i] - lb[i]
                elif i < 2 * n:
                    s = ub[i - n] - x[i - n]
                elif i < 2 * n + m:
                    s = Cx[i - 2 * n] - l[i - 2 * n]
                else:
                    s = u[i - 2 * n - m] - Cx[i - 2 * n - m]
                if s < worst:
                    worst = s
                    p = i
        if p < 0:
            break
        mult_p = 0.0
        # Step 2: move until constraint p is satisfied, dropping blocking active constraints.
        while True:
            it += 1
            if it > max_iter:
                return x, y, zb, it, 2
            _normal_dot_J(p, Jt, C, cols, nnz, n, d)
            # Primal direction z = J2 d2, dual direction r = R^-1 d1.
            zdir[:] = 0.0
            for k in range(q, n):
                dk = d[k]
                for i in range(n):
                    zdir[i] += Jt[k, i] * dk
            for j in range(q - 1, -1, -1):
                acc = d[j]
                for k in range(j + 1, q):
                    acc -= R[j, k] * r[k]
                r[j] = acc / R[j, j]
            t1 = np.inf
            k_drop = -1
            for j in range(q):
                if r[j] > 0.0:
                    ratio = mult[j] / r[j]
                    if ratio < t1:
                        t1 = ratio
                        k_drop = j
            zn = _normal_dot(p, zdir, C, cols, nnz, n)
            s_p = _constraint_value(p, x, C, cols, nnz, lb, ub, l, u, n)
            scale = 0.0
            for i in range(n):
                scale = max(scale, abs(d[i]))
            t2 = np.inf if zn <= 1e-14 * scale * scale else -s_p / zn
            t = min(t1, t2)
            if t == np.inf:
                return x, y, zb, it, 1
            if t2 < np.inf:
                for i in range(n):
                    x[i] += t * zdir[i]
            for j in range(q):
                mult[j] -= t * r[j]
            mult_p += t
            if t == t2:
                # Full step: add p. Rotate d[q:] onto d[q] and the same columns of J.
                for j in range(n - 1, q, -1):
                    a, b = d[j - 1], d[j]
                    if b == 0.0:
                        continue
                    h = np.hypot(a, b)
                    c, sn = a / h, b / h
                    d[j - 1], d[j] = h, 0.0
                    for i in range(n):
                        Ja, Jb = Jt[j - 1, i], Jt[j, i]
                        Jt[j - 1, i] = c * Ja + sn * Jb
                        Jt[j, i] = -sn * Ja + c * Jb
                for j in range(q + 1):
                    R[j, q] = d[j]
                active[q] = p
                mult[q] = mult_p
                is_active[p] = True
                q += 1
                break
            # Partial step: drop active constraint k_drop and restore R to triangular.
            is_active[active[k_drop]] = False
            for j in range(k_drop, q - 1):
                active[j] = active[j + 1]
                mult[j] = mult[j + 1]
                for i in range(q):
                    R[i, j] = R[i, j + 1]
            for i in range(q):
                R[i, q - 1] = 0.0
            q -= 1
            for j in range(k_drop, q):
                a, b = R[j, j], R[j + 1, j]
                if b == 0.0:
                    continue
                h = np.hypot(a, b)
                c, sn = a / h, b / h
                for k in range(j, q):
                    Ra, Rb = R[j, k], R[j + 1, k]
                    R[j, k] = c * Ra + sn * Rb
                    R[j + 1, k] = -sn * Ra + c * Rb
                for i in range(n):
                    Ja, Jb = Jt[j, i], Jt[j + 1, i]
                    Jt[j, i] = c * Ja + sn * Jb
                    Jt[j + 1, i] = -sn * Ja + c * Jb
    # Multipliers in proxsuite's convention: H x + g + C^T y + z = 0.
    for j in range(q):
        i = active[j]
        if i < n:
            zb[i] -= mult[j]
        elif i < 2 * n:
            zb[i - n] += mult[j]
        elif i < 2 * n + m:
            y[i - 2 * n] -= mult[j]
        else:
            y[i - 2 * n - m] += mult[j]
    return x, y, zb, it, 0


# What Python calls: the ahead-of-time compiled kernels where built (``walksim._aot``).
_call_inverse_factor = compiled(inverse_factor)
_call_solve = compiled(dual_solve)
