"""The objective (14) in the ZMP variables and in the jerk variables.

Both act on the window's stacked samples with the axes interleaved: ``Z = (z_1x, z_1y, z_2x, ...)``
of shape (2N,), and likewise ``U``. Per axis the matrices are those of ``Lipm``; across the axes
they are ``kron(M, I_2)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numba
import numpy as np

from ..._aot import compiled
from ..lipm import Lipm
from ...qp.activeset import inverse_factor
from .params import MpcParams


@dataclass(frozen=True)
class Objective:
    """The cost J = alpha/2 |C_dot - C_dot_ref|^2 + beta/2 |Z - Z_ref|^2 + gamma/2 |U|^2."""

    lipm: Lipm
    params: MpcParams

    @cached_property
    def H_axis(self) -> np.ndarray:
        """Hessian of (14) in Z for one axis, shape (N, N)."""
        lipm, p = self.lipm, self.params
        Pinv = lipm.P_zu_inv
        VP = lipm.P_vu @ Pinv
        return p.gamma * Pinv.T @ Pinv + p.alpha * VP.T @ VP + p.beta * np.eye(lipm.N)

    def prepare(self) -> None:
        """Compute now the cached matrices that the Z-space QPs use (the factor of H, H_axis^-1,
        the gradient maps, the cost scale), instead of at the first QP built with them."""
        _ = (self.H_axis_inv, self.P_c, self.velocity_gradient, self.velocity_ref, self.factor, self.Z_map_identity)

    @cached_property
    def H_axis_inv(self) -> np.ndarray:
        """H_axis^-1, shape (N, N) (the box solver of ``fixed`` works with it)."""
        inv = np.linalg.inv(self.H_axis)
        return (inv + inv.T) / 2

    @cached_property
    def P_c(self) -> np.ndarray:
        """State-to-gradient map of (14) in Z for one axis, shape (N, 3)."""
        lipm, p = self.lipm, self.params
        Pinv = lipm.P_zu_inv
        VP = lipm.P_vu @ Pinv
        return p.alpha * VP.T @ (lipm.P_vs - VP @ lipm.P_zs) - p.gamma * Pinv.T @ Pinv @ lipm.P_zs

    @cached_property
    def velocity_gradient(self) -> np.ndarray:
        """d g / d C_dot_ref for one axis, shape (N,): -alpha P_zu^-T P_vu^T 1."""
        lipm = self.lipm
        return -self.params.alpha * (lipm.P_vu @ lipm.P_zu_inv).T @ np.ones(lipm.N)

    @cached_property
    def H(self) -> np.ndarray:
        """Hessian in the interleaved Z, shape (2N, 2N)."""
        return np.kron(self.H_axis, np.eye(2))

    def g(self, state: np.ndarray, zmp_ref: np.ndarray) -> np.ndarray:
        """Gradient in the interleaved Z, shape (2N,).

        Args:
            state: (3, 2) CoM position, velocity, acceleration per axis (columns x, y).
            zmp_ref: (N, 2) ZMP reference in the world [m].
        """
        return _call_gradient_z(self.P_c, self.velocity_gradient, self.velocity_ref, self.params.beta, state, zmp_ref)

    @cached_property
    def velocity_ref(self) -> np.ndarray:
        """(2,) CoM velocity reference [m/s]."""
        return np.asarray(self.params.com_velocity_ref, dtype=np.float64)

    @cached_property
    def H_jerk(self) -> np.ndarray:
        """Hessian of (14) in the interleaved jerks U, shape (2N, 2N)."""
        lipm, p = self.lipm, self.params
        H = p.alpha * lipm.P_vu.T @ lipm.P_vu + p.beta * lipm.P_zu.T @ lipm.P_zu
        return np.kron(H + p.gamma * np.eye(lipm.N), np.eye(2))

    def g_jerk(self, state: np.ndarray, zmp_ref: np.ndarray) -> np.ndarray:
        """Gradient in the interleaved jerks U, shape (2N,)."""
        lipm, p = self.lipm, self.params
        vel = np.asarray(self.params.com_velocity_ref)
        g = p.alpha * lipm.P_vu.T @ (lipm.P_vs @ state - vel) + p.beta * lipm.P_zu.T @ (
            lipm.P_zs @ state - zmp_ref
        )
        return g.reshape(-1)

    def zmp_offset(self, state: np.ndarray) -> np.ndarray:
        """P_zs c_hat in the interleaved Z, shape (2N,)."""
        return (self.lipm.P_zs @ state).reshape(-1)

    def jerks_from_zmp(self, state: np.ndarray, Z: np.ndarray) -> np.ndarray:
        """U = P_zu^-1 (Z - P_zs c_hat), shape (N, 2) [m/s^3]."""
        return _call_jerks_from_zmp(self.lipm.P_zu_inv, self.lipm.P_zs, state, np.ascontiguousarray(Z).reshape(-1, 2))

    @cached_property
    def cost_scale(self) -> float:
        """Factor applied to the Z-space cost: 1e-4 / lambda_min(H).

        With it the weakest direction of the scaled Hessian has curvature 1e-4 and the largest
        about 1e4 (cond(H) ~ 1e8), so a dual tolerance of 1e-12 bounds the ZMP error by about
        1e-8 m in every direction; scaling by 1 / max|H| instead (the usual advice) leaves the
        weak directions resolved only to eps * cond(H), and proxsuite then stops centimetres
        away from the optimum or runs to its iteration cap.
        """
        return 1e-4 / float(np.linalg.eigvalsh(self.H_axis)[0])

    @cached_property
    def factor(self) -> np.ndarray:
        """L^-1 of the scaled Z-space Hessian cost_scale * H, shape (2N, 2N) (for the active-set
        solver, which needs J = L^-T; H is the same in every window)."""
        return _call_inverse_factor(self.cost_scale * self.H)

    @cached_property
    def jerk_scale(self) -> float:
        """Factor applied to the jerk-space cost: 1 / max|H_jerk|."""
        return 1.0 / float(np.abs(self.H_jerk).max())

    @cached_property
    def factor_jerk(self) -> np.ndarray:
        """L^-1 of jerk_scale * H_jerk, shape (2N, 2N)."""
        return _call_inverse_factor(self.jerk_scale * self.H_jerk)

    @cached_property
    def Z_map_identity(self) -> np.ndarray:
        """Z from the Z variables, shape (2N, 2N)."""
        return np.eye(2 * self.lipm.N)

    @cached_property
    def Z_map_jerk(self) -> np.ndarray:
        """Z from the interleaved jerks: kron(P_zu, I_2), shape (2N, 2N)."""
        return np.kron(self.lipm.P_zu, np.eye(2))


_SHARED: dict[tuple[str, str], Objective] = {}  # shared_objective's, by the parameters' reprs
_SHARED_MAX = 64  # objectives kept at most (a controller asks for one per first period: five at 50 Hz)


def shared_objective(lipm: Lipm, params: MpcParams) -> Objective:
    """The ``Objective(lipm, params)`` of this process for these parameters (equal to the bit: keyed
    on their reprs, which round-trip every float), so that its matrices are computed once per
    process rather than once per run (about 3 ms of a run's set-up). An objective is an immutable
    value: its matrices are computed on first use and never written."""
    key = (repr(lipm), repr(params))
    objective = _SHARED.get(key)
    if objective is None:
        if len(_SHARED) >= _SHARED_MAX:
            _SHARED.clear()
        objective = _SHARED[key] = Objective(lipm, params)
    return objective


@numba.njit(cache=True)
def gradient_z(P_c, velocity_gradient, velocity_ref, beta, state, zmp_ref):
    """g = P_c c_hat - beta Z_ref + velocity_gradient C_dot_ref, interleaved (2N,) (see Objective.g)."""
    N = P_c.shape[0]
    g = np.empty(2 * N)
    for i in range(N):
        for a in range(2):
            acc = -beta * zmp_ref[i, a] + velocity_gradient[i] * velocity_ref[a]
            for j in range(3):
                acc += P_c[i, j] * state[j, a]
            g[2 * i + a] = acc
    return g


@numba.njit(cache=True)
def jerks_from_zmp(P_zu_inv, P_zs, state, zmp):
    """U = P_zu^-1 (Z - P_zs c_hat) (N, 2) [m/s^3] from the ZMP (N, 2) and the state (3, 2)."""
    N = zmp.shape[0]
    rel = np.empty((N, 2))
    for j in range(N):
        for a in range(2):
            rel[j, a] = zmp[j, a] - (P_zs[j, 0] * state[0, a] + P_zs[j, 1] * state[1, a] + P_zs[j, 2] * state[2, a])
    jerks = np.empty((N, 2))
    for i in range(N):
        for a in range(2):
            acc = 0.0
            for j in range(N):
                acc += P_zu_inv[i, j] * rel[j, a]
            jerks[i, a] = acc
    return jerks


# What Python calls: the ahead-of-time compiled kernels where built (``walksim._aot``).
_call_gradient_z = compiled(gradient_z)
_call_jerks_from_zmp = compiled(jerks_from_zmp)
_call_inverse_factor = compiled(inverse_factor)
