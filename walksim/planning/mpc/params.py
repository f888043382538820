"""Parameters of the pattern generator and of each formulation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import ConfigError

FORMULATIONS = ("fixed", "l2", "l1", "linf")
DOUBLE_SUPPORTS = ("swept", "hull", "two_theta")
TIMING_EARLIER = ("shift", "double_support")  # MpcParams.timing_earlier


@dataclass(frozen=True)
class MpcParams:
    """Weights and constraints shared by every formulation (Sec. III-IV).

    Attributes:
        alpha: weight of the CoM velocity (tracking) term [1].
        beta: weight of the ZMP tracking term [1].
        gamma: weight of the jerk term [1].
        zmp_box_left: (x_min, x_max, y_min, y_max) ZMP box of the left foot, in the foot frame
            around the point of interest [m]; the right foot's is mirrored in y.
        ds_margin: how much tighter than the single support box the double support boxes of (11)
            are, on every side [m].
        theta_max: upper bound of the free theta of an F-F double support (III-B.1) [1].
        safety_zone: (x_min, x_max, inward_min, outward_max) of the next foot relative to its
            nominal offset O_L = (0, +-step_width) in the previous foot's frame [m], or None.
        max_swing_speed: largest change of the landing point of the foot in swing, per axis,
            divided by T [m/s]; the landing point is frozen at touch-down.
        com_velocity_ref: (2,) CoM velocity reference in the world frame [m/s] (Herdt et al. 2010).
        double_support: the ZMP region of an F-F double support (III-B.1, the window starting in
            double support on two landed feet): "swept", the box of the first foot (tightened by
            ds_margin) swept towards the second by a free theta in [0, theta_max]; "hull", the
            convex hull of the two feet's boxes (the real double support constraint, drawn in
            Fig. 6); "two_theta", the intersection of the first box moved by theta_1 and the
            second moved by theta_2 towards each other along F_{i+1} - F_i, both in [0, 1],
            without the margin.
        step_timing: the controller also chooses when the swing foot lands (``planning.timing``),
            every formulation.
        min_single_support: with step_timing, the shortest single support [s].
        max_timing_shift: with step_timing, the largest shift of a touch-down from its nominal
            time, either way [samples T].
        timing_hysteresis: with step_timing, the relative cost decrease a new touch-down time
            must bring to replace the present one [1] (``planning.timing``).
        timing_earlier: with step_timing, what a touch-down brought earlier does to the later
            phases: "shift" (they move earlier with it) or "double_support" (the double support
            after it lasts as much longer; they keep their samples).
    """

    alpha: float = 150.0
    beta: float = 2000.0
    gamma: float = 1.0
    zmp_box_left: tuple[float, float, float, float] = (-0.02, 0.04, -0.015, 0.015)
    ds_margin: float = 0.003
    theta_max: float = 0.85
    safety_zone: tuple[float, float, float, float] | None = (-0.09, 0.09, -0.02, 0.06)
    max_swing_speed: float = 0.5
    com_velocity_ref: tuple[float, float] = (0.0, 0.0)
    double_support: str = "swept"
    step_timing: bool = False
    min_single_support: float = 0.2
    max_timing_shift: int = 2
    timing_hysteresis: float = 0.5
    timing_earlier: str = "shift"

    def __post_init__(self) -> None:
        if min(self.alpha, self.beta, self.gamma) < 0 or self.gamma <= 0:
            raise ConfigError("alpha and beta must be >= 0 and gamma > 0")
        x0, x1, y0, y1 = self.zmp_box_left
        if not (x0 < x1 and y0 < y1):
            raise ConfigError(f"zmp_box_left must have min < max on both axes, got {self.zmp_box_left}")
        if not 0 <= 2 * self.ds_margin < min(x1 - x0, y1 - y0):
            raise ConfigError(f"ds_margin must be in [0, half the box), got {self.ds_margin}")
        if not 0 < self.theta_max <= 1:
            raise ConfigError(f"theta_max must be in (0, 1], got {self.theta_max}")
        if not self.max_swing_speed > 0:
            raise ConfigError(f"max_swing_speed must be > 0 m/s, got {self.max_swing_speed}")
        if self.timing_earlier not in TIMING_EARLIER:
            raise ConfigError(f"timing_earlier must be one of {TIMING_EARLIER}, got {self.timing_earlier!r}")
        if not 0 <= self.timing_hysteresis < 1:
            raise ConfigError(f"timing_hysteresis must be in [0, 1), got {self.timing_hysteresis}")
        if not self.min_single_support > 0 or self.max_timing_shift < 0:
            raise ConfigError(f"min_single_support must be > 0 s and max_timing_shift >= 0, got "
                              f"{self.min_single_support}, {self.max_timing_shift}")
        if self.double_support not in DOUBLE_SUPPORTS:
            raise ConfigError(f"double_support must be one of {DOUBLE_SUPPORTS}, got {self.double_support!r}")

    def zmp_box(self, side: str) -> np.ndarray:
        """(x_min, x_max, y_min, y_max) ZMP box of a foot, in its frame [m]."""
        x0, x1, y0, y1 = self.zmp_box_left
        return np.array([x0, x1, y0, y1] if side == "left" else [x0, x1, -y1, -y0])


def default_directions() -> np.ndarray:
    """The four directions {x, y, -x, -y} of S in (20), shape (2, 4)."""
    return np.array([[1.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, -1.0]])


@dataclass(frozen=True)
class Gains:
    """Footstep-displacement penalty of one formulation (Sec. V).

    Attributes:
        formulation: "fixed", "l2" (18), "l1" (20) or "linf" (21).
        mu: weight of the quadratic penalty on the displacement [1/m^2 in cost units].
        xi: weight of the l1 (20) or linf (21) term.
        nu: weight of w^2 in (21).
        directions: (2, s) unit directions of S: for (20) s >= 3 spanning the plane positively
            (default {x, y, -x, -y}); for (21) s >= 2 spanning it (default S = I, the paper's).
        per_direction: for (21), one w per direction of S (the term is the sum over the directions
            of the largest |dV| along each) instead of the paper's one w for the whole window.
    """

    formulation: str = "fixed"
    mu: float = 0.0
    xi: float = 0.0
    nu: float = 0.0
    directions: np.ndarray | None = None
    per_direction: bool = False

    @property
    def linf_groups(self) -> int:
        """How many w (21) has: 0 outside linf, 1 (the paper's), or one per direction of S."""
        if self.formulation != "linf":
            return 0
        return self.directions.shape[1] if self.per_direction else 1

    @property
    def S(self) -> np.ndarray:
        """(2, s) the QP's directions of dF = S dV: ``directions`` for l1 and linf, I otherwise."""
        return self.directions if self.formulation in ("l1", "linf") else np.eye(2)

    @property
    def swing_box_rows(self) -> bool:
        """Whether the swing step's box on dF = S dV needs rows (bounds on dV itself do for S = I)."""
        return self.formulation == "l1" or (self.formulation == "linf" and not np.array_equal(self.directions, np.eye(2)))

    def __post_init__(self) -> None:
        if self.formulation not in FORMULATIONS:
            raise ConfigError(f"formulation must be one of {FORMULATIONS}, got {self.formulation!r}")
        if min(self.mu, self.xi, self.nu) < 0:
            raise ConfigError("mu, xi and nu must be >= 0")
        if self.formulation == "l2" and self.mu <= 0:
            raise ConfigError("l2 needs mu > 0")
        if self.directions is None:
            S = np.eye(2) if self.formulation == "linf" else default_directions()
        else:
            S = np.ascontiguousarray(self.directions, dtype=float)
        if self.formulation == "linf":
            if S.ndim != 2 or S.shape[0] != 2 or S.shape[1] < 2:
                raise ConfigError(f"linf needs at least two directions (2, s >= 2), got shape {S.shape}")
            if not np.allclose(np.linalg.norm(S, axis=0), 1.0, atol=1e-9):
                raise ConfigError("linf directions must be unit vectors")
            if np.linalg.matrix_rank(S, tol=1e-9) < 2:
                raise ConfigError("linf directions must span the plane")
        if self.formulation == "l1":
            if S.ndim != 2 or S.shape[0] != 2 or S.shape[1] < 3:
                raise ConfigError(f"l1 needs at least three directions (2, s >= 3), got shape {S.shape}")
            if not np.allclose(np.linalg.norm(S, axis=0), 1.0, atol=1e-9):
                raise ConfigError("l1 directions must be unit vectors")
            if not _positively_spanning(S):
                raise ConfigError("l1 directions must span the plane positively")
        object.__setattr__(self, "directions", S)

    @classmethod
    def paper(cls, formulation: str) -> "Gains":
        """The gains of Fig. 3-5 of the paper."""
        return {
            "fixed": cls("fixed"),
            "l2": cls("l2", mu=2e6),
            "l1": cls("l1", mu=1000.0, xi=4000.0),
            "linf": cls("linf", mu=1000.0, xi=4000.0, nu=0.001),
        }[formulation]


def _positively_spanning(S: np.ndarray) -> bool:
    """True when the columns of S (2, s) positively span the plane (no half-plane holds them all)."""
    angles = np.sort(np.arctan2(S[1], S[0]))
    gaps = np.diff(np.concatenate([angles, angles[:1] + 2 * np.pi]))
    return bool(gaps.max() < np.pi - 1e-9)
