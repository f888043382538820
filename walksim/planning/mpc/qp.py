"""The QP of each formulation, built from a window and the objective.

Every formulation is posed as::

    minimize 1/2 x^T H x + g^T x   subject to   l <= C x <= u,   lb <= x <= ub

with maps back to the quantities of the paper: ``Z = Z_map x + Z_offset`` (interleaved, (2N,)) and
``dF = dF_map x`` (the variable steps' displacements, (2 m_v,)).

- ``fixed`` (16): x = (Q, theta) with Q_k = R_k^T z_k - R_k^T ff_dir_k theta_k; only bounds.
- ``fixed_general``: x = Z, the same problem with general constraints (15).
- ``jerk``: x = U, Herdt et al. 2010: constraints on P_zs c + P_zu U.
- ``l2`` (18): x = (Z, dF), penalty mu/2 |dF|^2.
- ``l1`` (20): x = (Z, dV >= 0), dF_j = S dV_j, penalty mu/2 |dV|^2 + xi 1^T dV.
- ``linf`` (21): x = (Z, dV, w), dF_j = S dV_j (S = I unless more directions are given),
  -w <= dV <= w, penalty mu/2 |dV|^2 + nu/2 w^2 + xi w; with ``Gains.per_direction`` one w_b
  per direction b of S, -w_b <= dV_jb <= w_b, penalty mu/2 |dV|^2 + sum_b (nu/2 w_b^2 + xi w_b).

In the formulations with general constraints an F-F sample is constrained to its exact swept box
(``Window.hull_*`` and ``slab_*``: bounds plus one slab row) instead of a free theta, so that every
Hessian but that of ``fixed`` is positive definite; with ``MpcParams.double_support`` "hull" or
"two_theta" it is constrained to its polygon (``Window.ff_rows``, appended after the other rows),
and ``fixed`` is then posed as ``fixed_general``. The Z-space cost is scaled by
``Objective.cost_scale``, the jerk one by ``Objective.jerk_scale``. The matrices are filled by
compiled kernels (``_fixed_qp``, ``general_qp``); the QP is rebuilt every sample.
"""

from __future__ import annotations

import numba
import numpy as np

from ..._aot import compiled
from ...qp.problem import QP
from .objective import Objective, gradient_z
from .params import Gains
from .window import (CENTRE, FF_DIR, HI, HULL_HI, HULL_LO, LO, SLAB_HI, SLAB_LO, SLAB_NORMAL, YAW, Z_HI, Z_LO,
                     Z_NEXT_FIXED, Z_NEXT_VAR, Z_PREV_FIXED, Z_PREV_VAR, Z_YAW, ZMP_REF, Window)


def build_fixed(window: Window, objective: Objective, state: np.ndarray) -> QP:
    """Eq. (16): the simply bounded QP in Q = R^T Z (free theta shifted into Q on F-F samples)."""
    scale = objective.cost_scale
    H, g, lb, ub, Z_map, H_inv = _fixed_qp(
        objective.H_axis, objective.H_axis_inv, objective.P_c, objective.velocity_gradient, objective.velocity_ref,
        objective.params.beta, state, window.samples, window.ff, window.theta_max, scale,
    )
    n = len(g)
    empty = np.zeros((0, n))
    return QP("fixed", H, g, empty, np.zeros(0), np.zeros(0), lb, ub, Z_map, np.zeros(2 * window.N), empty, scale,
              inverse=H_inv if len(H_inv) else None)


@numba.njit(cache=True)
def _rotated_blocks(A, c, s, factor, out):
    """out[2i:2i+2, 2j:2j+2] = factor A[i, j] R_i^T R_j = factor A[i, j] rot(yaw_j - yaw_i), for i, j < N."""
    N = A.shape[0]
    for i in range(N):
        for j in range(N):
            h = factor * A[i, j]
            cd = c[i] * c[j] + s[i] * s[j]
            sd = c[i] * s[j] - s[i] * c[j]
            out[2 * i, 2 * j], out[2 * i, 2 * j + 1] = h * cd, -h * sd
            out[2 * i + 1, 2 * j], out[2 * i + 1, 2 * j + 1] = h * sd, h * cd


