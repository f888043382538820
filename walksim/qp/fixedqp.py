"""The dedicated solver of (16): an active-set method on the bounds, with its linear algebra in Z.

(16) is ``min 1/2 x^T H x + g^T x, lb <= x <= ub`` with x = (Q, theta) and Z = P x,

    z_i = R_i Q_i + f_i theta_t(i)        (f_i = F_{i+1} - F_i on the F-F samples, 0 elsewhere),

H = P^T H_Z P and g = P^T g_Z, where H_Z = kron(H_axis, I_2) is the same in every window and its
inverse is known. The iterations are those of ``boxqp._solve_box_inverse`` (move towards the
face minimiser, add the bound that blocks, release the bound whose multiplier pulls inwards
hardest), but each face minimiser is found in Z: a bound at sample i holds z_i on a line, so the
face is ``A z = d`` with at most one row of A per active bound and the minimiser is

    z* = z_u - M A^T lam,   (A M A^T) lam = A z_u - d,   z_u = -M g_Z,   M = H_Z^-1,

where (A M A^T)[r, s] = H_axis^-1[i_r, i_s] (a_r . a_s): a Cholesky of |A| x |A| and O(N |A|)
work per iteration, with no (2N x 2N) matrix ever formed.

With a free theta H is singular: where Q_k and theta_k are all free, z_k is free and x_k is not
unique. The face minimiser is then taken with theta_k where it is (a lossless choice: z_k is
free either way), so that a free theta never needs the Levenberg term of the general box solver
(which took 20 iterations and ~40 us on such windows). Compiled with numba.
"""

from __future__ import annotations

import numba
import numpy as np

from .activeset import cholesky, cholesky_solve
from .boxqp import move_towards

_PARALLEL = 1e-12  # |cross(a, b)| <= this |a| |b|: two directions of z_k are parallel


