"""Reference footstep plan and support phases (sampled every T).

Steps are numbered in the order they are in contact: step 0 and step 1 are the two feet standing
at the start (step 1 is the first support foot), step i + 1 lands at the end of the single support
on step i. The timeline gives, for every sample j (time j T), the support: single support on
step i, or double support from step i to step i + 1 with a predefined theta (eq. (10)).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from math import cos, sin

import numpy as np

from ..errors import ConfigError

SS, DS = 0, 1


def rotation(yaw: float) -> np.ndarray:
    """Planar rotation matrix of a yaw [rad], shape (2, 2)."""
    c, s = cos(yaw), sin(yaw)
    return np.array([[c, -s], [s, c]])


@dataclass(frozen=True)
class Footstep:
    """One footstep of the reference plan.

    Attributes:
        index: position in the contact sequence (0 and 1 stand at the start).
        side: "left" or "right".
        position_in_world: (2,) point of interest (ankle projection) [m].
        yaw: orientation in the world [rad].
    """

    index: int
    side: str
    position_in_world: np.ndarray
    yaw: float


@dataclass(frozen=True)
class Gait:
    """Reference gait: alternating steps and their timing.

    Attributes:
        step_length: forward advance per step, in the walking frame [m].
        step_lateral: sideways advance per step, in the walking frame [m] (+ = left).
        step_width: lateral distance between the two feet [m].
        yaw_per_step: change of heading per step [rad] (turning).
        n_steps: number of walking steps; one closing step brings the feet side by side.
        ss_samples: samples of single support per step.
        ds_samples: samples of double support per step.
        initial_ds_samples: samples of double support before the first step.
        first_swing: side of the first swinging foot ("left" or "right").
    """

    step_length: float = 0.04
    step_lateral: float = 0.0
    step_width: float = 0.10
    yaw_per_step: float = 0.0
    n_steps: int = 8
    ss_samples: int = 4
    ds_samples: int = 2
    initial_ds_samples: int = 4
    first_swing: str = "left"

    def __post_init__(self) -> None:
        if self.ss_samples < 1 or self.ds_samples < 1 or self.initial_ds_samples < 1:
            raise ConfigError("ss_samples, ds_samples and initial_ds_samples must be >= 1")
        if self.first_swing not in ("left", "right"):
            raise ConfigError(f"first_swing must be 'left' or 'right', got {self.first_swing!r}")
        if self.n_steps < 0:
            raise ConfigError(f"n_steps must be >= 0, got {self.n_steps}")
        if not self.step_width > 0:
            raise ConfigError(f"step_width must be > 0 m, got {self.step_width}")


def reference_footsteps(gait: Gait) -> list[Footstep]:
    """The reference plan: 2 standing feet, ``n_steps`` steps and one closing step."""
    support_side = "right" if gait.first_swing == "left" else "left"
    sides = [gait.first_swing, support_side]
    centre = np.zeros(2)
    heading = 0.0
    poses = [(centre.copy(), heading), (centre.copy(), heading)]
    for _ in range(gait.n_steps):
        centre = centre + rotation(heading) @ np.array([gait.step_length, gait.step_lateral])
        heading += gait.yaw_per_step
        poses.append((centre.copy(), heading))
    poses.append(poses[-1])  # closing step: side by side with the last one
    steps = []
    for index, (c, yaw) in enumerate(poses):
        side = sides[index % 2]
        lateral = gait.step_width / 2 if side == "left" else -gait.step_width / 2
        position = c + rotation(yaw) @ np.array([0.0, lateral])
        steps.append(Footstep(index, side, position, yaw))
    return steps


@dataclass(frozen=True)
class Timeline:
    """Support phase of every sample j (time j T) of a footstep sequence.

    Arrays, all of shape (n_samples,): ``kind`` (SS or DS), ``step`` (the support step i, or the
    first step of the double support), ``theta`` (predefined theta of eq. (10) in double support,
    0 in single support). ``touchdown[i]`` is the sample at which step i lands (0 for the feet
    standing at the start) and ``liftoff[i]`` the sample at which it leaves the floor (-1: never).
    Past the last sample the final double support goes on.
    """

    kind: np.ndarray
    step: np.ndarray
    theta: np.ndarray
    touchdown: np.ndarray
    liftoff: np.ndarray

    @classmethod
    def build(cls, gait: Gait, n_steps_total: int, tail_samples: int) -> "Timeline":
        """Timeline of ``n_steps_total`` steps, ending with ``tail_samples`` of final double support."""
        kind, step, theta = [], [], []
        touchdown = np.zeros(n_steps_total, dtype=int)
        liftoff = -np.ones(n_steps_total, dtype=int)
        n0 = gait.initial_ds_samples
        for m in range(n0):
            kind.append(DS), step.append(0), theta.append(0.5 + 0.5 * (m + 1) / (n0 + 1))
        last = n_steps_total - 1
        for i in range(1, last):
            liftoff[i - 1] = len(kind)
            kind += [SS] * gait.ss_samples
            step += [i] * gait.ss_samples
            theta += [0.0] * gait.ss_samples
            touchdown[i + 1] = len(kind)
            final = i + 1 == last
            for m in range(gait.ds_samples if not final else tail_samples):
                kind.append(DS), step.append(i)
                th = (m + 1) / (gait.ds_samples + 1)
                theta.append(min(th, 0.5) if final else th)
        return cls(np.array(kind), np.array(step), np.array(theta), touchdown, liftoff)

    def phase(self, j: int) -> tuple[int, int, float]:
        """(kind, step, theta) of sample j; past the end, the final double support."""
        j = min(j, len(self.kind) - 1)
        return int(self.kind[j]), int(self.step[j]), float(self.theta[j])

    def horizon_steps(self, k: int, N: int) -> list[int]:
        """The steps in contact at some sample of k..k+N (the support polygons a horizon offers)."""
        steps = set()
        for j in range(k, k + N + 1):
            kind, i, _ = self.phase(j)
            steps.add(i)
            if kind == DS:
                steps.add(i + 1)
        return sorted(steps)

    @cached_property
    def duration_samples(self) -> int:
        """Number of samples in the timeline."""
        return len(self.kind)