@numba.njit(cache=True)
def _fixed_qp(H_axis, H_axis_inv, P_c, velocity_gradient, velocity_ref, beta, state, samples, ff, theta_max, scale):
    """(H, g, lb, ub, Z_map, H^-1) of (16); Z = Z_map x with Z_map = [R, ff columns].

    H^-1 = R^T (H_Z)^-1 R costs no more than H when there is no free theta (R is orthogonal);
    with one, H is singular and the returned inverse is empty (0, 0).
    """
    g_z = gradient_z(P_c, velocity_gradient, velocity_ref, beta, state, samples[:, ZMP_REF : ZMP_REF + 2])
    yaw = samples[:, YAW]
    ff_dir = samples[:, FF_DIR : FF_DIR + 2]
    N = yaw.shape[0]
    ffs = np.flatnonzero(ff)
    n_ff = ffs.shape[0]
    n = 2 * N + n_ff
    c, s = np.cos(yaw), np.sin(yaw)
    H = np.empty((n, n))
    _rotated_blocks(H_axis, c, s, scale, H)  # block (i, j) of R^T H R is H_axis[i, j] R_i^T R_j
    if n_ff == 0:
        H_inv = np.empty((n, n))
        _rotated_blocks(H_axis_inv, c, s, 1.0 / scale, H_inv)
    else:
        H_inv = np.empty((0, 0))
    for t in range(n_ff):
        k = ffs[t]
        dx, dy = ff_dir[k, 0], ff_dir[k, 1]
        for i in range(N):
            h = scale * H_axis[i, k]
            a0, a1 = h * (c[i] * dx + s[i] * dy), h * (-s[i] * dx + c[i] * dy)  # R_i^T H_ik ff_k
            H[2 * i, 2 * N + t] = H[2 * N + t, 2 * i] = a0
            H[2 * i + 1, 2 * N + t] = H[2 * N + t, 2 * i + 1] = a1
        for r in range(n_ff):
            kr = ffs[r]
            H[2 * N + t, 2 * N + r] = scale * H_axis[k, kr] * (dx * ff_dir[kr, 0] + dy * ff_dir[kr, 1])
    lb, ub = fixed_bounds(samples, ffs, theta_max, c, s)
    g = np.empty(n)
    Z_map = np.zeros((2 * N, n))
    for i in range(N):
        gx, gy = g_z[2 * i], g_z[2 * i + 1]
        g[2 * i], g[2 * i + 1] = scale * (c[i] * gx + s[i] * gy), scale * (-s[i] * gx + c[i] * gy)
        Z_map[2 * i, 2 * i], Z_map[2 * i, 2 * i + 1] = c[i], -s[i]
        Z_map[2 * i + 1, 2 * i], Z_map[2 * i + 1, 2 * i + 1] = s[i], c[i]
    for t in range(n_ff):
        k = ffs[t]
        g[2 * N + t] = scale * (ff_dir[k, 0] * g_z[2 * k] + ff_dir[k, 1] * g_z[2 * k + 1])
        Z_map[2 * k, 2 * N + t], Z_map[2 * k + 1, 2 * N + t] = ff_dir[k, 0], ff_dir[k, 1]
    return H, g, lb, ub, Z_map, H_inv


