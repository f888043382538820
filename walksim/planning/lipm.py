"""The discrete linear inverted pendulum of Sec. II and its preview matrices.

Per horizontal axis the state is ``(c, c_dot, c_ddot)`` [m, m/s, m/s^2], the control is the CoM
jerk [m/s^3], piecewise constant over periods of ``T`` seconds, and the output is the ZMP
``z = c - (h / g) c_ddot`` [m]. The x and y axes share every matrix (footnote 1 of the paper).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from math import sqrt

import numba
import numpy as np

from ..errors import ConfigError


@dataclass(frozen=True)
class Lipm:
    """A LIPM sampled every ``T`` seconds over a horizon of ``N`` periods.

    Attributes:
        T: sampling period [s].
        N: number of periods in the preview window.
        com_height: constant CoM height h above the floor [m].
        gravity: norm of the gravity acceleration g [m/s^2].
        first_period: duration of the first period [s], in (0, T]; None means T. Re-planning
            between two samples shortens the first period so that the later samples stay on the
            grid of the gait's timeline.
    """

    T: float = 0.1
    N: int = 15
    com_height: float = 0.26
    gravity: float = 9.8
    first_period: float | None = None

    def __post_init__(self) -> None:
        if not self.T > 0:
            raise ConfigError(f"sampling period T must be > 0 s, got {self.T}")
        if self.N < 2:
            raise ConfigError(f"horizon N must be >= 2 periods, got {self.N}")
        if not self.com_height > 0 or not self.gravity > 0:
            raise ConfigError("com_height and gravity must be > 0")
        if abs(self.T**2 - 6 * self.com_height / self.gravity) < 1e-9:
            raise ConfigError("T^2 = 6 h / g makes P_zu singular; change T or com_height")
        if self.first_period is not None and not 0 < self.first_period <= self.T:
            raise ConfigError(f"first_period must be in (0, T], got {self.first_period}")

    @property
    def T1(self) -> float:
        """Duration of the first period [s]."""
        return self.T if self.first_period is None else self.first_period

    @property
    def uniform(self) -> bool:
        return self.first_period is None or abs(self.first_period - self.T) < 1e-12

    @property
    def omega(self) -> float:
        """Natural frequency sqrt(g / h) of the pendulum [1/s]."""
        return sqrt(self.gravity / self.com_height)

    @property
    def A(self) -> np.ndarray:
        """State transition over one period, shape (3, 3)."""
        return transition(self.T)[0]

    @property
    def B(self) -> np.ndarray:
        """Jerk input over one period, shape (3,)."""
        return transition(self.T)[1]

    @property
    def C_z(self) -> np.ndarray:
        """ZMP output row, shape (3,)."""
        return np.array([1.0, 0.0, -self.com_height / self.gravity])

    def _state_rows(self, rows: np.ndarray) -> np.ndarray:
        i = np.arange(1, self.N + 1, dtype=float)[:, None]
        T = self.T
        return np.hstack([rows[0] * np.ones_like(i), rows[1] * i * T, rows[2] * i * i * T * T / 2])

    def _toeplitz(self, coeff) -> np.ndarray:
        d = np.subtract.outer(np.arange(self.N), np.arange(self.N)).astype(float)
        return np.where(d >= 0, coeff(d), 0.0)

    @cached_property
    def _recursive(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """(P_s, P_u) of the ZMP, position and velocity rows by recursion (a shortened first period)."""
        rows = {"z": self.C_z, "p": np.array([1.0, 0.0, 0.0]), "v": np.array([0.0, 1.0, 0.0])}
        return {name: preview_by_recursion(self, row) for name, row in rows.items()}

    @cached_property
    def P_zs(self) -> np.ndarray:
        """ZMP from the initial state, shape (N, 3): row i is [1, iT, i^2 T^2 / 2 - h/g]."""
        if not self.uniform:
            return self._recursive["z"][0]
        P = self._state_rows(np.array([1.0, 1.0, 1.0]))
        P[:, 2] -= self.com_height / self.gravity
        return P

    @cached_property
    def P_zu(self) -> np.ndarray:
        """ZMP from the jerks, shape (N, N), lower triangular."""
        if not self.uniform:
            return self._recursive["z"][1]
        T, hg = self.T, self.com_height / self.gravity
        return self._toeplitz(lambda d: (1 + 3 * d + 3 * d * d) * T**3 / 6 - T * hg)

    @cached_property
    def P_ps(self) -> np.ndarray:
        """CoM position from the initial state, shape (N, 3)."""
        if not self.uniform:
            return self._recursive["p"][0]
        return self._state_rows(np.array([1.0, 1.0, 1.0]))

    @cached_property
    def P_pu(self) -> np.ndarray:
        """CoM position from the jerks, shape (N, N)."""
        if not self.uniform:
            return self._recursive["p"][1]
        T = self.T
        return self._toeplitz(lambda d: (1 + 3 * d + 3 * d * d) * T**3 / 6)

    @cached_property
    def P_vs(self) -> np.ndarray:
        """CoM velocity from the initial state, shape (N, 3): row i is [0, 1, iT]."""
        if not self.uniform:
            return self._recursive["v"][0]
        i = np.arange(1, self.N + 1, dtype=float)
        return np.column_stack([np.zeros(self.N), np.ones(self.N), i * self.T])

    @cached_property
    def P_vu(self) -> np.ndarray:
        """CoM velocity from the jerks, shape (N, N)."""
        if not self.uniform:
            return self._recursive["v"][1]
        T = self.T
        return self._toeplitz(lambda d: (1 + 2 * d) * T * T / 2)

    @cached_property
    def P_zu_inv(self) -> np.ndarray:
        """Inverse of P_zu, shape (N, N) (lower triangular, grows like exp(omega T (i-j)))."""
        return np.linalg.solve(self.P_zu, np.eye(self.N))

    def step(self, state: np.ndarray, jerk: np.ndarray) -> np.ndarray:
        """Integrate one period: state (3, k) or (3,), jerk (k,) or scalar [m/s^3]."""
        return self.A @ state + np.multiply.outer(self.B, jerk)

    def zmp(self, state: np.ndarray) -> np.ndarray:
        """ZMP of a state (3, ...) [m]."""
        return self.C_z @ state


def transition(tau: float) -> tuple[np.ndarray, np.ndarray]:
    """(A (3, 3), B (3,)) of the triple integrator over tau seconds with a constant jerk."""
    return (np.array([[1.0, tau, tau * tau / 2], [0.0, 1.0, tau], [0.0, 0.0, 1.0]]),
            np.array([tau**3 / 6, tau * tau / 2, tau]))


@numba.njit(cache=True)
def propagate(state, jerks, first_period, T, tau):
    """The state (3, 2) tau seconds after ``state`` under piecewise-constant jerks (n, 2) [m/s^3]:
    the first lasts ``first_period``, the others T [s]. The exact triple integrator of
    ``transition``; compiled because the controller evaluates it at every control tick."""
    out = state.copy()
    for n in range(jerks.shape[0]):
        period = first_period if n == 0 else T
        h = min(tau, period)
        for a in range(2):
            c, v, acc, j = out[0, a], out[1, a], out[2, a], jerks[n, a]
            out[0, a] = c + h * v + h * h / 2 * acc + h ** 3 / 6 * j
            out[1, a] = v + h * acc + h * h / 2 * j
            out[2, a] = acc + h * j
        tau -= period
        if tau <= 1e-12:
            break
    return out


def preview_by_recursion(lipm: Lipm, output_row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Preview matrices (P_s (N, 3), P_u (N, N)) of any output row by the recursion of Sec. II.

    ``z_{k+tau} = C A^tau c_k + sum_{rho < tau} C A^(tau - rho - 1) B u_{k+rho}``, with the first
    period of ``lipm.T1`` seconds; the tests use it to check the closed forms, and it gives the
    matrices of a shortened first period.
    """
    A, B = transition(lipm.T)
    A1, B1 = transition(lipm.T1)
    N = lipm.N
    P_s = np.zeros((N, 3))
    P_u = np.zeros((N, N))
    # Phi_tau: state map after tau periods; G[rho]: the effect of u_rho on the state.
    phi = A1.copy()
    effects = [B1.copy()]
    for tau in range(1, N + 1):
        P_s[tau - 1] = output_row @ phi
        for rho, effect in enumerate(effects):
            P_u[tau - 1, rho] = output_row @ effect
        phi = A @ phi
        effects = [A @ e for e in effects] + [B.copy()]
    return P_s, P_u
