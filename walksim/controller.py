"""The walking controller at the control rate: MPC -> swing-foot trajectories -> IK -> joint targets.

Inputs are measurements only (the robot's joint and base state, the soles' contacts); the push
schedule never reaches it. Frames: the pattern generator plans in the plan frame, the world
translated by the midpoint of the feet at the start; everything else is in the world frame.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .footsteps import DS, SS
from .ik import IkTargets, WholeBodyIK
from .lipm import propagate
from .pattern_generator import Plan, PatternGenerator
from .reach import LateralReach, lateral_reach
from .robot import Robot
from .scenario import Scenario
from .swing import swing_pose

SOLE_FRAMES = {"left": "l_sole", "right": "r_sole"}
MAX_CONSECUTIVE_FAILURES = 3


@dataclass
class ControlOutput:
    """Joint position targets (nu,) [rad] in actuator order, the actuator commands, and what
    produced them."""

    joint_targets: np.ndarray
    joint_velocities: np.ndarray  # (nu,) [rad/s]: IK joint motion over the last re-plan interval
    actuator_targets: np.ndarray  # (nu,) [rad]: joint targets plus the lead that cancels the joint damping
    com_target_in_world: np.ndarray  # (3,) [m]
    feet_targets_in_world: dict[str, np.ndarray]  # side -> (4,) x, y, z, yaw
    ik_residual: float  # [m]
    ik_us: float


class WalkingController:
    """Receding-horizon MPC re-planned every T from the measured CoM, with swing feet and IK.

    Args:
        robot: the model (Pinocchio part used for estimation and IK).
        scenario: gait, MPC parameters and swing parameters.
        formulation: "fixed", "l2", "l1" or "linf".
        qpos0: MuJoCo qpos at the start (feet flat, standing).
    """

    def __init__(self, robot: Robot, scenario: Scenario, formulation: str, qpos0: np.ndarray):
        self.robot = robot
        self.scenario = scenario
        self.lipm = scenario.lipm
        self.pg = PatternGenerator(self.lipm, scenario.mpc, scenario.gains[formulation], scenario.gait)
        model = robot.pin_model
        self.data = model.createData()
        q0, _ = robot.mujoco_to_pinocchio(qpos0, np.zeros(robot.mj_model.nv))
        pin.framesForwardKinematics(model, self.data, q0)
        feet = {side: self.data.oMf[model.getFrameId(f)].translation.copy() for side, f in SOLE_FRAMES.items()}
        self.origin = np.r_[(feet["left"][:2] + feet["right"][:2]) / 2, 0.0]
        self.com_height = float(pin.centerOfMass(model, self.data, q0)[2])
        self.ik = WholeBodyIK(model, list(SOLE_FRAMES.values()), "torso", q0)
        self.q_ik = q0
        sim = scenario.raw["sim"]
        self.control_period = 1.0 / sim["control_rate"]
        window = int(round(sim["control_rate"] / sim["replan_rate"]))  # control periods per re-plan (whole: checked by the loader)
        self.q_history = deque([q0[robot.pin_q_index].copy()] * window, maxlen=window)  # (nu,) IK joint targets [rad], oldest first
        self.swing_height = sim["swing_height"]
        self.landing_freeze = sim["landing_freeze"]
        self.com_feedback = sim["com_feedback"]
        self.state_feedback = sim["state_feedback"]
        self.footstep_feedback = sim["footstep_feedback"]
        self.touchdown_force = sim["touchdown_force"] * robot.mass * 9.81
        self.touchdown_blend = sim["touchdown_blend"]
        self.support_relocalise = sim["support_relocalise"]
        self.reach: LateralReach | None = (lateral_reach(robot.name, model, q0, self.com_height)
                                           if sim["swing_reach"] and self.pg.gains.formulation != "fixed" else None)
        # A position servo kp (ctrl - q) on a joint with damping b lags a moving target by
        # (b / kp) qdot: the lead (b / kp) qdot_target cancels it (sim.velocity_feedforward).
        mj = robot.mj_model
        dofs = mj.jnt_dofadr[mj.actuator_trnid[:, 0]]
        self.damping_lead = sim["velocity_feedforward"] * mj.dof_damping[dofs] / mj.actuator_gainprm[:, 0]
        replans_per_sample = int(round(self.lipm.T * sim["replan_rate"]))  # whole: checked by the loader
        self.pg.prepare([self.lipm.T * (1 - j / replans_per_sample) for j in range(replans_per_sample)])
        self.plan: Plan | None = None
        self.plan_state: np.ndarray | None = None  # (3, 2) state the plan started from
        self.plan_time = 0.0
        self.plan_first_period = self.lipm.T
        self.failures = 0
        self.consecutive_failures = 0
        self.mpc_us: list[float] = []
        self.frozen_target: dict[int, np.ndarray] = {}
        self.landed_pose: dict[int, np.ndarray] = {}  # step -> (x, y, yaw) in the world, as last measured in support
        self.touchdown_pose: dict[int, np.ndarray] = {}  # step -> (x, y, yaw) in the world, measured at touch-down
        self.landed_time: dict[int, float] = {}  # step -> time of an early touch-down [s]
        self.feet_commanded: dict[str, np.ndarray] = {}  # side -> (4,) last target sent to the IK
        self.blend_from: dict[int, tuple[float, np.ndarray]] = {}  # step -> (touch-down time [s], (4,) target then)

    # -- estimation -------------------------------------------------------------------------
    def measure_com(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Measured CoM position and velocity (3,) in the world [m, m/s]."""
        q, v = self.robot.mujoco_to_pinocchio(qpos, qvel)
        pin.centerOfMass(self.robot.pin_model, self.data, q, v)
        return self.data.com[0].copy(), self.data.vcom[0].copy()

    def _sample(self, t: float) -> int:
        """The MPC sample that time t [s] belongs to."""
        return int(np.floor(t / self.lipm.T + 1e-9))

    # -- footsteps --------------------------------------------------------------------------
    def land(self, step: int, sole_pose_in_world: np.ndarray, t: float, early: bool = False) -> None:
        """A step touched down at time t [s] where the sole is now (x, y, yaw in the world);
        ``early``: before the timeline's touch-down (the sole is then held there, and the MPC fixes
        the step from that sample on). The sole's IK target moves from what it was commanded at
        touch-down to the landed pose in ``sim.touchdown_blend`` seconds."""
        self.touchdown_pose[step] = sole_pose_in_world.copy()
        k = None
        if early:
            self.landed_time[step] = t
            k = self._sample(t)
        self._hold(step, sole_pose_in_world, t, k)

    def _hold(self, step: int, sole_pose_in_world: np.ndarray, t: float, k: int | None = None) -> None:
        """Hold a landed step's sole at this pose (x, y, yaw in the world) from time t [s]: the MPC
        fixes the step there (from sample k on, if given), the IK target blends to it."""
        self.landed_pose[step] = sole_pose_in_world.copy()
        side = self.pg.steps[step].side
        if side in self.feet_commanded:
            self.blend_from[step] = (t, self.feet_commanded[side].copy())
        self.pg.land(step, sole_pose_in_world[:2] - self.origin[:2], k)

    def support_steps(self, t: float) -> list[int]:
        """The landed steps that support the robot at time t by the timeline: the support step
        and, in double support or after an early touch-down, the step after it."""
        k = self._sample(t)
        _, i, _ = self.pg.timeline.phase(k)
        return [m for m in (i, i + 1) if m in self.landed_pose]

    def relocalise(self, step: int, sole_pose_in_world: np.ndarray, t: float) -> bool:
        """A landed step's sole, carrying weight, is measured at ``sole_pose_in_world`` (x, y, yaw
        in the world) at time t [s]: if it is farther than ``sim.support_relocalise`` from where
        the controller has it (it slid, or re-landed after a bounce), the MPC fixes the step there
        and the sole's IK target moves there in ``sim.touchdown_blend``. Returns whether it moved."""
        if np.hypot(*(sole_pose_in_world[:2] - self.landed_pose[step][:2])) <= self.support_relocalise:
            return False
        self._hold(step, sole_pose_in_world, t)
        return True

    def relocalise_supports(self, t: float, forces_by_side: dict[str, float],
                            sole_poses_by_side: dict[str, np.ndarray]) -> list[int]:
        """``relocalise`` every support step (``support_steps``) whose sole carries at least
        ``sim.touchdown_force`` [N, from ``forces_by_side``], at its measured pose (x, y, yaw in
        the world, from ``sole_poses_by_side``). Returns the steps that moved."""
        moved = []
        for m in self.support_steps(t):
            side = self.pg.steps[m].side
            if forces_by_side.get(side, 0.0) >= self.touchdown_force and self.relocalise(m, sole_poses_by_side[side], t):
                moved.append(m)
        return moved

    def _step_pose(self, m: int) -> np.ndarray:
        """(x, y, yaw) in the world of step m: where it landed, or its plan."""
        if m in self.landed_pose:
            return self.landed_pose[m]
        p = self.pg.planned[m]
        return np.array([p[0] + self.origin[0], p[1] + self.origin[1], self.pg.steps[m].yaw])

    def _landed_target(self, m: int, t: float) -> np.ndarray:
        """(x, y, z, yaw) IK target in the world of landed step m at time t: its landed pose on
        the floor, reached from the target at touch-down along a smoothstep."""
        pose = self.landed_pose[m]
        target = np.array([pose[0], pose[1], 0.0, pose[2]])
        if m in self.blend_from and self.touchdown_blend > 0.0:
            t0, start = self.blend_from[m]
            a = min(max((t - t0) / self.touchdown_blend, 0.0), 1.0)
            if a < 1.0:
                a = a * a * (3.0 - 2.0 * a)
                start = start.copy()
                start[3] = target[3] + (start[3] - target[3] + np.pi) % (2 * np.pi) - np.pi
                target = start + a * (target - start)
        return target

    def feet_targets(self, t: float) -> dict[str, np.ndarray]:
        """Target (x, y, z, yaw) in the world of each sole at time t."""
        T = self.lipm.T
        k = self._sample(t)
        timeline = self.pg.timeline
        kind, i, _ = timeline.phase(k)
        targets = {}
        support = [i, i + 1] if kind == DS else [i]
        for m in support:
            if m in self.landed_pose:
                targets[self.pg.steps[m].side] = self._landed_target(m, t)
            else:
                pose = self._step_pose(m)
                targets[self.pg.steps[m].side] = np.array([pose[0], pose[1], 0.0, pose[2]])
        if kind == SS and (i + 1) in self.landed_pose:  # touched down early: held where it landed
            targets[self.pg.steps[i + 1].side] = self._landed_target(i + 1, t)
        elif kind == SS:
            swing = i + 1
            start = self._step_pose(i - 1)
            t_lift = timeline.liftoff[i - 1] * T
            t_land = timeline.touchdown[swing] * T
            s = (t - t_lift) / (t_land - t_lift)
            if s >= self.landing_freeze:
                target = self.frozen_target.setdefault(swing, self._step_pose(swing))
            else:
                target = self._step_pose(swing)
            xyz, yaw = swing_pose(start[:2], start[2], target[:2], target[2], s, self.swing_height)
            targets[self.pg.steps[swing].side] = np.array([xyz[0], xyz[1], xyz[2], yaw])
        return targets

    def early_touchdown(self, t: float, forces_by_side: dict[str, float]) -> int | None:
        """The swing step, if its sole carries more than ``sim.touchdown_force`` of the weight in
        the second half of its swing (it touched down before the timeline says), else None."""
        T = self.lipm.T
        k = self._sample(t)
        kind, i, _ = self.pg.timeline.phase(k)
        swing = i + 1
        if kind != SS or swing in self.landed_pose or swing >= len(self.pg.steps):
            return None
        t_lift, t_land = self.pg.timeline.liftoff[i - 1] * T, self.pg.timeline.touchdown[swing] * T
        if (t - t_lift) / (t_land - t_lift) < 0.5 or forces_by_side.get(self.pg.steps[swing].side, 0.0) < self.touchdown_force:
            return None
        return swing

    # -- the control tick -------------------------------------------------------------------
    def predicted_state(self, t: float) -> np.ndarray | None:
        """CoM state (3, 2) in the plan frame that the current plan predicts at time t."""
        if self.plan is None:
            return None
        return propagate(self.plan_state, self.plan.jerks, self.plan_first_period, self.lipm.T, t - self.plan_time)

    def replan(self, t: float, com: np.ndarray, com_velocity: np.ndarray) -> Plan:
        """Re-plan at time t from the measured CoM (between two samples: a shortened first period).

        Each state is the plan's prediction corrected by the measured error of CoM position and
        velocity with a weight per T (1: the measurement itself); the acceleration is the plan's
        own (not measured). With variable feet (l2, l1, linf) two QPs are solved: the
        formulation's, from the state of weight ``footstep_feedback``, moves the steps; the
        fixed-feet QP at those steps, from the state of weight ``state_feedback``, gives the CoM
        plan. With ``fixed``, only the second. (README, design: why two states.)
        """
        T = self.lipm.T
        k = self._sample(t)
        first_period = (k + 1) * T - t
        measured = np.array([com[:2] - self.origin[:2], com_velocity[:2]])
        predicted = self.predicted_state(t)
        interval = T if self.plan is None else t - self.plan_time
        us = 0.0
        if self.pg.gains.formulation != "fixed":
            steps = self.pg.plan(k, self._blend(predicted, measured, self.footstep_feedback, interval), first_period,
                                 interval, swing_reach=self.swing_reach(k, com, predicted))
            us += steps.build_us + steps.solve_us
            if not steps.found:  # the steps stay where the last plan put them
                self.failures += 1
        state = self._blend(predicted, measured, self.state_feedback, interval)
        plan = self.pg.plan(k, state, first_period, interval, feet_fixed=True)
        self.mpc_us.append(us + plan.build_us + plan.solve_us)
        if plan.found:
            self.plan, self.plan_state, self.plan_time, self.plan_first_period = plan, state, t, first_period
            self.consecutive_failures = 0
        else:
            self.failures += 1
            self.consecutive_failures += 1
        return plan

    def swing_reach(self, k: int, com: np.ndarray, predicted: np.ndarray | None) -> float | None:
        """How far sideways [m] from the stance sole the swing leg can land now (``walksim.reach``),
        at the offset from the stance ankle of the CoM target that the IK is given (the plan's CoM
        ``predicted`` (3, 2) in the plan frame, corrected by ``sim.com_feedback`` times its error
        to the measured ``com`` (3,) in the world); None outside a single support, before the first
        plan, once the swing sole has landed, or without ``sim.swing_reach``."""
        if self.reach is None or predicted is None:
            return None
        kind, i, _ = self.pg.timeline.phase(k)
        swing = i + 1
        if kind != SS or swing in self.landed_pose or swing >= len(self.pg.steps):
            return None
        stance = self._step_pose(i)
        com_plan = predicted[0] + self.origin[:2]
        com_ik = com_plan + self.com_feedback * (com_plan - com[:2])
        towards_swing = 1.0 if self.pg.steps[swing].side == "left" else -1.0
        lateral = towards_swing * np.array([-np.sin(stance[2]), np.cos(stance[2])])
        return self.reach(float(lateral @ (com_ik - stance[:2])))

    def _blend(self, predicted: np.ndarray | None, measured: np.ndarray, weight_per_T: float, interval: float) -> np.ndarray:
        """(3, 2) state: ``predicted`` with its position and velocity moved towards ``measured``
        (2, 2) by 1 - (1 - w)^(interval / T); the measurement with zero acceleration at the start."""
        if predicted is None:
            return np.vstack([measured, np.zeros((1, 2))])
        state = predicted.copy()
        state[:2] += (1.0 - (1.0 - weight_per_T) ** (interval / self.lipm.T)) * (measured - predicted[:2])
        return state

    def com_target(self, t: float) -> np.ndarray:
        """Planned CoM (3,) in the world at time t [m], at the constant CoM height."""
        xy = self.predicted_state(t)[0]
        return np.array([xy[0] + self.origin[0], xy[1] + self.origin[1], self.com_height])

    def control(self, t: float, com_measured: np.ndarray | None = None) -> ControlOutput:
        """Joint targets at time t (after ``replan`` at the sample that t belongs to).

        ``com_measured`` (3,) [m], if given, adds a proportional correction of the CoM tracking
        error to the IK's CoM target (the position-controlled joints lag behind the plan).
        """
        com = self.com_target(t)
        com_ik = com.copy()
        if com_measured is not None:
            com_ik[:2] += self.com_feedback * (com[:2] - com_measured[:2])
        feet = self.feet_targets(t)
        self.feet_commanded = feet
        yaw = sum(float(f[3]) for f in feet.values()) / len(feet)
        targets = IkTargets(
            com_ik,
            {SOLE_FRAMES[side]: pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, f[3]), f[:3]) for side, f in feet.items()},
            pin.rpy.rpyToMatrix(0.0, 0.0, yaw),
        )
        start = time.perf_counter()
        result = self.ik.solve(self.q_ik, targets)
        ik_us = (time.perf_counter() - start) * 1e6
        targets = result.q[self.robot.pin_q_index]
        # Joint velocity over the last re-plan interval (a whole number of control periods): each
        # re-plan moves the CoM target a little, and a window of one interval holds exactly one such
        # move, so the velocity does not alternate between ticks at the re-planning rate.
        velocities = (targets - self.q_history[0]) / (len(self.q_history) * self.control_period)
        self.q_history.append(targets)
        self.q_ik = result.q
        return ControlOutput(targets, velocities, targets + self.damping_lead * velocities, com, feet, result.residual, ik_us)
