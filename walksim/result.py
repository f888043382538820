"""The result of one run, as printed and as written to JSON."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any

import numpy as np


@dataclass
class FootstepRecord:
    """One landed step: reference, where the controller put it at touch-down, where it landed.

    Attributes:
        index: position in the contact sequence.
        side: "left" or "right".
        reference: [x, y, yaw] of the reference plan [m, m, rad].
        planned: [x, y, yaw] planned at touch-down.
        actual: [x, y, yaw] measured after touch-down, or None.
        touchdown_time: when it touched down [s]: when its sole took ``sim.touchdown_force`` of
            the weight if that came before the timeline's touch-down, else the timeline's.
        scheduled_time: the timeline's touch-down [s] (with ``mpc.step_timing``, the chosen one; with
            ``sim.phase_reset``, the one the step landed against, before the reset moved it).
        slid: planar distance [m] from ``actual`` to where the sole was last measured while it
            supported the robot (``sim.support_relocalise``; 0 on the ideal plant).
        contact_time: the first control tick [s] from the second half of its swing on at which
            its sole carried 5 % of the weight (``control.controller.CONTACT_SHARE``): when it met
            the floor, early or late (``touchdown_time`` is never later than the schedule); None
            on the ideal plant, or for a sole that met none before its next swing or the run's end.
    """

    index: int
    side: str
    reference: list[float]
    planned: list[float]
    actual: list[float] | None
    touchdown_time: float = 0.0
    scheduled_time: float = 0.0
    slid: float = 0.0
    contact_time: float | None = None


def foot_deviations(records: list[FootstepRecord]) -> tuple[float, float]:
    """(max, final) planar distance between planned and reference over the landed steps [m]."""
    devs = [float(np.hypot(r.planned[0] - r.reference[0], r.planned[1] - r.reference[1])) for r in records]
    return (max(devs), devs[-1]) if devs else (0.0, 0.0)


@dataclass
class TimingStats:
    """Solve counts and times [us]. The first solve of a run loads the compiled kernels (tens of
    ms once per process): it is ``first_us``, and the median and p99 are over the others."""

    solves: int = 0
    failures: int = 0
    solve_us_median: float = 0.0
    solve_us_p99: float = 0.0
    first_us: float = 0.0

    @classmethod
    def from_samples(cls, times_us: list[float], failures: int) -> "TimingStats":
        if not times_us:
            return cls(0, failures)
        t = np.asarray(times_us)
        rest = t[1:] if len(t) > 1 else t
        return cls(len(t), failures, float(np.median(rest)), float(np.percentile(rest, 99)), float(t[0]))


@dataclass
class XiBoundStats:
    """The bound of Sec. V-E on xi over a run (``Plan.xi_bound``), in cost units.

    Attributes:
        xi: the formulation's xi.
        max: largest finite bound over the re-plans (None if none was finite).
        replans: re-plans at which it was computed.
        below: re-plans at which xi was below the bound (the steps then move), infinite bounds
            (no xi keeps the steps in place) included.
        infinite: re-plans at which dF = 0 was infeasible (the swing foot too far from its
            reference to return, or a safety zone).
        failed: re-plans at which the fixed-feet QP was not solved (no bound).
        compute_us_median: time to compute it per re-plan [us] (not in ``RunResult.mpc``).
    """

    xi: float
    max: float | None
    replans: int
    below: int
    infinite: int
    failed: int
    compute_us_median: float

    @classmethod
    def from_samples(cls, xi: float, bounds: list[float], times_us: list[float]) -> "XiBoundStats":
        import numpy as np

        b = np.asarray(bounds, dtype=float)
        finite = b[np.isfinite(b)]
        known = b[~np.isnan(b)]
        return cls(float(xi), float(finite.max()) if len(finite) else None, len(b), int(np.sum(known > xi)),
                   int(np.sum(np.isinf(b))), int(np.sum(np.isnan(b))),
                   float(np.median(times_us[1:] if len(times_us) > 1 else times_us)) if times_us else 0.0)


@dataclass
class RunResult:
    """Everything a run reports; see README "Result format"."""

    scenario: str
    formulation: str
    plant: str
    fell: bool
    fall_time: float | None
    fall_reason: str | None
    sim_time: float
    footsteps: list[FootstepRecord]
    max_foot_deviation: float
    final_foot_deviation: float
    mpc: TimingStats
    wall_time: float
    distance: float = 0.0
    zmp_margin_min: float | None = None
    ik: dict[str, Any] = field(default_factory=dict)
    realtime_factor: float | None = None
    pushes: list[dict[str, Any]] = field(default_factory=list)
    expected: str | None = None
    timing: dict[str, float] = field(default_factory=dict)  # wall seconds: physics, control, mpc, ik, setup; loop_realtime_factor
    xi_bound: dict[str, Any] = field(default_factory=dict)  # l1, linf on the LIPM plant: see XiBoundStats
    airborne_time: float | None = None  # [s] control periods after which neither sole touched the floor (a hop); None without soles

    @property
    def outcome(self) -> str:
        """"fall" or "no_fall"."""
        return "fall" if self.fell else "no_fall"

    @property
    def matches_expectation(self) -> bool:
        """True when there is no expectation or the outcome meets it."""
        return self.expected is None or self.expected == self.outcome

    def to_dict(self) -> dict[str, Any]:
        """The result as JSON's types (``dataclasses.asdict`` and ``json_safe`` in one pass, about
        five times faster: a recording writes it at every run's end), with its ``outcome``."""
        d = json_safe(self)
        d["outcome"] = self.outcome
        return d

    def write_json(self, path: str, option: str = "--json") -> None:
        """Write atomically (``walksim.outputs``): a temporary file in the same directory replaces
        a regular file or nothing; anything else is a one-line ``ScenarioError``."""
        from .outputs import write_text

        write_text(path, json.dumps(self.to_dict(), indent=2), option)

    def summary(self) -> str:
        """The one-screen summary that ``walksim run`` prints."""
        if self.fell:
            head = f"FELL at t = {self.fall_time:.2f} s: {self.fall_reason}"
        else:
            head = f"WALKED {self.sim_time:.2f} s without a fall"
        verdict = ""
        if self.expected is not None:
            verdict = f"  (expected {self.expected}: {'OK' if self.matches_expectation else 'MISMATCH'})"
        lines = [
            f"{self.scenario} | formulation {self.formulation} | plant {self.plant}",
            head + verdict,
            f"distance walked {self.distance:.3f} m; foot deviation from reference: max {self.max_foot_deviation * 1e3:.2f} mm, final {self.final_foot_deviation * 1e3:.2f} mm",
        ]
        if self.zmp_margin_min is not None:
            lines.append(f"minimum ZMP margin inside the support polygon: {round(self.zmp_margin_min * 1e3, 1) + 0.0:.1f} mm")
        if self.airborne_time:
            lines.append(f"airborne {self.airborne_time:.2f} s: neither sole on the floor (a hop, not a walk)")
        lines.append(
            f"MPC: {self.mpc.solves} re-plans, {self.mpc.failures} QP failures, per re-plan median {self.mpc.solve_us_median:.0f} us, p99 {self.mpc.solve_us_p99:.0f} us"
        )
        if self.xi_bound:
            b = self.xi_bound
            top = "none finite" if b["max"] is None else f"max {b['max']:.4g}"
            lines.append(f"xi bound (Sec. V-E): {top}; xi = {b['xi']:g} below it at {b['below']} of {b['replans']} re-plans "
                         f"({b['infinite']} infinite), {b['compute_us_median']:.0f} us per re-plan")
        if self.ik:
            lines.append(f"IK: median {self.ik.get('solve_us_median', 0):.0f} us, max residual {self.ik.get('residual_max', 0) * 1e3:.2f} mm")
        rtf = f", real-time factor {self.realtime_factor:.1f}" if self.realtime_factor else ""
        loop_rtf = self.timing.get("loop_realtime_factor")
        if loop_rtf is not None:
            # The first tick loads the model and the compiled kernels; the loop after it is what a
            # longer run pays per simulated second.
            setup = self.timing["setup_s"]
            rtf += f" ({loop_rtf:.0f} for the loop after {setup:.2f} s of loading the model and kernels)"
        lines.append(f"wall time {self.wall_time:.2f} s{rtf}")
        lines.append("footsteps (x, y in mm)     reference         planned           actual")
        shown = _shown_steps(self.footsteps)
        previous = -1
        for i in shown:
            if i > previous + 1:
                lines.append(f"  ... {i - previous - 1} step(s) as planned")
            s = self.footsteps[i]
            act = "-" if s.actual is None else f"({s.actual[0] * 1e3:7.1f}, {s.actual[1] * 1e3:7.1f})"
            lines.append(
                f"  #{s.index:<3d} {s.side:<5s}          ({s.reference[0] * 1e3:7.1f}, {s.reference[1] * 1e3:7.1f})  "
                f"({s.planned[0] * 1e3:7.1f}, {s.planned[1] * 1e3:7.1f})  {act}{_early(s)}{_slid(s)}"
            )
            previous = i
        if len(shown) < len(self.footsteps):
            hidden = len(self.footsteps) - len(shown)
            lines.append(f"  ({len(self.footsteps)} steps; {hidden} not shown here are in the JSON: --json OUT)")
        return "\n".join(lines)