@numba.njit(cache=True)
def fixed_bounds(samples, ffs, theta_max, c, s):
    """(lb, ub) of x = (Q, theta) in (16): R_i^T centre_i + the box, and [0, theta_max] for the
    free theta of each F-F sample ``ffs[t]``; c, s (N,): cos and sin of each sample's yaw."""
    N = samples.shape[0]
    n = 2 * N + ffs.shape[0]
    lb = np.empty(n)
    ub = np.empty(n)
    for i in range(N):
        cx, cy = samples[i, CENTRE], samples[i, CENTRE + 1]
        q0, q1 = c[i] * cx + s[i] * cy, -s[i] * cx + c[i] * cy  # R_i^T centre_i
        lb[2 * i], ub[2 * i] = samples[i, LO] + q0, samples[i, HI] + q0
        lb[2 * i + 1], ub[2 * i + 1] = samples[i, LO + 1] + q1, samples[i, HI + 1] + q1
    for t in range(ffs.shape[0]):
        lb[2 * N + t], ub[2 * N + t] = 0.0, theta_max
    return lb, ub


def build_general(
    window: Window, objective: Objective, state: np.ndarray, gains: Gains, jerk: bool = False
) -> QP:
    """Every formulation with general constraints (all but ``fixed``); see the module docstring."""
    form = gains.formulation
    if jerk:
        scale = objective.jerk_scale
        H_block, factor_block = objective.H_jerk, objective.factor_jerk
        g_block = objective.g_jerk(state, window.zmp_ref)
        Z_block, Z_offset = objective.Z_map_jerk, objective.zmp_offset(state)
    else:
        scale = objective.cost_scale
        H_block, factor_block = objective.H, objective.factor
        g_block = objective.g(state, window.zmp_ref)
        Z_block, Z_offset = objective.Z_map_identity, np.zeros(2 * window.N)
    feet = form != "fixed"  # fixed_general and jerk: no foot variables
    coef = window.coef if feet else window.coef[:, :0]
    H, g, C, l, u, lb, ub, Z_map, dF_map, factor, ok = _call_general_qp(
        scale * H_block, scale * g_block, factor_block, Z_block, Z_offset, window.samples, coef, window.ff,
        window.swing if feet else -1, window.swing_box, window.zone_table, gains.S, scale * gains.mu,
        scale * gains.xi, scale * gains.nu, form == "l1", gains.linf_groups, gains.swing_box_rows,
    )
    if len(window.ff_rows):
        C, l, u = _with_polygon_rows(window.ff_rows, C, l, u, Z_block, Z_offset)
    name = ("jerk" if jerk else "fixed_general") if form == "fixed" else form
    return QP(name, H, g, C, l, u, lb, ub, Z_map, Z_offset, dF_map, scale, 1e-9 if jerk else 1e-12, jerk,
              factor if ok else None)


def _with_polygon_rows(ff_rows, C, l, u, Z_block, Z_offset):
    """(C, l, u) with the rows a^T z_k <= b of an F-F polygon (``Window.ff_rows``) appended;
    z_k = Z_block[2k:2k+2] x[:2N] + Z_offset[2k:2k+2] (its feet are landed: no dF term)."""
    k = ff_rows[:, 0].astype(int)
    a = ff_rows[:, 1:3]
    rows = np.zeros((len(ff_rows), C.shape[1]))
    n2 = Z_block.shape[1]
    rows[:, :n2] = a[:, :1] * Z_block[2 * k] + a[:, 1:] * Z_block[2 * k + 1]
    upper = ff_rows[:, 3] - a[:, 0] * Z_offset[2 * k] - a[:, 1] * Z_offset[2 * k + 1]
    return np.vstack([C, rows]), np.r_[l, np.full(len(rows), -np.inf)], np.r_[u, upper]


@numba.njit(cache=True)
def displacement_map(N, m_v, S, n):
    """dF_map (2 m_v, n) of ``general_qp``'s variables x = (Z (2N,), dV (s m_v,), ...): dF_j = S dV_j."""
    s = S.shape[1]
    dF_map = np.zeros((2 * m_v, n))
    for j in range(m_v):
        for a in range(2):
            for b in range(s):
                dF_map[2 * j + a, 2 * N + s * j + b] = S[a, b]
    return dF_map


