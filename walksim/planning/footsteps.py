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
        step_lateral: how much the leading foot opens beyond ``step_width`` on a sideways step
            [m] (+ = left); the trailing foot closes back: the centre line moves this much every
            two steps.
        step_width: lateral distance between the two feet standing side by side [m].
        yaw_per_step: angle the turning-side foot opens between the feet [rad] (+ = left); the
            other foot closes it: the heading turns this much every two steps.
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
    """The reference plan: 2 standing feet, ``n_steps`` steps and one closing step.

    Each step is placed from the support foot as a walk engine places it: in the frame halfway
    between the support foot's yaw and the new one, ``step_length`` ahead and the feet's distance
    to the side. Sideways, the foot on the side of ``step_lateral`` (the leading foot) opens to
    ``step_width + |step_lateral|`` and the other (trailing) foot closes back to ``step_width``,
    never narrower; turning, the foot on the side of ``yaw_per_step`` opens the angle between the
    feet by ``yaw_per_step`` and the other closes it to parallel, so the feet never cross. The
    centre line thus moves ``step_lateral`` and turns ``yaw_per_step`` every two steps. The
    closing step brings the swing foot parallel to the support foot, ``step_width`` beside it.
    """
    support_side = "right" if gait.first_swing == "left" else "left"
    sides = [gait.first_swing, support_side]
    half = np.array([0.0, gait.step_width / 2])
    steps = [
        Footstep(0, sides[0], (half if sides[0] == "left" else -half).copy(), 0.0),
        Footstep(1, sides[1], (half if sides[1] == "left" else -half).copy(), 0.0),
    ]
    for index in range(2, gait.n_steps + 3):
        support = steps[-1]
        side = sides[index % 2]
        sign = 1.0 if side == "left" else -1.0
        closing = index == gait.n_steps + 2
        forward = 0.0 if closing else gait.step_length
        opens_sideways = not closing and sign * gait.step_lateral > 0
        opens_turn = not closing and sign * gait.yaw_per_step > 0
        width = gait.step_width + (abs(gait.step_lateral) if opens_sideways else 0.0)
        yaw = support.yaw + (gait.yaw_per_step if opens_turn else 0.0)
        offset = rotation((support.yaw + yaw) / 2) @ np.array([forward, sign * width])
        steps.append(Footstep(index, side, support.position_in_world + offset, yaw))
    return steps


def gait_from_command(vx: float, vy: float, yaw_rate: float, step_period: float) -> dict[str, float]:
    """The step keys of a walk command given as velocities in the walking frame.

    Args:
        vx: forward velocity [m/s]; vy: sideways velocity [m/s] (+ = left); yaw_rate: [rad/s].
        step_period: single plus double support of one step [s].

    Returns ``step_length`` (one step advances the centre line by it), ``step_lateral`` and
    ``yaw_per_step`` (the centre line moves and turns by them every two steps, see
    ``reference_footsteps``), in [m, m, rad].
    """
    return {"step_length": vx * step_period, "step_lateral": 2 * vy * step_period,
            "yaw_per_step": 2 * yaw_rate * step_period}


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

    def swing_samples(self, step: int) -> tuple[int, int]:
        """(lift-off, touch-down) samples of the swing that lands ``step`` (>= 2): from the lift-off
        of the same sole's previous step, step - 2, to the touch-down of ``step``, as Python ints
        (numpy's int64 times a float costs microseconds, and the controller asks every tick)."""
        return int(self.liftoff[step - 2]), int(self.touchdown[step])

    def phase(self, j: int) -> tuple[int, int, float]:
        """(kind, step, theta) of sample j; past the end, the final double support."""
        phases = self._phases
        return phases[min(j, len(phases) - 1)]

    @cached_property
    def _phases(self) -> list[tuple[int, int, float]]:
        """``phase`` of every sample, as Python numbers (the controller asks several times a tick)."""
        return [(int(k), int(i), float(th)) for k, i, th in zip(self.kind, self.step, self.theta)]

    @cached_property
    def landings_at(self) -> dict[int, list[int]]:
        """sample -> the walking steps (index >= 2) that land at it, in step order."""
        out: dict[int, list[int]] = {}
        for m in range(2, len(self.touchdown)):
            out.setdefault(int(self.touchdown[m]), []).append(m)
        return out

    def horizon_steps(self, k: int, N: int) -> list[int]:
        """The steps in contact at some sample of k..k+N (the support polygons a horizon offers).

        From one sample to the next the support step grows by at most one (a single support on i,
        then i and i + 1 in double support, then i + 1), so they are the steps from sample k's
        support to sample k + N's (and the step after it in a double support)."""
        _, first, _ = self.phase(k)
        kind, last, _ = self.phase(k + N)
        return list(range(first, last + (2 if kind == DS else 1)))

    def retimed(self, support: int, shift: int, keep_later: bool = False) -> "Timeline":
        """The timeline with the single support on step ``support`` lasting ``shift`` samples more
        (fewer if negative): step ``support + 1`` lands ``shift`` samples later and every later
        phase moves with it (the shift carries to the following steps). Samples are removed from,
        or added at, the end of that single support, so the samples before it are unchanged.
        ``keep_later`` (``shift`` < 0 only): the double support after it lasts as much longer
        instead (its theta spread over its new length), and every later phase keeps its sample. A
        later re-timing of the same single support (``keep_later`` False) leaves that double
        support as long as it is and moves the later phases.

        Raises ValueError if step ``support`` has no single support, ``-shift`` is not less than
        its length, or ``keep_later`` is asked for a later touch-down or for the final double
        support (whose theta is capped at 0.5).
        """
        where = np.flatnonzero((self.kind == SS) & (self.step == support))
        if len(where) == 0 or len(where) + shift < 1:
            raise ValueError(f"step {support} has a single support of {len(where)} samples; cannot shift it by {shift}")
        end = int(where[-1]) + 1  # the first sample after that single support
        if keep_later:
            ds_end = end
            while ds_end < len(self.kind) and self.kind[ds_end] == DS and self.step[ds_end] == support:
                ds_end += 1
            if shift >= 0 or ds_end == len(self.kind):
                raise ValueError(f"keep_later moves a touch-down earlier before a double support that is not the "
                                 f"last; got shift {shift} on step {support}")
            length = ds_end - end - shift  # the double support's samples
            kind = np.r_[self.kind[:end + shift], [DS] * length, self.kind[ds_end:]]
            step = np.r_[self.step[:end + shift], [support] * length, self.step[ds_end:]]
            theta = np.r_[self.theta[:end + shift], (np.arange(length) + 1.0) / (length + 1), self.theta[ds_end:]]
            touchdown = self.touchdown.copy()
            touchdown[support + 1] += shift
            return Timeline(kind, step, theta, touchdown, self.liftoff.copy())
        if shift < 0:
            keep = np.r_[np.arange(end + shift), np.arange(end, len(self.kind))]
            kind, step, theta = self.kind[keep], self.step[keep], self.theta[keep]
        else:
            kind = np.insert(self.kind, end, [SS] * shift)
            step = np.insert(self.step, end, [support] * shift)
            theta = np.insert(self.theta, end, [0.0] * shift)
        touchdown, liftoff = self.touchdown.copy(), self.liftoff.copy()
        touchdown[support + 1:] += shift
        later = np.arange(len(liftoff)) >= support
        liftoff[later & (liftoff >= 0)] += shift
        return Timeline(kind, step, theta, touchdown, liftoff)

    @cached_property
    def duration_samples(self) -> int:
        """Number of samples in the timeline."""
        return len(self.kind)
