"""The QP of each formulation, built from a window and the objective.

Every formulation is posed as::

    minimize 1/2 x^T H x + g^T x   subject to   l <= C x <= u,   lb <= x <= ub

with maps back to the quantities of the paper: ``Z = Z_map x + Z_offset`` (interleaved, (2N,)),
``dF = dF_map x`` (the variable steps' displacements, (2 m_v,)).

- ``fixed`` (16): x = (Q, theta) with Q_k = R_k^T z_k - R_k^T ff_dir_k theta_k; only bounds.
- ``fixed_general``: x = Z, the same problem with general constraints (15).
- ``jerk``: x = U, Herdt et al. 2010: constraints on P_zs c + P_zu U.
- ``l2`` (18): x = (Z, dF), penalty mu/2 |dF|^2.
- ``l1`` (20): x = (Z, dV >= 0), dF_j = S dV_j, penalty mu/2 |dV|^2 + xi 1^T dV.
- ``linf`` (21): x = (Z, dV, w), -w <= dV <= w, penalty mu/2 |dV|^2 + nu/2 w^2 + xi w.

In the formulations with general constraints an F-F sample is constrained to its exact swept box
(``window.ff_hulls``: bounds plus one slab row) instead of a free theta, so that every Hessian but
that of ``fixed`` is positive definite. The Z-space cost is scaled by ``Objective.cost_scale``,
the jerk one by 1 / max|H|.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .objective import Objective
from .params import Gains
from .window import Window, ff_hulls

INF = np.inf


@dataclass
class QP:
    """A QP and the maps from its variables to Z and dF (see the module docstring)."""

    name: str
    H: np.ndarray
    g: np.ndarray
    C: np.ndarray
    l: np.ndarray
    u: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    Z_map: np.ndarray
    Z_offset: np.ndarray
    dF_map: np.ndarray
    cost_scale: float
    eps_abs: float = 1e-12  # dual tolerance that means ~1e-8 m of ZMP at this cost scale
    precondition: bool = False  # proxsuite's Ruiz equilibration: only the dense jerk rows need it
    factor: np.ndarray | None = None  # J^T with J J^T = H^-1 for the active-set solver, if known

    @property
    def n(self) -> int:
        return len(self.g)


def _rotations(yaw: np.ndarray) -> np.ndarray:
    """Block-diagonal R of the window, shape (2N, 2N)."""
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.zeros((2 * len(yaw), 2 * len(yaw)))
    i = np.arange(0, 2 * len(yaw), 2)
    R[i, i] = c
    R[i, i + 1] = -s
    R[i + 1, i] = s
    R[i + 1, i + 1] = c
    return R


def _ff_columns(window: Window) -> np.ndarray:
    """(2N, n_ff): the world direction that each free theta moves its sample's box centre."""
    N = window.N
    cols = np.zeros((2 * N, window.n_ff))
    for t, k in enumerate(np.flatnonzero(window.ff)):
        cols[2 * k : 2 * k + 2, t] = window.ff_dir[k]
    return cols


def _coef_map(window: Window) -> np.ndarray:
    """(2N, 2 m_v): contribution of the stacked dF to each sample's box centre (T of (17))."""
    return np.kron(window.coef, np.eye(2))


def build_fixed(window: Window, objective: Objective, state: np.ndarray) -> QP:
    """Eq. (16): the simply bounded QP in Q = R^T Z (free theta shifted into Q on F-F samples)."""
    N, n_ff = window.N, window.n_ff
    R = _rotations(window.yaw)
    ff_cols = _ff_columns(window)
    Z_map = np.hstack([R, ff_cols])
    H_z = objective.H
    scale = objective.cost_scale
    g_z = objective.g(state, window.zmp_ref)
    c, s = np.cos(window.yaw), np.sin(window.yaw)
    cx, cy = window.centre[:, 0], window.centre[:, 1]
    centre_local = np.column_stack([c * cx + s * cy, c * cy - s * cx]).reshape(-1)  # R_k^T centre_k
    lb = np.concatenate([window.lo.reshape(-1) + centre_local, np.zeros(n_ff)])
    ub = np.concatenate([window.hi.reshape(-1) + centre_local, np.full(n_ff, window.theta_max)])
    n = 2 * N + n_ff
    return QP(
        "fixed",
        scale * (Z_map.T @ H_z @ Z_map),
        scale * (Z_map.T @ g_z),
        np.zeros((0, n)),
        np.zeros(0),
        np.zeros(0),
        lb,
        ub,
        Z_map,
        np.zeros(2 * N),
        np.zeros((0, n)),
        scale,
    )