@numba.njit(cache=True)
def general_qp(H_block, g_block, factor_block, Z_block, Z_offset, samples, coef, ff, swing, swing_box, zones,
                S, mu, xi, nu, is_l1, linf_groups, swing_rows):
    """(H, g, C, l, u, lb, ub, Z_map, dF_map, factor, factor_ok) of a formulation in Z or U.

    x = (block (2N,), dV (s m_v,), w (linf_groups,)); Z = Z_block x[:2N] + Z_offset; dF_j = S dV_j;
    with one w (the paper's (21)) it bounds every dV_jb, with s of them w_b bounds dV_jb.
    """
    yaw, centre = samples[:, YAW], samples[:, CENTRE : CENTRE + 2]
    box_lo, box_hi = samples[:, HULL_LO : HULL_LO + 2], samples[:, HULL_HI : HULL_HI + 2]
    slab_normal, slab_lo, slab_hi = samples[:, SLAB_NORMAL : SLAB_NORMAL + 2], samples[:, SLAB_LO], samples[:, SLAB_HI]
    swing_lo, swing_hi = swing_box[0], swing_box[1]
    N = yaw.shape[0]
    m_v = coef.shape[1]
    s = S.shape[1]
    n_foot = s * m_v
    n_w = linf_groups if m_v > 0 else 0
    n = 2 * N + n_foot + n_w
    i_w = 2 * N + n_foot
    ffs = np.flatnonzero(ff)
    n_z = zones.shape[0] if m_v > 0 else 0
    has_swing_rows = swing_rows and swing >= 0 and m_v > 0
    m = 2 * N + ffs.shape[0] + (2 if has_swing_rows else 0) + (2 * n_foot if n_w else 0) + 2 * n_z
    inf = np.inf

    H = np.zeros((n, n))
    g = np.zeros(n)
    factor = np.zeros((n, n))
    H[: 2 * N, : 2 * N] = H_block
    g[: 2 * N] = g_block
    factor[: 2 * N, : 2 * N] = factor_block
    ok = True
    for e in range(n_foot):
        H[2 * N + e, 2 * N + e] = mu
        g[2 * N + e] = xi if is_l1 else 0.0
    for q in range(n_w):
        H[i_w + q, i_w + q] = nu
        g[i_w + q] = xi
    for e in range(2 * N, n):
        if H[e, e] > 0.0:
            factor[e, e] = 1.0 / np.sqrt(H[e, e])
        else:
            ok = False
    lb = np.full(n, -inf)
    ub = np.full(n, inf)
    if is_l1:
        lb[2 * N : i_w] = 0.0
    for q in range(n_w):
        lb[i_w + q] = 0.0
    Z_map = np.zeros((2 * N, n))
    Z_map[:, : 2 * N] = Z_block
    dF_map = displacement_map(N, m_v, S, n)

    C = np.zeros((m, n))
    l = np.empty(m)
    u = np.empty(m)
    # ZMP in its boxes: box_lo <= R_k^T (z_k - centre_k - sum_j coef_kj S dV_j) <= box_hi.
    offset = np.empty((N, 2))  # R_k^T (centre_k - Z_offset_k)
    for k in range(N):
        c, sn = np.cos(yaw[k]), np.sin(yaw[k])
        off0 = c * (centre[k, 0] - Z_offset[2 * k]) + sn * (centre[k, 1] - Z_offset[2 * k + 1])
        off1 = -sn * (centre[k, 0] - Z_offset[2 * k]) + c * (centre[k, 1] - Z_offset[2 * k + 1])
        offset[k, 0], offset[k, 1] = off0, off1
        for col in range(2 * N):
            C[2 * k, col] = c * Z_block[2 * k, col] + sn * Z_block[2 * k + 1, col]
            C[2 * k + 1, col] = -sn * Z_block[2 * k, col] + c * Z_block[2 * k + 1, col]
        for j in range(m_v):
            w = coef[k, j]
            if w == 0.0:
                continue
            for b in range(s):
                C[2 * k, 2 * N + s * j + b] = -w * (c * S[0, b] + sn * S[1, b])
                C[2 * k + 1, 2 * N + s * j + b] = -w * (-sn * S[0, b] + c * S[1, b])
        l[2 * k], u[2 * k] = box_lo[k, 0] + off0, box_hi[k, 0] + off0
        l[2 * k + 1], u[2 * k + 1] = box_lo[k, 1] + off1, box_hi[k, 1] + off1
    row = 2 * N
    # F-F samples: the slab across the sweep.
    for t in range(ffs.shape[0]):
        k = ffs[t]
        nx, ny = slab_normal[k, 0], slab_normal[k, 1]
        C[row] = nx * C[2 * k] + ny * C[2 * k + 1]
        across = nx * offset[k, 0] + ny * offset[k, 1]
        l[row], u[row] = slab_lo[k] + across, slab_hi[k] + across
        row += 1
    if m_v > 0 and swing >= 0:
        if has_swing_rows:  # dF = S dV of the swing step within its bounds
            for a in range(2):
                for b in range(s):
                    C[row, 2 * N + s * swing + b] = S[a, b]
                l[row], u[row] = swing_lo[a], swing_hi[a]
                row += 1
        else:
            for a in range(2):
                lb[2 * N + 2 * swing + a] = swing_lo[a]
                ub[2 * N + 2 * swing + a] = swing_hi[a]
    if n_w:  # -w <= dV_e <= w, with w that of dV_e's direction if there are several
        for e in range(n_foot):
            i_e = i_w + (0 if n_w == 1 else e % s)
            C[row, 2 * N + e], C[row, i_e] = 1.0, -1.0
            l[row], u[row] = -inf, 0.0
            C[row + 1, 2 * N + e], C[row + 1, i_e] = 1.0, 1.0
            l[row + 1], u[row + 1] = 0.0, inf
            row += 2
    # Safety zones (13): lo <= R_z^T (F_next - F_prev) <= hi.
    for z in range(n_z):
        c, sn = np.cos(zones[z, Z_YAW]), np.sin(zones[z, Z_YAW])
        dx = zones[z, Z_NEXT_FIXED] - zones[z, Z_PREV_FIXED]
        dy = zones[z, Z_NEXT_FIXED + 1] - zones[z, Z_PREV_FIXED + 1]
        base0, base1 = c * dx + sn * dy, -sn * dx + c * dy
        for side in range(2):
            j = int(zones[z, Z_NEXT_VAR if side == 1 else Z_PREV_VAR])
            if j < 0:
                continue
            sign = 1.0 if side == 1 else -1.0
            for b in range(s):
                C[row, 2 * N + s * j + b] += sign * (c * S[0, b] + sn * S[1, b])
                C[row + 1, 2 * N + s * j + b] += sign * (-sn * S[0, b] + c * S[1, b])
        l[row], u[row] = zones[z, Z_LO] - base0, zones[z, Z_HI] - base0
        l[row + 1], u[row + 1] = zones[z, Z_LO + 1] - base1, zones[z, Z_HI + 1] - base1
        row += 2
    return H, g, C, l, u, lb, ub, Z_map, dF_map, factor, ok


def build_qp(window: Window, objective: Objective, state: np.ndarray, gains: Gains) -> QP:
    """The QP of ``gains.formulation`` for this window: (16) for ``fixed``, else (18), (20), (21).

    ``fixed`` with an F-F polygon (``Window.ff_rows``: double support "hull" or "two_theta") has
    general constraints: it is posed in Z with them (``fixed_general``)."""
    if gains.formulation == "fixed":
        if len(window.ff_rows):
            return build_general(window, objective, state, gains)
        return build_fixed(window, objective, state)
    return build_general(window, objective, state, gains)


# What Python calls: the ahead-of-time compiled kernels where built (``walksim._aot``).
_call_general_qp = compiled(general_qp)