SUMMARY_ALL_STEPS = 16  # up to this many footsteps the summary shows them all
SUMMARY_ENDS = 3  # else the first and last this many ...
SUMMARY_NOTABLE = 8  # ... and at most this many between them that a push moved or that landed early
MOVED = 1e-3  # [m] a step whose planned position is this far from its reference was moved


def _shown_steps(steps: list[FootstepRecord]) -> list[int]:
    """Indices (into ``steps``) of the rows of the summary's table, so that it keeps to one
    screen: all of them up to SUMMARY_ALL_STEPS, else the first and last SUMMARY_ENDS and the
    first SUMMARY_NOTABLE between them that were moved off their reference, landed early or slid."""
    n = len(steps)
    if n <= SUMMARY_ALL_STEPS:
        return list(range(n))
    ends = set(range(SUMMARY_ENDS)) | set(range(n - SUMMARY_ENDS, n))
    notable = [i for i in range(SUMMARY_ENDS, n - SUMMARY_ENDS)
               if _early(steps[i]) or _slid(steps[i])
               or np.hypot(steps[i].planned[0] - steps[i].reference[0], steps[i].planned[1] - steps[i].reference[1]) > MOVED]
    return sorted(ends | set(notable[:SUMMARY_NOTABLE]))


def _early(step: FootstepRecord) -> str:
    """'  0.08 s early' for a step that touched down more than a control tick early, '  met the
    floor 0.05 s late' for a sole that met it more than a tick after its schedule, else ''."""
    ahead = step.scheduled_time - step.touchdown_time
    if ahead > 0.015:
        return f"  {ahead:.2f} s early"
    if step.contact_time is not None and step.contact_time - step.scheduled_time > 0.015:
        return f"  met the floor {step.contact_time - step.scheduled_time:.2f} s late"
    return ""


def _slid(step: FootstepRecord) -> str:
    """', then moved 12 mm' for a sole that moved after touch-down while supporting, else ''."""
    return f", then moved {step.slid * 1e3:.0f} mm" if step.slid > 0.0 else ""


def json_safe(obj: Any) -> Any:
    """``obj`` in JSON's types: dataclasses as dicts of their fields (``dataclasses.asdict``'s), lists,
    tuples and dicts rebuilt, other values as they are, and NaN and infinity, which JSON lacks,
    as None."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, list):
        return [json_safe(v) for v in obj]
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, tuple):
        return [json_safe(v) for v in obj]  # (as JSON writes it)
    if is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: json_safe(getattr(obj, f.name)) for f in fields(obj)}
    return obj