def build_general(
    window: Window, objective: Objective, state: np.ndarray, gains: Gains, jerk: bool = False
) -> QP:
    """Every formulation with general constraints (all but ``fixed``); see the module docstring."""
    N, m_v = window.N, len(window.variable_steps)
    form = gains.formulation
    if form == "fixed":
        m_v = 0  # fixed_general and jerk: no foot variables
    S = gains.directions if form == "l1" else np.eye(2)
    s = S.shape[1] if m_v else 0
    n_foot = s * m_v
    n_w = 1 if form == "linf" and m_v else 0
    n = 2 * N + n_foot + n_w
    i_foot, i_w = 2 * N, 2 * N + n_foot

    H = np.zeros((n, n))
    g = np.zeros(n)
    Z_map = np.zeros((2 * N, n))
    if jerk:
        Z_map[:, : 2 * N] = np.kron(objective.lipm.P_zu, np.eye(2))
        Z_offset = objective.zmp_offset(state)
        H[: 2 * N, : 2 * N] = objective.H_jerk
        g[: 2 * N] = objective.g_jerk(state, window.zmp_ref)
    else:
        Z_map[:, : 2 * N] = np.eye(2 * N)
        Z_offset = np.zeros(2 * N)
        H[: 2 * N, : 2 * N] = objective.H
        g[: 2 * N] = objective.g(state, window.zmp_ref)
    scale = objective.jerk_scale if jerk else objective.cost_scale
    dV_map = np.zeros((n_foot, n))
    dV_map[:, i_foot:i_w] = np.eye(n_foot)
    dF_map = np.kron(np.eye(m_v), S) @ dV_map if m_v else np.zeros((0, n))
    if n_foot:
        H[i_foot:i_w, i_foot:i_w] = gains.mu * np.eye(n_foot)
        if form == "l1":
            g[i_foot:i_w] = gains.xi
    if n_w:
        H[i_w, i_w] = gains.nu
        g[i_w] = gains.xi

    lb = np.full(n, -INF)
    ub = np.full(n, INF)
    rows, lows, ups = [], [], []

    # ZMP in its boxes: lo <= R^T (Z - centre - T dF) <= hi; an F-F sample in its swept box.
    Rt = _rotations(window.yaw).T
    box_rows = Rt @ (Z_map - _coef_map(window)[:, : 2 * m_v] @ dF_map)
    offset = Rt @ (window.centre.reshape(-1) - Z_offset)
    lo, hi = window.lo.copy(), window.hi.copy()
    for hull in ff_hulls(window):
        k = hull.sample
        lo[k], hi[k] = hull.lo, hull.hi
        rows.append(hull.normal @ box_rows[2 * k : 2 * k + 2][None])
        across = hull.normal @ offset[2 * k : 2 * k + 2]
        lows.append([hull.slab_lo + across])
        ups.append([hull.slab_hi + across])
    rows.insert(0, box_rows)
    lows.insert(0, lo.reshape(-1) + offset)
    ups.insert(0, hi.reshape(-1) + offset)

    if m_v:
        if form == "l1":
            lb[i_foot:i_w] = 0.0
        if window.swing >= 0:
            sw = slice(2 * window.swing, 2 * window.swing + 2)
            if form == "l1":
                rows.append(dF_map[sw])
                lows.append(window.swing_lo)
                ups.append(window.swing_hi)
            else:
                lb[i_foot + sw.start : i_foot + sw.stop] = window.swing_lo
                ub[i_foot + sw.start : i_foot + sw.stop] = window.swing_hi
        if n_w:
            lb[i_w] = 0.0
            w_col = np.zeros((n_foot, n))
            w_col[:, i_w] = 1.0
            rows += [dV_map - w_col, dV_map + w_col]
            lows += [np.full(n_foot, -INF), np.zeros(n_foot)]
            ups += [np.zeros(n_foot), np.full(n_foot, INF)]
        for zone in window.zones:
            Rz = _rotations(np.array([zone.yaw])).T
            rel = np.zeros((2, n))
            if zone.next_var >= 0:
                rel += dF_map[2 * zone.next_var : 2 * zone.next_var + 2]
            if zone.prev_var >= 0:
                rel -= dF_map[2 * zone.prev_var : 2 * zone.prev_var + 2]
            base = Rz @ (zone.next_fixed - zone.prev_fixed)
            rows.append(Rz @ rel)
            lows.append(zone.lo - base)
            ups.append(zone.hi - base)

    # H is block diagonal: the constant Z (or U) block and a diagonal foot block.
    factor = np.zeros((n, n))
    factor[: 2 * N, : 2 * N] = objective.factor_jerk if jerk else objective.factor
    foot = np.arange(2 * N, n)
    foot_diag = scale * np.diag(H)[2 * N :]
    factor[foot, foot] = 1.0 / np.sqrt(np.maximum(foot_diag, 1e-300))
    name = ("jerk" if jerk else "fixed_general") if form == "fixed" else form
    return QP(
        name,
        scale * H,
        scale * g,
        np.vstack(rows),
        np.concatenate(lows),
        np.concatenate(ups),
        lb,
        ub,
        Z_map,
        Z_offset,
        dF_map,
        scale,
        1e-9 if jerk else 1e-12,
        jerk,
        factor if np.all(foot_diag > 0) else None,
    )


def build_qp(window: Window, objective: Objective, state: np.ndarray, gains: Gains) -> QP:
    """The QP of ``gains.formulation`` for this window: (16) for ``fixed``, else (18), (20), (21)."""
    if gains.formulation == "fixed":
        return build_fixed(window, objective, state)
    return build_general(window, objective, state, gains)