@numba.njit(cache=True)
def solve_fixed_qp(M_axis, g_z, c, s, ffv, f, lb, ub, x0, cold, max_iter, tol):
    """Solve (16). Returns (x (n,), z_mult (n,) with H x + g + z_mult = 0, Z (2N,), iterations,
    converged).

    Args:
        M_axis: (N, N) H_axis^-1 / cost_scale (the inverse of the scaled per-axis Hessian).
        g_z: (2N,) the scaled gradient in Z, interleaved.
        c, s: (N,) cos and sin of each sample's box yaw (R_i).
        ffv: (N,) index t of the free theta of each sample (x[2N + t]), -1 for none.
        f: (N, 2) the direction of each free theta in the world [m] (rows without one unused).
        lb, ub: (n,) bounds of x = (Q, theta), n = 2N + n_ff.
        x0: (n,) warm start (clipped to the bounds); cold: start from the unconstrained minimiser.
        tol: multiplier sign tolerance, in the units of g.
    """
    N = c.shape[0]
    n = lb.shape[0]
    for i in range(n):
        if lb[i] > ub[i]:
            return np.full(n, np.nan), np.full(n, np.nan), np.full(2 * N, np.nan), 0, False
    theta_of = np.full(N, -1, dtype=np.int64)  # x index of each sample's theta
    for i in range(N):
        if ffv[i] >= 0:
            theta_of[i] = 2 * N + ffv[i]
    z_u = np.empty(2 * N)
    for i in range(N):
        for a in range(2):
            acc = 0.0
            for j in range(N):
                acc -= M_axis[i, j] * g_z[2 * j + a]
            z_u[2 * i + a] = acc
    x = np.empty(n)
    if cold:  # the unconstrained minimiser with every theta at 0: Q_i = R_i^T z_u,i
        x[2 * N :] = 0.0
        for i in range(N):
            zx, zy = z_u[2 * i], z_u[2 * i + 1]
            x[2 * i], x[2 * i + 1] = c[i] * zx + s[i] * zy, -s[i] * zx + c[i] * zy
    else:
        x[:] = x0
    x = np.minimum(np.maximum(x, lb), ub)
    at_lb = x <= lb
    at_ub = x >= ub
    rows = np.empty((n, 2))  # a_r: one row per active bound at most
    row_sample = np.empty(n, dtype=np.int64)
    row_d = np.empty(n)
    S = np.empty((n, n))
    L = np.empty((n, n))
    rhs = np.empty(n)
    lam = np.zeros(n)
    zs = np.empty(2 * N)
    d = np.zeros(n)
    # The face at each sample: the z-columns of its free variables (up to 3) and what they are
    # (0, 1: Q_i0, Q_i1; 2: theta), and the part of z_i from its fixed variables.
    cols = np.empty((N, 3, 2))
    which = np.empty((N, 3), dtype=np.int64)
    n_free = np.empty(N, dtype=np.int64)
    fixed_part = np.empty((N, 2))
    grad = np.empty(n)
    for it in range(1, max_iter + 1):
        # The face: its free variables at each sample, independent by construction (a theta
        # whose column would make them dependent is held where it is: z_i is as free without it),
        # and rows a_r . z_i = d_r where they leave z_i less than free. (Written out here: a
        # helper called per sample cost 100 ns a call in reference counts of its arrays.)
        nr = 0
        for i in range(N):
            q_fixed0 = at_lb[2 * i] or at_ub[2 * i]
            q_fixed1 = at_lb[2 * i + 1] or at_ub[2 * i + 1]
            th = theta_of[i]
            theta_fixed = True
            if th >= 0:
                theta_fixed = at_lb[th] or at_ub[th]
            m = 0
            if not q_fixed0:
                cols[i, m, 0], cols[i, m, 1], which[i, m] = c[i], s[i], 0
                m += 1
            if not q_fixed1:
                cols[i, m, 0], cols[i, m, 1], which[i, m] = -s[i], c[i], 1
                m += 1
            if not theta_fixed:
                parallel = False
                if m == 1:
                    cross = cols[i, 0, 0] * f[i, 1] - cols[i, 0, 1] * f[i, 0]
                    parallel = abs(cross) <= _PARALLEL * np.hypot(f[i, 0], f[i, 1])
                if m == 2 or parallel:
                    theta_fixed = True
                else:
                    cols[i, m, 0], cols[i, m, 1], which[i, m] = f[i, 0], f[i, 1], 2
                    m += 1
            n_free[i] = m
            q0 = x[2 * i] if q_fixed0 else 0.0
            q1 = x[2 * i + 1] if q_fixed1 else 0.0
            cx, cy = c[i] * q0 - s[i] * q1, s[i] * q0 + c[i] * q1
            if th >= 0 and theta_fixed:
                cx += f[i, 0] * x[th]
                cy += f[i, 1] * x[th]
            fixed_part[i, 0], fixed_part[i, 1] = cx, cy
            if m == 0:
                rows[nr, 0], rows[nr, 1], row_d[nr], row_sample[nr] = 1.0, 0.0, cx, i
                rows[nr + 1, 0], rows[nr + 1, 1], row_d[nr + 1], row_sample[nr + 1] = 0.0, 1.0, cy, i
                nr += 2
            elif m == 1:
                gx, gy = cols[i, 0, 0], cols[i, 0, 1]
                norm = np.hypot(gx, gy)
                nx, ny = -gy / norm, gx / norm
                rows[nr, 0], rows[nr, 1], row_d[nr], row_sample[nr] = nx, ny, nx * cx + ny * cy, i
                nr += 1
        # The face minimiser in Z.
        for r in range(nr):
            i = row_sample[r]
            rhs[r] = rows[r, 0] * z_u[2 * i] + rows[r, 1] * z_u[2 * i + 1] - row_d[r]
            for q in range(r + 1):
                j = row_sample[q]
                S[r, q] = M_axis[i, j] * (rows[r, 0] * rows[q, 0] + rows[r, 1] * rows[q, 1])
                S[q, r] = S[r, q]
        if nr > 0:
            Ss, Ls = S[:nr, :nr], L[:nr, :nr]
            Ls[:, :] = 0.0
            if not cholesky(Ss, Ls):
                return x, np.full(n, np.nan), np.full(2 * N, np.nan), it, False
            cholesky_solve(Ls, rhs[:nr], lam[:nr])
        for i in range(N):
            zx, zy = z_u[2 * i], z_u[2 * i + 1]
            for r in range(nr):
                w = M_axis[i, row_sample[r]] * lam[r]
                zx -= w * rows[r, 0]
                zy -= w * rows[r, 1]
            zs[2 * i], zs[2 * i + 1] = zx, zy
        # x at the face minimiser, and the direction towards it on the free variables.
        for i in range(N):
            m = n_free[i]
            ex, ey = zs[2 * i] - fixed_part[i, 0], zs[2 * i + 1] - fixed_part[i, 1]  # z_i* minus the fixed part
            d[2 * i] = d[2 * i + 1] = 0.0
            if ffv[i] >= 0:
                d[theta_of[i]] = 0.0
            if m == 2:  # solve [col0 col1] v = e
                a0, a1, b0, b1 = cols[i, 0, 0], cols[i, 0, 1], cols[i, 1, 0], cols[i, 1, 1]
                det = a0 * b1 - a1 * b0
                v0 = (ex * b1 - ey * b0) / det
                v1 = (a0 * ey - a1 * ex) / det
                var0 = 2 * i + which[i, 0] if which[i, 0] < 2 else theta_of[i]
                var1 = 2 * i + which[i, 1] if which[i, 1] < 2 else theta_of[i]
                d[var0] = v0 - x[var0]
                d[var1] = v1 - x[var1]
            elif m == 1:
                gx, gy = cols[i, 0, 0], cols[i, 0, 1]
                v = (gx * ex + gy * ey) / (gx * gx + gy * gy)
                var = 2 * i + which[i, 0] if which[i, 0] < 2 else theta_of[i]
                d[var] = v - x[var]
        if move_towards(x, d, lb, ub, at_lb, at_ub):
            continue
        # At the face minimiser the gradient in Z is -A^T lam; its multipliers in x are P^T of it.
        grad[:] = 0.0
        for r in range(nr):
            i = row_sample[r]
            gx, gy = -rows[r, 0] * lam[r], -rows[r, 1] * lam[r]
            grad[2 * i] += c[i] * gx + s[i] * gy
            grad[2 * i + 1] += -s[i] * gx + c[i] * gy
            if ffv[i] >= 0:
                grad[theta_of[i]] += f[i, 0] * gx + f[i, 1] * gy
        worst, worst_i = tol, -1
        for i in range(n):
            if at_lb[i] and -grad[i] > worst:
                worst, worst_i = -grad[i], i
            elif at_ub[i] and grad[i] > worst:
                worst, worst_i = grad[i], i
        if worst_i >= 0:  # release the bound pulling inwards hardest, one at a time
            at_lb[worst_i] = False
            at_ub[worst_i] = False
            continue
        return x, -grad, zs, it, bool(np.isfinite(x).all())
    return x, np.full(n, np.nan), np.full(2 * N, np.nan), max_iter, False
