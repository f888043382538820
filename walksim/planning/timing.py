"""Step timing (``mpc.step_timing``): the controller also chooses when the swing foot lands.

At a re-plan in single support, while the swing sole is in the air, the formulation's own QP
(fixed, l2, l1 or linf, unchanged) is solved for the present timeline and for each shift of the
swing step's touch-down by whole samples T, earlier and later (``Timeline.retimed``: the rest of
the single support shortened or lengthened; the later steps move with it, or, for an earlier
touch-down with ``TimingBounds.earlier_keeps_later``, ``mpc.timing_earlier = "double_support"``,
the double support after it lasts as much longer and the later steps keep their times, as they do
after a sole that lands early by itself with ``sim.phase_reset`` off; a later touch-down chosen after
that on the same single support moves the later steps and leaves the longer double support). A
shift is a candidate
only within bounds the legs can execute (``TimingBounds``):

- the single support lasts at least ``min_single_support``;
- the touch-down is at the end of the current sample or later;
- the single support is at most ``max_shift`` samples longer or shorter than the nominal one;
- the swing sole, carried on along its step's profile (``TimingBounds.swing_profiles``,
  ``peak_slope``) from where it is to the landing point the plan has now (``swing_fraction``),
  peaks at no more than ``sole_speed``.

The plan kept is the one of lowest cost (14) plus the formulation's footstep penalty, with its
constant terms (``plan_cost``) so that plans over different timelines compare: the objective the
paper's MPC already minimises over the ZMP and the feet, extended to one more variable, the
touch-down time, over a finite set. It replaces the present timing only if it costs less than
(1 - ``hysteresis``) times as much, because unpushed the cost already prefers a later
touch-down: on push_lateral (robot, fixed and l1, no push) the best other timing, two samples
later at the first re-plan of a single support, costs 29 % less at every step and 37 % less once
(the last step before the closing one); on paper.toml (ideal plant) 0.2 % less. Where a push
needs a re-timing the present timing's plan costs about 5e5 times the best candidate's (paper.toml,
`fixed`, 0.4 N s at 0.25 of the first right single support: 6.9e7 against 82; push_lateral,
`fixed`, 3.2 N s: 6.7e7 against 125). The default 0.5 keeps the nominal timing unpushed on both
(tests/test_step_timing.py), by a factor of only 1.26 in cost on push_lateral (0.63 against
0.5), measured on these two scenarios alone. The closing step's touch-down is never moved: its
window ends in the final double support, where the cost halves by landing later (push_lateral,
l1, unpushed: 12.4 against 6.0). A failed candidate QP is recorded in the choice (and counted in
the re-plan's failures), never taken.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import inf

import numpy as np

from .footsteps import SS
from .mpc.qp import QP, build_qp


@dataclass(frozen=True)
class TimingBounds:
    """What the legs can execute when the touch-down moves.

    Attributes:
        min_single_support: shortest single support [s].
        max_shift: largest change of a single support from its nominal length, either way [samples].
        hysteresis: the timing changes only for a plan that costs less than (1 - hysteresis) times
            the present timing's [1] (see the module docstring).
        sole_speed: largest speed of the swing sole [m/s] (inf: ideal feet, the LIPM plant).
        swing_profiles: each step's swing profile (``min_jerk`` or ``cubic``, ``control.swing``;
            ``min_jerk`` beyond them), whose peak slope turns a re-timed swing into its sole's
            peak speed.
        earlier_keeps_later: an earlier touch-down lengthens the double support after it and
            leaves the later phases where they are (``Timeline.retimed``'s ``keep_later``).
    """

    min_single_support: float
    max_shift: int
    hysteresis: float
    sole_speed: float = inf
    swing_profiles: tuple[str, ...] = ()
    earlier_keeps_later: bool = False

    @classmethod
    def of(cls, mpc, sole_speed: float = inf, swing_profiles: tuple[str, ...] = ()) -> "TimingBounds":
        """The bounds of ``MpcParams`` ``mpc``'s step timing keys, with the swing sole's speed
        bound [m/s] (inf: ideal feet) and the steps' swing profiles."""
        return cls(mpc.min_single_support, mpc.max_timing_shift, mpc.timing_hysteresis, sole_speed, swing_profiles,
                   mpc.timing_earlier == "double_support")

    def keeps_later(self, shift: int) -> bool:
        """Whether a re-timing by ``shift`` samples leaves the later phases where they are."""
        return self.earlier_keeps_later and shift < 0


@dataclass(frozen=True)
class Candidate:
    """One touch-down time tried at a re-plan.

    Attributes:
        shift: samples later (negative: earlier) than the present timeline's touch-down.
        touchdown_sample: the candidate's touch-down sample.
        sole_speed: the swing sole's peak speed over the rest of its swing [m/s].
        feasible: within the bounds (the present timing, shift 0, is always tried).
        found: whether its QP was solved (False if not tried).
        cost: its plan's cost (``plan_cost``), inf if not solved.
    """

    shift: int
    touchdown_sample: int
    sole_speed: float
    feasible: bool
    found: bool = False
    cost: float = inf


@dataclass
class TimingChoice:
    """The outcome of one timing decision at sample k.

    Attributes:
        k: sample of the re-plan; step: the step in swing.
        shift: the shift taken (0: the timing stays).
        candidates: every shift considered, in increasing order.
    """

    k: int
    step: int
    shift: int
    candidates: list[Candidate] = field(default_factory=list)

    @property
    def failures(self) -> int:
        """Candidate QPs that were tried and not solved."""
        return sum(c.feasible and not c.found for c in self.candidates)


def swing_fraction(t: float, t_lift: float, t_land: float, anchor: tuple[float, float] | None = None) -> float:
    """Swing fraction s at time t [s] of a swing from ``t_lift`` to ``t_land`` [s] (not clipped).

    Linear in time from lift-off; after a re-timing of the touch-down the swing goes on from where
    it was: ``anchor`` (t0 [s], s0) is the time of the latest re-timing and the fraction then, and
    s runs linearly from s0 at t0 to 1 at ``t_land``, so that the sole's target (``control.swing``)
    stays continuous and lands at the chosen time.
    """
    if anchor is None:
        return (t - t_lift) / (t_land - t_lift)
    t0, s0 = anchor
    return s0 + (1.0 - s0) * (t - t0) / (t_land - t0)


def peak_slope(profile: str, s0: float) -> float:
    """max over s in [s0, 1] of the slope of the swing profile ``profile`` (``control.swing``'s
    ``min_jerk``, 30 s^2 (1 - s)^2, or ``cubic``, 6 s (1 - s); both peak at s = 1/2 and fall after
    it): the swing sole's peak speed over the rest of a swing is this times its horizontal
    distance from lift-off to landing times ds/dt."""
    s = min(max(s0, 0.5), 1.0)
    if profile == "min_jerk":
        return 30.0 * s * s * (1.0 - s) ** 2
    if profile == "cubic":
        return 6.0 * s * (1.0 - s)
    raise ValueError(f"swing profile must be min_jerk or cubic, got {profile!r}")


def plan_cost(qp: QP, x: np.ndarray, zmp_ref: np.ndarray, objective, state: np.ndarray) -> float:
    """The cost (14) plus the footstep penalty of the plan x of ``qp`` from the CoM state (3, 2):
    the QP's objective 1/2 x^T H x + g^T x is that cost scaled by ``qp.cost_scale`` less its
    constant terms, beta / 2 |Z_ref|^2 (``zmp_ref`` (N, 2) [m], the window's) and the terms of the
    state alone, which are added back, so that plans over different timelines compare and the
    cost is >= 0. [cost units]"""
    lipm, p = objective.lipm, objective.params
    Pinv = lipm.P_zu_inv
    velocity_from_state = lipm.P_vs - lipm.P_vu @ Pinv @ lipm.P_zs  # (N, 3): velocity at Z = 0
    constant = 0.5 * p.beta * np.sum(zmp_ref ** 2)
    constant += 0.5 * p.gamma * np.sum((Pinv @ lipm.P_zs @ state) ** 2)
    constant += 0.5 * p.alpha * np.sum((velocity_from_state @ state - objective.velocity_ref) ** 2)
    return float((0.5 * x @ qp.H @ x + qp.g @ x) / qp.cost_scale + constant)


def choose_timing(pg, k: int, t: float, state: np.ndarray, first_period: float | None,
                  swing_interval: float | None, swing_reach: float | None, bounds: TimingBounds) -> TimingChoice | None:
    """Choose the swing step's touch-down at the re-plan of time t [s] (sample k) from the CoM
    state (3, 2) of the formulation's QP, and apply it to ``pg`` (``PatternGenerator.retime``).

    None outside a single support or once the swing sole has landed. ``first_period``,
    ``swing_interval`` and ``swing_reach`` are those of ``PatternGenerator.plan``.
    """
    timeline, footholds, T = pg.timeline, pg.footholds, pg.lipm.T
    kind, support, _ = timeline.phase(k)
    swing = support + 1
    if kind != SS or k >= timeline.duration_samples or swing >= len(pg.steps) - 1 or swing in footholds.landed_pose:
        return None
    ss_length = int(np.count_nonzero((timeline.kind == SS) & (timeline.step == support)))
    touchdown = int(timeline.touchdown[swing])
    from_nominal = ss_length - pg.gait.ss_samples  # the nominal single support (the later steps keep it)
    s_now = min(max(footholds.swing_fraction(swing, t), 0.0), 1.0)
    start = footholds.pose_in_world(support - 1)[:2]
    distance = float(np.hypot(*(footholds.to_world(footholds.planned[swing]) - start)))
    profile = bounds.swing_profiles[swing] if swing < len(bounds.swing_profiles) else "min_jerk"
    objective = pg.objective_for(first_period)
    candidates = []
    for shift in range(-bounds.max_shift - from_nominal, bounds.max_shift - from_nominal + 1):
        landing = touchdown + shift
        left = landing * T - t
        speed = distance * peak_slope(profile, s_now) * (1.0 - s_now) / left if left > 0 else inf
        feasible = shift == 0 or ((ss_length + shift) * T >= bounds.min_single_support - 1e-9
                                  and landing >= k + 1 and speed <= bounds.sole_speed)
        if not feasible:
            candidates.append(Candidate(shift, landing, speed, False))
            continue
        keep = bounds.keeps_later(shift)
        candidate_timeline = timeline if shift == 0 else timeline.retimed(support, shift, keep)
        candidate_touchdown = pg.touchdown.copy()
        candidate_touchdown[swing:swing + 1 if keep else None] += shift
        window = pg.window_at(k, swing_interval, False, pg.planned, candidate_touchdown, swing_reach, candidate_timeline)
        qp = build_qp(window, objective, state, pg.gains)
        solution = pg.solver.solve(qp, None)
        cost = plan_cost(qp, solution.x, window.zmp_ref, objective, state) if solution.found else inf
        candidates.append(Candidate(shift, landing, speed, True, solution.found, cost))
    present = next(c for c in candidates if c.shift == 0)
    best = min((c for c in candidates if c.found), key=lambda c: (c.cost, abs(c.shift)), default=None)
    shift = 0
    if best is not None and (not present.found or best.cost < (1.0 - bounds.hysteresis) * present.cost):
        shift = best.shift
    if shift:
        pg.retime(support, shift, t, s_now, bounds.keeps_later(shift))
    return TimingChoice(k, swing, shift, candidates)
