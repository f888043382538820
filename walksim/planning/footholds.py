"""The one owner of a run's footsteps: reference, planned, landed and touch-down poses and times.

Positions are kept in the plan frame, the world translated by ``origin_in_world`` (the midpoint
of the feet at the start; zero on the ideal plant); ``to_world`` and ``from_world`` are the one
conversion. The pattern generator reads ``planned`` and ``touchdown`` as the QP's data and moves
the variable steps; the controller records touch-downs and re-localisations; ``records`` gives
the footsteps of the result.
"""

from __future__ import annotations

import numpy as np

from ..result import FootstepRecord
from .footsteps import Footstep, Timeline
from .timing import swing_fraction


class Footholds:
    """Every step of the contact sequence (step 0 and 1 stand at the start).

    Attributes:
        steps: the reference footsteps (plan frame).
        timeline: the scheduled support phases (sample of each touch-down and lift-off).
        T: the sampling period [s].
        origin_in_world: (2,) the plan frame's origin in the world [m].
        planned: (n_steps, 2) where the plan has each step now, in the plan frame [m]; replaced,
            never written in place, so that a plan can keep the array it was solved with.
        planned_at_touchdown: step -> (2,) where the plan had it when it landed (plan frame).
        touchdown: (n_steps,) sample of each landing (earlier than the timeline's after an early
            touch-down); replaced, never written in place.
        landed_pose: step -> (x, y, yaw) in the world where its sole is held, as last measured
            while it supported the robot.
        touchdown_pose: step -> (x, y, yaw) in the world, measured at touch-down.
        touchdown_time: step -> time [s] of an early touch-down.
        contact_time: step -> the first control tick [s], from the second half of its swing on, at
            which its sole was measured meeting the floor (the controller's ``record_contacts``;
            later than the timeline's touch-down for a sole still in the air then).
        measured: whether steps land where a plant measures them (the robot) rather than where
            they are planned (the ideal plant).
        swing_anchor: step -> (t0 [s], s0): the time and swing fraction of the latest re-timing of
            its touch-down (``mpc.step_timing``; see ``timing.swing_fraction``).
        scheduled_at_touchdown: step -> the timeline's touch-down sample that a landed step landed
            against, where a re-timing at or after its landing moved it (``sim.phase_reset``).
    """

    def __init__(self, steps: list[Footstep], reference: np.ndarray, timeline: Timeline, T: float,
                 origin_in_world: np.ndarray | None = None):
        self.steps = steps
        self.timeline = timeline
        self.T = T
        self.origin_in_world = np.zeros(2) if origin_in_world is None else np.asarray(origin_in_world, dtype=float)
        self.reference = reference
        self.planned = reference.copy()
        self.planned_at_touchdown: dict[int, np.ndarray] = {}
        self.touchdown = timeline.touchdown.copy()
        self.landed_pose: dict[int, np.ndarray] = {}
        self.touchdown_pose: dict[int, np.ndarray] = {}
        self.touchdown_time: dict[int, float] = {}
        self.contact_time: dict[int, float] = {}
        self.measured = False
        self.swing_anchor: dict[int, tuple[float, float]] = {}
        self.scheduled_at_touchdown: dict[int, int] = {}
        # pose_in_world's last planned step (step, planned, origin_in_world, pose), not to be written in place
        self._pose_of: tuple = (None, None, None, None)
        # swing_fraction's last (step, t [s], timeline, anchor, fraction): a re-timing replaces both
        self._fraction_of: tuple = (None, None, None, None, 0.0)

    def side(self, step: int) -> str:
        """"left" or "right"."""
        return self.steps[step].side

    def steps_to_land(self, k: int, N: int) -> range:
        """The steps of the horizon at sample k (``Timeline.horizon_steps``) that land after k
        (``touchdown``: a step that touched down early has landed). The horizon's steps are
        consecutive and their touch-downs never decrease, so these are its last ones."""
        steps = self.timeline.horizon_steps(k, N)
        first, end = steps[0], steps[-1] + 1
        return range(first + int(np.count_nonzero(self.touchdown[first:end] <= k)), end)

    def pose_in_world(self, step: int) -> np.ndarray:
        """(x, y, yaw) in the world of a step: where it landed, or where the plan has it (an array
        shared with later calls: not to be written in place)."""
        if step in self.landed_pose:
            return self.landed_pose[step]
        planned, origin = self.planned, self.origin_in_world
        kept = self._pose_of  # (the swing step's, asked every tick: kept while planned is, which is replaced, never written)
        if kept[0] == step and kept[1] is planned and kept[2] is origin:
            return kept[3]
        (x, y), (ox, oy) = planned[step].tolist(), origin.tolist()  # (numpy's sums, on Python floats)
        pose = np.array([x + ox, y + oy, self.steps[step].yaw])
        self._pose_of = (step, planned, origin, pose)
        return pose

    def to_world(self, xy: np.ndarray) -> np.ndarray:
        """Plan-frame positions (..., 2) into the world [m]."""
        return xy + self.origin_in_world

    def from_world(self, xy: np.ndarray) -> np.ndarray:
        """World positions (..., 2) into the plan frame [m]."""
        return xy - self.origin_in_world

    def move(self, steps: np.ndarray, positions: np.ndarray) -> None:
        """The plan puts these steps (k,) (distinct indices) at ``positions`` (k, 2) in the plan frame [m]."""
        if len(steps):
            self.planned = self.planned.copy()
            self.planned[steps] = positions

    def unwrapped(self, step: int, pose_in_world: np.ndarray) -> np.ndarray:
        """A measured pose (x, y, yaw in the world) with its yaw, measured in (-pi, pi], moved by
        a whole number of turns to within pi of the step's reference yaw (which keeps growing as
        the robot turns): past half a turn the torso's yaw target, the mean of the feet's yaws,
        would otherwise flip by pi."""
        pose = np.array(pose_in_world, dtype=float)
        reference_yaw = self.steps[step].yaw
        if abs(pose[2] - reference_yaw) > np.pi:  # (else untouched, to the last bit)
            pose[2] = reference_yaw + (pose[2] - reference_yaw + np.pi) % (2 * np.pi) - np.pi
        return pose

    def fix(self, step: int, pose_in_world: np.ndarray, sample: int | None = None) -> None:
        """A landed step's sole is held at this pose (x, y, yaw in the world; the yaw is unwrapped
        next to the step's reference yaw, ``unwrapped``): the MPC fixes the step there (from
        ``sample`` on, if given: an early touch-down)."""
        self.landed_pose[step] = self.unwrapped(step, pose_in_world)
        self.planned_at_touchdown.setdefault(step, self.planned[step].copy())
        self.planned = self.planned.copy()
        self.planned[step] = self.from_world(pose_in_world[:2])
        if sample is not None:
            self.touchdown = self.touchdown.copy()
            self.touchdown[step] = min(self.touchdown[step], sample)

    def touch_down(self, step: int, pose_in_world: np.ndarray, t: float, early: bool = False) -> None:
        """A step touched down at time t [s], its sole measured at ``pose_in_world`` (x, y, yaw);
        ``early``: before the timeline's touch-down (the MPC fixes it from that sample on)."""
        self.measured = True
        self.touchdown_pose[step] = self.unwrapped(step, pose_in_world)
        sample = None
        if early:
            self.touchdown_time[step] = t
            sample = int(np.floor(t / self.T + 1e-9))
        self.fix(step, pose_in_world, sample)

    def swing_fraction(self, step: int, t: float) -> float:
        """Fraction (not clipped) at time t [s] of the swing that lands step ``step``, by the
        timeline (from the lift-off of step - 2 to the touch-down of ``step``) and any re-timing."""
        timeline, anchor = self.timeline, self.swing_anchor.get(step)
        kept = self._fraction_of  # (the controller asks up to three times a tick)
        if kept[0] == step and kept[1] == t and kept[2] is timeline and kept[3] is anchor:
            return kept[4]
        lift, land = timeline.swing_samples(step)
        s = swing_fraction(t, lift * self.T, land * self.T, anchor)
        self._fraction_of = (step, t, timeline, anchor, s)
        return s

    def retime(self, timeline: Timeline, step: int, shift: int, t: float, s_now: float,
               keep_later: bool = False) -> None:
        """The touch-down of step ``step`` (in swing, not landed) and of every later step moves by
        ``shift`` samples (``keep_later``: of that step alone, ``Timeline.retimed``): ``timeline``
        is the retimed one; the swing goes on from fraction ``s_now`` at time t [s]."""
        self.shift_later(timeline, step - 1, shift, step + 1 if keep_later else None)
        self.swing_anchor[step] = (t, s_now)

    def shift_later(self, timeline: Timeline, step: int, shift: int, until: int | None = None) -> None:
        """The steps after ``step`` (up to ``until``, excluded; None: all) land ``shift`` samples
        later (earlier if negative): ``timeline`` is the retimed one (``retime``,
        ``PatternGenerator.reset_phase``). A landed step keeps, as its scheduled touch-down in the
        records, the one it had when it landed."""
        if step in self.touchdown_pose and timeline.touchdown[step] != self.timeline.touchdown[step]:
            self.scheduled_at_touchdown.setdefault(step, int(self.timeline.touchdown[step]))
        self.timeline = timeline
        self.touchdown = self.touchdown.copy()
        self.touchdown[step + 1:until] += shift

    def deviation(self) -> float:
        """Largest planar distance [m] of a planned step from its reference now."""
        return float(np.linalg.norm(self.planned - self.reference, axis=1).max())

    def records(self, landed_upto: int) -> list[FootstepRecord]:
        """Records of the steps (index >= 2) whose scheduled touch-down is at or before sample
        ``landed_upto`` (and, on the robot, that were measured), in the world."""
        origin = self.origin_in_world
        records = []
        for m, step in enumerate(self.steps):
            scheduled_sample = self.scheduled_at_touchdown.get(m, self.timeline.touchdown[m])
            if m < 2 or scheduled_sample > landed_upto or (self.measured and m not in self.touchdown_pose):
                continue
            ref = [*map(float, step.position_in_world + origin), float(step.yaw)]
            planned = [*map(float, self.planned_at_touchdown.get(m, self.planned[m]) + origin), float(step.yaw)]
            act = [float(v) for v in self.touchdown_pose[m][:3]] if self.measured else planned
            scheduled = float(scheduled_sample * self.T)
            touched = self.touchdown_time.get(m, scheduled)
            slid = 0.0
            if self.measured and m in self.landed_pose:
                slid = float(np.hypot(*(self.landed_pose[m][:2] - np.asarray(act[:2]))))
            records.append(FootstepRecord(m, step.side, ref, planned, act, touched, scheduled, slid,
                                          self.contact_time.get(m)))
        return records
