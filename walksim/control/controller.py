"""The walking controller of the robot: from a ``Measurement`` to a ``Command`` at the control rate.

Each tick: touch-downs (scheduled, or early when a swing sole takes weight), re-localised
supports and, at the re-plan rate, the MPC from the measured CoM; then the swing feet and the
whole-body IK give the joint targets and velocities. Inputs are measurements only (the robot's
joint and base state, the soles' forces and poses); the push schedule never reaches it. The
footsteps are kept by the pattern generator's ``Footholds`` (plan frame, one conversion to the
world); everything else here is in the world frame.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .._aot import compiled
from ..errors import ConfigError
from ..planning.footsteps import DS, SS
from ..planning.lipm import propagate
from ..planning.pattern_generator import Plan, PatternGenerator
from ..planning.timing import TimingBounds
from ..plants.base import Command, Measurement, PlanSummary
from ..plants.robot import SOLE_FRAMES, Robot
from ..scenario import Scenario
from .command import JointCommand
from .estimate import MeasuredKinematics
from .ik import IkTargets, IkWeights, WholeBodyIK
from .load import ContactLoads, weight_shares
from .reach import LateralReach, lateral_reach
from .sole_speed import swing_sole_speed
from .swing import step_profiles, swing_values
from .tick_kernels import replan_states

_call_propagate = compiled(propagate)
_call_replan_states = compiled(replan_states)
_EMPTY = np.zeros(0)


@dataclass
class ControlOutput:
    """Joint position targets (nu,) [rad] in actuator order, their velocities, and what produced them."""

    joint_targets: np.ndarray
    joint_velocities: np.ndarray  # (nu,) [rad/s]: IK joint motion over the last re-plan interval
    com_target_in_world: np.ndarray  # (3,) [m]
    zmp_target_in_world: np.ndarray  # (2,) [m] the plan's ZMP now
    feet_targets_in_world: dict[str, np.ndarray]  # side -> (4,) x, y, z, yaw
    ik_residual: float  # [m]
    ik_us: float  # [us] the IK's solve (with what the same compiled call also gives: the joint command, the loads' torques and, in the fused tick, the CoM and ZMP targets)
    joint_torques: np.ndarray | None = None  # (nu,) [N m] that carry the planned contact force (sim.load_feedforward)


CONTACT_SHARE = 0.05  # of the weight: a sole meeting the floor (recorded, not acted on; the controller's touch-down is sim.touchdown_force)


class WalkingController:
    """Receding-horizon MPC re-planned every T from the measured CoM, with swing feet and IK.

    Args:
        robot: the model (its Pinocchio part, for estimation and IK).
        scenario: gait, MPC parameters and the ``sim`` options.
        formulation: "fixed", "l2", "l1" or "linf".
        measurement: the first measurement (standing, feet flat): the feet land there.
        period: the control period [s] (a whole number of the plant's steps, dividing lipm.T).
    """

    def __init__(self, robot: Robot, scenario: Scenario, formulation: str, measurement: Measurement, period: float):
        self.robot = robot
        self.scenario = scenario
        self.lipm = scenario.lipm
        self.period = period
        model = robot.pin_model
        self.data = model.createData()
        self.sole_frame_ids = {side: model.getFrameId(f) for side, f in SOLE_FRAMES.items()}
        nu = len(robot.joint_names)
        q0, _ = robot.pinocchio_state(measurement.base_position_in_world, measurement.base_quaternion_in_world,
                                      np.zeros(3), np.zeros(3), measurement.joint_positions, np.zeros(nu))
        pin.framesForwardKinematics(model, self.data, q0)
        feet = {side: self.data.oMf[model.getFrameId(f)].translation.copy() for side, f in SOLE_FRAMES.items()}
        origin = (feet["left"][:2] + feet["right"][:2]) / 2
        mpc = scenario.mpc
        self.pg = PatternGenerator(self.lipm, mpc, scenario.gains[formulation], scenario.gait,
                                   origin_in_world=origin, xi_bound=scenario.sim.xi_bound)
        try:
            sole_speed, no_sole_speed = swing_sole_speed(robot, q0), None
        except ConfigError as exc:  # a model without hip servos' speed limits: auto has nothing to stay under
            sole_speed, no_sole_speed = float("inf"), exc
        #: (n_steps,) each step's swing profile, "min_jerk" or "cubic" (``control.swing``)
        self.swing_profiles = (step_profiles(self.pg.reference, self.pg.timeline, self.lipm.T, sole_speed)
                               if scenario.sim.swing_profile == "auto"
                               else (scenario.sim.swing_profile,) * len(self.pg.steps))
        if mpc.step_timing:
            if no_sole_speed is not None:  # step timing needs the bound
                raise no_sole_speed
            self.pg.timing = TimingBounds.of(mpc, sole_speed, self.swing_profiles)
        self.footholds = self.pg.footholds
        self.com_height = float(pin.centerOfMass(model, self.data, q0)[2])
        self.ik = WholeBodyIK(model, list(SOLE_FRAMES.values()), "torso", q0, IkWeights(lm_damping=scenario.sim.ik_lm_damping),
                              max_iterations=scenario.sim.ik_max_iterations, halvings=scenario.sim.ik_line_search)
        self.q_ik = q0
        # the IK's kinematics and its tree (its first frames are the soles: not read from the model again)
        soles = None if self.ik.tree is None else self.ik.tree.first_frames(len(SOLE_FRAMES))
        self.measured = MeasuredKinematics(robot, self.sole_frame_ids, self.ik.kinematics, soles)
        sim = scenario.sim
        self.sim = sim
        self.loads = (ContactLoads(model, self.sole_frame_ids, robot.pin_v_index, self.ik.kinematics, soles)
                      if sim.load_feedforward else None)
        # the IK, the joint targets, their velocities and the loads' torques in one compiled call (flat soles)
        self.command = JointCommand(self.ik, self.loads, robot.pin_q_index) if self.ik.kinematics == "compiled" else None
        self.control_period = 1.0 / sim.control_rate
        self.ticks_per_sample = int(round(self.lipm.T / period))
        self.replan_ticks = int(round(sim.control_rate / sim.replan_rate))  # whole: checked by the loader
        window = self.replan_ticks  # control periods per re-plan
        self.q_history = deque([q0[robot.pin_q_index].copy()] * window, maxlen=window)  # (nu,) IK joint targets [rad], oldest first
        self.footstep_feedback = 1.0 if sim.footstep_feedback else 0.0
        self.touchdown_force = sim.touchdown_force * robot.mass * 9.81
        replans_per_sample = int(round(self.lipm.T * sim.replan_rate))  # whole: checked by the loader
        self.reach: LateralReach | None = (lateral_reach(robot.name, model, q0, self.com_height)
                                           if sim.swing_reach and self.pg.gains.formulation != "fixed" else None)
        self.pg.prepare([self.lipm.T * (1 - j / replans_per_sample) for j in range(replans_per_sample)])
        self.plan: Plan | None = None
        self.plan_state: np.ndarray | None = None  # (3, 2) state the plan started from
        self.plan_time = 0.0
        self.plan_first_period = self.lipm.T
        self.frozen_target: dict[int, np.ndarray] = {}
        self.feet_commanded: dict[str, np.ndarray] = {}  # side -> (4,) last target sent to the IK
        self.blend_from: dict[int, tuple[float, np.ndarray]] = {}  # step -> (touch-down time [s], (4,) target then)
        self._tick = 0
        self._sample_of: tuple[float, int] = (math.nan, 0)  # _sample's last (t [s], sample)
        self._swing_of: tuple = (None, None, -1, None)  # swing_step_at's last (k, timeline, landed steps, swing)
        self.q_measured: np.ndarray | None = None  # Pinocchio q of the last estimate (swing_correction)
        self.com_measured, self.com_velocity_measured = np.zeros(3), np.zeros(3)  # [m, m/s] in the world, of the last estimate
        # feet_targets' last swing (step, lift-off pose, target, timeline, their six floats, duration [s], descent [m])
        self._swing_path: tuple = (None, None, None, None, (), 0.0, 0.0)
        self._lateral_of: tuple = (None, None, None)  # _reach_direction's last (stance sole's pose, towards the swing, lateral (2,))
        self._correction_weight: tuple[int, float] = (-1, 1.0)  # (swing step, its gate's weight so far)
        self._soles: dict[str, np.ndarray] | None = None  # sole_poses of the last estimate, once computed
        self._sole_targets: dict[str, tuple[bytes, pin.SE3]] = {}  # side -> (its target's bytes, its SE3): _sole_target
        self._landed_targets: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # step -> (landed pose, its target): _landed_target
        self._sole_poses = np.empty((len(SOLE_FRAMES), 4))  # the soles' targets in SOLE_FRAMES' order, for JointCommand
        # whether swing_correction can move the swing sole's target (else the IK takes the soles' poses)
        self._corrects_swing = sim.swing_trunk_correction != "off" or sim.swing_leg_correction != 0.0
        #: whether ``control`` gives the tick's command in one compiled call (``JointCommand.tick``)
        self.fused_tick = self.command is not None and not self._corrects_swing and list(SOLE_FRAMES) == ["left", "right"]
        self._h_over_g = self.lipm.com_height / self.lipm.gravity
        self._awaiting_contact: dict[str, int] = {}  # side -> step whose sole's contact is not yet measured
        self.contact_force = CONTACT_SHARE * robot.mass * 9.81
        _, _, soles = self.estimate(measurement)
        for m in (0, 1):
            self.land(m, soles[self.footholds.side(m)], 0.0)

    # -- estimation -------------------------------------------------------------------------
    def measure_com(self, m: Measurement) -> tuple[np.ndarray, np.ndarray]:
        """Measured CoM position and velocity (3,) in the world [m, m/s], from the kinematics of
        the measured state."""
        com, com_velocity, _ = self.estimate(m)
        return com, com_velocity

    def estimate(self, m: Measurement) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """From the kinematics of the measured state (the one source of both): the CoM position and
        velocity (3,) in the world [m, m/s], and each sole's pose (x, y, yaw) in the world."""
        com, com_velocity = self._estimate(m)
        return com, com_velocity, self.sole_poses()

    def _estimate(self, m: Measurement) -> tuple[np.ndarray, np.ndarray]:
        """The CoM position and velocity (3,) in the world [m, m/s] of the measured state; its
        kinematics stay in ``self.measured`` for ``sole_poses`` (the soles are needed only at
        touch-downs and re-plans)."""
        q, com, com_velocity = self.measured.update(m)
        self.q_measured = q
        self._soles = None
        self.com_measured, self.com_velocity_measured = com, com_velocity
        return com, com_velocity

    def sole_poses(self) -> dict[str, np.ndarray]:
        """Each sole's pose (x, y, yaw) in the world of the state of the last estimate (computed
        once per estimate, when first asked for)."""
        if self._soles is None:
            self._soles = self.measured.sole_poses()
        return self._soles

    def _sample(self, t: float) -> int:
        """The MPC sample that time t [s] belongs to (kept for the last t: a tick asks several times)."""
        if t != self._sample_of[0]:
            self._sample_of = (t, math.floor(t / self.lipm.T + 1e-9))
        return self._sample_of[1]

    # -- footsteps --------------------------------------------------------------------------
    def land(self, step: int, sole_pose_in_world: np.ndarray, t: float, early: bool = False) -> None:
        """A step touched down at time t [s] where the sole is now (x, y, yaw in the world);
        ``early``: before the timeline's touch-down (the sole is then held there, and the MPC fixes
        the step from that sample on). The sole's IK target moves from what it was commanded at
        touch-down to the landed pose in ``sim.touchdown_blend`` seconds."""
        self._blend_to(step, t)
        self.footholds.touch_down(step, sole_pose_in_world, t, early)

    def record_contacts(self, t: float, forces_by_side: dict[str, float]) -> None:
        """``Footholds.contact_time`` of the swing step, or of a step the timeline landed while its
        sole was still in the air: the first control tick [s] from the second half of its swing on
        at which its sole carries ``CONTACT_SHARE`` of the weight [N in ``forces_by_side``]; a sole
        that swings again before it carried that gets none."""
        awaiting = self._awaiting_contact
        swing = self.swing_step(t)
        if swing is not None and swing not in self.footholds.contact_time:
            side = self.footholds.side(swing)
            if awaiting.get(side) != swing and self.footholds.swing_fraction(swing, t) >= 0.5:
                awaiting[side] = swing  # (replacing a step of that side that met no floor)
            elif side in awaiting and awaiting[side] != swing:
                del awaiting[side]  # that side swings again: its last step met no floor
        for side, step in list(awaiting.items()):
            if forces_by_side.get(side, 0.0) >= self.contact_force:
                self.footholds.contact_time[step] = t
                del awaiting[side]

    def _blend_to(self, step: int, t: float) -> None:
        """The sole of a step held at a new pose from time t [s]: its IK target blends there from
        what it was commanded."""
        side = self.footholds.side(step)
        if side in self.feet_commanded:
            self.blend_from[step] = (t, self.feet_commanded[side].copy())

    def support_steps(self, t: float) -> list[int]:
        """The landed steps that support the robot at time t by the timeline: the support step
        and, in double support or after an early touch-down, the step after it."""
        k = self._sample(t)
        _, i, _ = self.pg.timeline.phase(k)
        return [m for m in (i, i + 1) if m in self.footholds.landed_pose]

    def relocalise(self, step: int, sole_pose_in_world: np.ndarray, t: float) -> bool:
        """A landed step's sole, carrying weight, is measured at ``sole_pose_in_world`` (x, y, yaw
        in the world) at time t [s]: if it is farther than ``sim.support_relocalise`` from where
        the controller has it (it slid, or re-landed after a bounce), the MPC fixes the step there
        and the sole's IK target moves there in ``sim.touchdown_blend``. Returns whether it moved."""
        x, y, _ = sole_pose_in_world.tolist()
        if not self._slid(step, x, y):
            return False
        self._blend_to(step, t)
        self.footholds.fix(step, sole_pose_in_world)
        return True

    def _slid(self, step: int, x: float, y: float) -> bool:
        """Whether a sole measured at x, y [m] in the world is farther than ``sim.support_relocalise``
        from where landed step ``step`` is held (``relocalise``'s test)."""
        lx, ly, _ = self.footholds.landed_pose[step].tolist()
        dx, dy, r = x - lx, y - ly, self.sim.support_relocalise
        if dx * dx + dy * dy < 0.81 * r * r:  # within 0.9 r up to round-off: numpy's hypot is below r too
            return False
        # (numpy's hypot: libm's, math.hypot rounds otherwise; not <=: a NaN has slid)
        return not np.hypot(dx, dy) <= r

    def relocalise_supports(self, t: float, forces_by_side: dict[str, float],
                            sole_poses_by_side: dict[str, np.ndarray] | None = None) -> list[int]:
        """``relocalise`` every support step (``support_steps``) whose sole carries at least
        ``sim.touchdown_force`` [N, from ``forces_by_side``], at its measured pose (x, y, yaw in
        the world, from ``sole_poses_by_side``; None: the last estimate's, whose poses are computed
        only where a sole slid, ``_slid`` testing their positions). Returns the steps that moved."""
        moved = []
        positions = None
        for m in self.support_steps(t):
            side = self.footholds.steps[m].side
            if forces_by_side.get(side, 0.0) < self.touchdown_force:
                continue
            if sole_poses_by_side is None:
                if positions is None:
                    positions = self.measured.sole_positions()
                if not self._slid(m, *positions[side]):  # (relocalise's own test, before the sole's yaw)
                    continue
                pose = self.sole_poses()[side]
            else:
                pose = sole_poses_by_side[side]
            if self.relocalise(m, pose, t):
                moved.append(m)
        return moved

    def _landed_target(self, m: int, t: float) -> np.ndarray:
        """(x, y, z, yaw) IK target in the world of landed step m at time t: its landed pose on
        the floor, reached from the target at touch-down along a smoothstep."""
        pose = self.footholds.landed_pose[m]
        if m in self.blend_from and self.sim.touchdown_blend > 0.0:
            t0, start = self.blend_from[m]
            a = min(max((t - t0) / self.sim.touchdown_blend, 0.0), 1.0)
            if a < 1.0:  # (Python floats: numpy's elementwise operations, its float % included)
                x, y, yaw = pose.tolist()
                a = a * a * (3.0 - 2.0 * a)
                x0, y0, z0, yaw0 = start.tolist()
                yaw0 = yaw + (yaw0 - yaw + np.pi) % (2 * np.pi) - np.pi
                return np.array([x0 + a * (x - x0), y0 + a * (y - y0), z0 + a * (0.0 - z0), yaw0 + a * (yaw - yaw0)])
        # The pose itself: the same array while the landed pose is (Footholds replaces it, never
        # writes it in place), shared between ticks like _sole_target's SE3.
        kept = self._landed_targets.get(m)
        if kept is not None and kept[0] is pose:
            return kept[1]
        x, y, yaw = pose.tolist()
        target = np.array([x, y, 0.0, yaw])
        self._landed_targets[m] = (pose, target)
        return target

    def feet_targets(self, t: float) -> dict[str, np.ndarray]:
        """Target (x, y, z, yaw) in the world of each sole at time t."""
        k = self._sample(t)
        timeline = self.pg.timeline
        kind, i, _ = timeline.phase(k)
        targets = {}
        support = [i, i + 1] if kind == DS else [i]
        for m in support:
            if m in self.footholds.landed_pose:
                targets[self.footholds.steps[m].side] = self._landed_target(m, t)
            else:
                x, y, yaw = self.footholds.pose_in_world(m).tolist()
                targets[self.footholds.steps[m].side] = np.array([x, y, 0.0, yaw])
        if kind == SS and (i + 1) in self.footholds.landed_pose:  # touched down early: held where it landed
            targets[self.footholds.steps[i + 1].side] = self._landed_target(i + 1, t)
        elif kind == SS:
            swing = i + 1
            start = self.footholds.pose_in_world(i - 1)
            s = self.footholds.swing_fraction(swing, t)
            if s >= self.sim.landing_freeze:
                target = self.frozen_target.get(swing)
                if target is None:
                    target = self.frozen_target[swing] = self.footholds.pose_in_world(swing)
            else:
                target = self.footholds.pose_in_world(swing)
            path, timeline = self._swing_path, self.footholds.timeline
            if path[0] != swing or path[1] is not start or path[2] is not target or path[3] is not timeline:
                # (kept while the swing's poses and timeline are: each is replaced, never written in place)
                lift, land = timeline.swing_samples(swing)
                duration = (land - lift) * self.lipm.T
                path = self._swing_path = (swing, start, target, timeline, (*start.tolist(), *target.tolist()), duration,
                                           self.sim.landing_speed * duration)
            ends, duration, descent = path[4], path[5], path[6]
            s_height = None
            if self.sim.landing_delay > 0.0:  # the height reaches the floor landing_delay after the schedule
                s_height = s * duration / (duration + self.sim.landing_delay)
            # (swing_target's values from the lift-off and target poses as Python floats)
            targets[self.footholds.steps[swing].side] = np.array(swing_values(
                *ends, s, self.sim.swing_height, descent, s_height, self.swing_profiles[swing]))
        return targets

    def early_touchdown(self, t: float, forces_by_side: dict[str, float]) -> int | None:
        """The swing step, if its sole carries more than ``sim.touchdown_force`` of the weight in
        the second half of its swing (it touched down before the timeline says), else None."""
        swing = self.swing_step(t)
        if swing is None:
            return None
        if self.footholds.swing_fraction(swing, t) < 0.5 or forces_by_side.get(self.footholds.steps[swing].side, 0.0) < self.touchdown_force:
            return None
        return swing

    def swing_step(self, t: float) -> int | None:
        """The step in swing at time t (single support, not landed yet), else None."""
        return self.swing_step_at(self._sample(t))

    def swing_step_at(self, k: int) -> int | None:
        """The step in swing at sample k (single support, not landed yet), else None (kept for the
        last sample, timeline and number of landed steps: a tick asks three times, and only a
        re-timing or a landing, which only adds steps, changes the answer)."""
        timeline, landed = self.pg.timeline, self.footholds.landed_pose
        kept = self._swing_of
        if kept[0] == k and kept[1] is timeline and kept[2] == len(landed):
            return kept[3]
        kind, i, _ = timeline.phase(k)
        swing = i + 1
        if kind != SS or swing >= len(self.footholds.steps) or swing in landed:
            swing = None
        self._swing_of = (k, timeline, len(landed), swing)
        return swing

    def swing_correction(self, swing: int, target: pin.SE3, planned: np.ndarray) -> pin.SE3:
        """The swing sole's IK target (in the world) moved against what the measured robot does to it.

        The stance leg gives under load, so the trunk is pitched, rolled and lower against the IK's
        own floating base: with the joints at the IK's targets the swing sole would land mm off its
        target and early (docs/gait_envelope.md). With ``sim.swing_trunk_correction`` the target
        moves by the sole with the IK's q minus the sole with the joints at the IK's targets on a
        floating base moved by the measured trunk error: all of it (``full``), or its part in the
        heading's sagittal plane (``sagittal``: the pitch, and the displacement forwards and up),
        which leaves a sideways push's roll to the sole. ``sim.swing_leg_correction`` times the
        swing leg's own height error (the sole with the joints at their targets minus as measured)
        is added to its height. Both compensate the robot's give while it tracks its plan, so both
        fade out (``swing_correction_weight``) once the measured capture point leaves the plan's
        ``planned`` (3, 2) in the plan frame, as a push makes it. Measured on this tick's estimate.
        """
        sim = self.sim
        if self.q_measured is None or (sim.swing_trunk_correction == "off" and sim.swing_leg_correction == 0.0):
            return target
        weight = self.swing_correction_weight(swing, planned)
        if weight == 0.0:
            return target
        self.sole_poses()  # (kept before the kinematics below overwrite the estimate's placements)
        model, data = self.robot.pin_model, self.data
        frame = self.sole_frame_ids[self.footholds.side(swing)]
        q_ik, q_measured = self.q_ik, self.q_measured
        q_at_targets = q_measured.copy()
        q_at_targets[self.robot.pin_q_index] = q_ik[self.robot.pin_q_index]
        if sim.swing_trunk_correction == "sagittal":
            R_ik = pin.Quaternion(q_ik[3:7]).toRotationMatrix()
            pitch = pin.log3(R_ik.T @ pin.Quaternion(q_measured[3:7]).toRotationMatrix())[1]  # about the base's y
            yaw = np.arctan2(R_ik[1, 0], R_ik[0, 0])
            forward = np.array([np.cos(yaw), np.sin(yaw), 0.0])
            error = q_measured[:3] - q_ik[:3]
            q_at_targets[:3] = q_ik[:3] + forward * (forward @ error)
            q_at_targets[2] += error[2]
            q_at_targets[3:7] = pin.Quaternion(R_ik @ pin.exp3(np.array([0.0, pitch, 0.0]))).coeffs()
        pin.framesForwardKinematics(model, data, q_at_targets)
        sole_at_targets = data.oMf[frame].copy()
        translation, rotation = target.translation.copy(), target.rotation
        if sim.swing_trunk_correction != "off":
            pin.framesForwardKinematics(model, data, q_ik)
            sole_ik = data.oMf[frame]
            translation += weight * (sole_ik.translation - sole_at_targets.translation)
            delta = sole_ik.rotation @ sole_at_targets.rotation.T
            rotation = (delta if weight == 1.0 else pin.exp3(weight * pin.log3(delta))) @ rotation
        if sim.swing_leg_correction:
            pin.framesForwardKinematics(model, data, q_measured)
            translation[2] += weight * sim.swing_leg_correction * (sole_at_targets.translation[2] - data.oMf[frame].translation[2])
        return pin.SE3(rotation, translation)

    def swing_correction_weight(self, swing: int, planned: np.ndarray) -> float:
        """The swing corrections' weight in [0, 1]: 1 while the measured capture point is within
        ``sim.swing_correction_gate`` [m] of the plan's (``planned`` (3, 2) in the plan frame), 0
        beyond twice that, linear between; the least so far of this swing step's, so that the
        correction once faded stays off until the next swing."""
        gate = self.sim.swing_correction_gate
        weight = min(max(2.0 - self.capture_point_error(planned) / gate, 0.0), 1.0)
        step, before = self._correction_weight
        if step == swing:
            weight = min(weight, before)
        self._correction_weight = (swing, weight)
        return weight

    def capture_point_error(self, planned: np.ndarray) -> float:
        """Distance [m] of the last estimate's capture point from that of ``planned`` (3, 2), a
        CoM state in the plan frame."""
        omega = self.lipm.omega
        measured = self.footholds.from_world(self.com_measured[:2]) + self.com_velocity_measured[:2] / omega
        return float(np.hypot(*(measured - planned[0] - planned[1] / omega)))

    # -- the control tick -------------------------------------------------------------------
    def predicted_state(self, t: float) -> np.ndarray | None:
        """CoM state (3, 2) in the plan frame that the current plan predicts at time t."""
        if self.plan is None:
            return None
        return _call_propagate(self.plan_state, self.plan.jerks, self.plan_first_period, self.lipm.T, t - self.plan_time)

    def step(self, measurement: Measurement) -> Command:
        """One control tick at ``measurement.time``: touch-downs, re-localised supports, a re-plan
        every ``replan_ticks`` ticks, then the swing feet and the IK."""
        t = measurement.time
        tick, self._tick = self._tick, self._tick + 1
        com, com_velocity = self._estimate(measurement)
        if tick > 0 and self.sim.early_touchdown:  # the sole forces as measured at the end of the previous tick
            early = self.early_touchdown(t, measurement.sole_force)
            if early is not None:
                self.land(early, self.sole_poses()[self.footholds.side(early)], t, early=True)
                if self.sim.phase_reset:
                    self.pg.reset_phase(early, self._sample(t))
        if tick % self.ticks_per_sample == 0:
            self._scheduled_touchdowns(tick // self.ticks_per_sample, t)
        self.record_contacts(t, measurement.sole_force)
        if tick % self.replan_ticks == 0:
            if tick > 0 and self.sim.relocalise_supports:
                self.relocalise_supports(t, measurement.sole_force)
            summary = self.replan(t, com, com_velocity)
        else:
            summary = PlanSummary(plan=self.plan, footholds=self.footholds)
        if self.fused_tick:  # (control's fields as a tuple: no ControlOutput to build and read)
            targets, velocities, summary.com_in_world, summary.zmp_in_world, _, summary.ik_residual, summary.ik_us, \
                torques = self._control_fused(t, com)
            return Command(joint_targets=targets, joint_velocities=velocities, joint_torques=torques, plan=summary)
        out = self.control(t, com)
        summary.com_in_world, summary.zmp_in_world = out.com_target_in_world, out.zmp_target_in_world
        summary.ik_us, summary.ik_residual = out.ik_us, out.ik_residual
        return Command(joint_targets=out.joint_targets, joint_velocities=out.joint_velocities,
                       joint_torques=out.joint_torques, plan=summary)

    def _scheduled_touchdowns(self, k: int, t: float) -> None:
        """At sample k (time t [s]): the steps that the timeline lands now and that have not
        landed early land where their soles are measured."""
        for m in self.pg.timeline.landings_at.get(k, ()):  # the present timeline: step timing replaces it
            if m not in self.footholds.landed_pose:  # (an early touch-down already landed it)
                self.land(m, self.sole_poses()[self.footholds.side(m)], t)

    def replan(self, t: float, com: np.ndarray, com_velocity: np.ndarray) -> PlanSummary:
        """Re-plan at time t from the measured CoM (between two samples: a shortened first period).

        Each state is the plan's prediction corrected by the measured error of CoM position and
        velocity with a weight per T (1: the measurement itself); the acceleration is the plan's
        own (not measured). With variable feet (l2, l1, linf) two QPs are solved: the
        formulation's, from the measured state (``sim.footstep_feedback``), moves the steps; the
        fixed-feet QP at those steps, from the state of weight ``sim.state_feedback``, gives the
        CoM plan. With ``fixed``, only the second. (README, design: why two states.) A failed
        CoM plan keeps the previous one.
        """
        T = self.lipm.T
        k = self._sample(t)
        first_period = (k + 1) * T - t
        if self.plan is None:  # the measured state, at rest
            (cx, cy, _), (vx, vy, _), (ox, oy) = com.tolist(), com_velocity.tolist(), self.footholds.origin_in_world.tolist()
            measured = np.array([[cx - ox, cy - oy], [vx, vy]])  # (from_world on Python floats)
            interval, direction = T, None
            steps_state = np.vstack([measured, np.zeros((1, 2))])  # (zero acceleration: either weight gives it)
            state = steps_state.copy()
        else:  # the prediction and its two blends with the measurement (com, com_velocity: C-contiguous) in one call
            interval = t - self.plan_time
            direction = self._reach_direction(k)
            stance, lateral = (_EMPTY, _EMPTY) if direction is None else direction
            predicted, steps_state, state = np.empty((3, 2)), np.empty((3, 2)), np.empty((3, 2))
            offset = _call_replan_states(
                com, com_velocity, self.footholds.origin_in_world, self.plan_state, self.plan.jerks,
                self.plan_first_period, T, interval, self._blend_weight(self.footstep_feedback, interval),
                self._blend_weight(self.sim.state_feedback, interval), stance, lateral, self.sim.com_feedback, predicted,
                steps_state, state)
        us, failures, bound, bound_us = 0.0, 0, None, 0.0
        reach = None if direction is None else self.reach(offset)
        if self.pg.timing is not None:  # the touch-down, from the formulation's QP at the footstep QP's state
            start = time.perf_counter()
            choice = self.pg.choose_timing(k, t, steps_state.copy(), first_period, interval, reach)
            us += (time.perf_counter() - start) * 1e6
            failures += 0 if choice is None else choice.failures
        if self.pg.gains.formulation != "fixed":
            steps = self.pg.plan(k, steps_state, first_period, interval, swing_reach=reach)
            us += steps.build_us + steps.solve_us
            failures += not steps.found  # the steps stay where the last plan put them
            bound, bound_us = steps.xi_bound, steps.xi_bound_us
        plan = self.pg.plan(k, state, first_period, interval, feet_fixed=True)
        if plan.found:
            self.plan, self.plan_state, self.plan_time, self.plan_first_period = plan, state, t, first_period
        else:
            failures += 1
        return PlanSummary(replanned=True, found=plan.found, status=plan.solution.status,
                           mpc_us=us + plan.build_us + plan.solve_us, failures=failures, plan=self.plan,
                           footholds=self.footholds, xi_bound=bound, xi_bound_us=bound_us)

    def _reach_direction(self, k: int) -> tuple[np.ndarray, np.ndarray] | None:
        """For the swing reach (``control.reach``: how far sideways from the stance sole the swing leg
        can land, at the offset from the stance ankle of the IK's CoM target, which ``replan_states``
        computes): the stance sole's pose (3,) x, y [m], yaw [rad] in the world and its lateral
        direction (2,) towards the swing side at sample k; None outside a single support, once the
        swing sole has landed, or without ``sim.swing_reach``."""
        if self.reach is None:
            return None
        swing = self.swing_step_at(k)
        if swing is None:
            return None
        stance = self.footholds.pose_in_world(swing - 1)
        towards_swing = 1.0 if self.footholds.side(swing) == "left" else -1.0
        kept = self._lateral_of  # (kept while the stance sole's pose is: a landed one is replaced, never written in place)
        if kept[0] is not stance or kept[1] != towards_swing:
            yaw = stance.tolist()[2]  # (numpy's sin and cos, on a Python float)
            kept = self._lateral_of = (stance, towards_swing,
                                       np.array([towards_swing * -np.sin(yaw), towards_swing * np.cos(yaw)]))
        return stance, kept[2]

    def _blend_weight(self, weight_per_T: float, interval: float) -> float:
        """The weight 1 - (1 - w)^(interval / T) of the measurement in a re-plan's state after
        interval [s], for a weight w per T (``sim.state_feedback``, ``sim.footstep_feedback``)."""
        return 1.0 - (1.0 - weight_per_T) ** (interval / self.lipm.T)

    def _sole_target(self, side: str, target: np.ndarray) -> pin.SE3:
        """The SE3 in the world of a sole's (x, y, z, yaw) target (4,): the last one of that side
        while its target is the same to the last bit (a support sole's stays for many ticks; the
        SE3 is therefore shared between ticks, and not to be changed in place)."""
        key = target.tobytes()
        kept = self._sole_targets.get(side)
        if kept is not None and kept[0] == key:
            return kept[1]
        pose = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, target[3]), target[:3])
        self._sole_targets[side] = (key, pose)
        return pose

    def control(self, t: float, com_measured: np.ndarray | None = None) -> ControlOutput:
        """Joint targets at time t (after ``replan`` at the sample that t belongs to).

        ``com_measured`` (3,) [m], if given, adds a proportional correction of the CoM tracking
        error to the IK's CoM target (the position-controlled joints lag behind the plan).
        """
        if self.fused_tick:
            return ControlOutput(*self._control_fused(t, com_measured))
        planned = self.predicted_state(t)  # plan frame
        # Python floats, elementwise the same operations as numpy's on the (2,) rows
        (px, py), _, (ax, ay) = planned.tolist()
        ox, oy = self.footholds.origin_in_world.tolist()
        cx, cy = px + ox, py + oy
        com = np.array([cx, cy, self.com_height])
        h_over_g = self.lipm.com_height / self.lipm.gravity
        zmp = np.array([px - h_over_g * ax + ox, py - h_over_g * ay + oy])  # c - (h / g) c_ddot
        if com_measured is not None:
            mx, my = com_measured[:2].tolist()
            feedback = self.sim.com_feedback
            com_ik = np.array([cx + feedback * (cx - mx), cy + feedback * (cy - my), self.com_height])
        else:
            com_ik = com.copy()
        feet = self.feet_targets(t)
        swing_step = self.swing_step(t)
        swing = None if swing_step is None else self.footholds.side(swing_step)
        if self._corrects_swing:  # the swing sole's target as an SE3, moved by swing_correction
            soles = {side: self._sole_target(side, f) for side, f in feet.items()}
            if swing is not None:
                corrected = self.swing_correction(swing_step, soles[swing], planned)
                if corrected is not soles[swing]:  # (else feet[swing] already holds its translation)
                    soles[swing] = corrected
                    feet[swing] = np.array([*corrected.translation, feet[swing][3]])  # a touch-down blends from here
        self.feet_commanded = feet
        yaw = sum(float(f[3]) for f in feet.values()) / len(feet)
        # Joint velocity over the last re-plan interval (a whole number of control periods): each
        # re-plan moves the CoM target a little, and a window of one interval holds exactly one such
        # move, so the velocity does not alternate between ticks at the re-planning rate.
        span = len(self.q_history) * self.control_period
        shares = None
        if self.loads is not None:
            stance = None if swing is None else ("right" if swing == "left" else "left")
            shares = weight_shares(zmp, feet, stance)
        start = time.perf_counter()
        if self.command is not None and not self._corrects_swing:  # flat soles: one compiled call
            sole_poses = self._sole_poses  # (filled: np.array of the rows costs twice as much)
            for row, side in enumerate(SOLE_FRAMES):
                sole_poses[row] = feet[side]
            result, targets, velocities, torques = self.command.solve(
                self.q_ik, com_ik, sole_poses, yaw, self.q_history[0], span, zmp, planned[2], shares)
            ik_us = (time.perf_counter() - start) * 1e6  # (the IK's solve, and the command and torques it gives)
        else:
            soles = soles if self._corrects_swing else {side: self._sole_target(side, f) for side, f in feet.items()}
            targets = IkTargets(com_ik, {SOLE_FRAMES[side]: pose for side, pose in soles.items()},
                                pin.rpy.rpyToMatrix(0.0, 0.0, yaw))
            result = self.ik.solve(self.q_ik, targets)
            ik_us = (time.perf_counter() - start) * 1e6
            targets = result.q[self.robot.pin_q_index]
            velocities = (targets - self.q_history[0]) / span
            torques = None if self.loads is None else self.loads.torques(result.q, zmp, planned[2], shares)
        self.q_history.append(targets)
        self.q_ik = result.q
        return ControlOutput(targets, velocities, com, zmp, feet, result.residual, ik_us, torques)

    def _control_fused(self, t: float, com_measured: np.ndarray | None) -> tuple:
        """``control`` of flat soles (no swing correction) with the compiled joint command: the same
        numbers, the plan's CoM and ZMP, the torso's yaw and the loads' shares computed in the
        command's call (``JointCommand.tick``); ``ControlOutput``'s fields, in its order."""
        feet = self.feet_targets(t)
        swing_step = self.swing_step(t)
        stance = -1 if swing_step is None else (1 if self.footholds.side(swing_step) == "left" else 0)  # (its row)
        self.feet_commanded = feet
        span = len(self.q_history) * self.control_period
        start = time.perf_counter()
        (com_error, position_error, _, _, _, _), q, com, zmp, targets, velocities, torques = self.command.tick(
            self.plan_state, self.plan.jerks, self.plan_first_period, self.lipm.T, t - self.plan_time,
            self.footholds.origin_in_world, self.com_height, self._h_over_g, com_measured, self.sim.com_feedback,
            feet["left"], feet["right"], stance, self.q_ik, self.q_history[0], span)
        ik_us = (time.perf_counter() - start) * 1e6  # (the IK's solve, with the targets, command and torques around it)
        self.q_history.append(targets)
        self.q_ik = q
        return targets, velocities, com, zmp, feet, max(com_error, position_error), ik_us, torques
