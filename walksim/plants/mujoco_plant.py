"""The robot in headless MuJoCo: position servos, scripted pushes, sole sensing, fall criteria.

``step`` runs the physics from the current time to the next tick's, physics step by physics
step while a push acts or the commands ramp. The servos take the command's joint targets led by
(damping / kp) times its joint velocities (``sim.velocity_feedforward``: a position servo on a
joint with damping b lags a moving target by (b / kp) qdot) and by the command's feed-forward
torques over kp (``Command.joint_torques``: a position servo delivers torque tau only tau / kp
away from its target), and between two ticks the targets move on at those velocities
(``sim.command_ramp``). Pushes are external forces on their bodies;
no controller sees them.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from .._aot import compiled
from .base import Command, FallCriteria, Measurement
from .contact_kernels import floor_touch
from .pushes import Push
from .robot import SOLE_FRAMES, Robot
from .sensing import SoleSensing, SoleSensor

_call_floor_touch = compiled(floor_touch)


class MujocoPlant:
    """A robot on a flat floor, from its ``home`` keyframe.

    Args:
        robot: the loaded model (MuJoCo scene and Pinocchio robot).
        pushes: the push schedule (forces in the world on named bodies).
        fall: the fall criteria.
        velocity_feedforward: the servos lead the targets by (damping / kp) times the command's
            joint velocities (``sim.velocity_feedforward``).
        command_ramp: between two ticks the targets move on at those velocities, physics step by
            physics step (``sim.command_ramp``; else held).
    """

    def __init__(self, robot: Robot, pushes: list[Push], fall: FallCriteria = FallCriteria(),
                 velocity_feedforward: bool = True, command_ramp: bool = True):
        self.robot = robot
        self.model = self.robot.mj_model
        self.data = mujoco.MjData(self.model)
        self.timestep = float(self.model.opt.timestep)
        self.fall = fall
        self.pushes = list(pushes)
        self.push_bodies = [self.model.body(p.body).id for p in self.pushes]
        self.command_ramp = command_ramp
        mj = self.model
        dofs = mj.jnt_dofadr[mj.actuator_trnid[:, 0]]
        self.servo_lead = (mj.dof_damping[dofs] / mj.actuator_gainprm[:, 0] if velocity_feedforward
                           else np.zeros(mj.nu))  # (nu,) [s]
        self.compliance = 1.0 / mj.actuator_gainprm[:, 0]  # (nu,) [rad / (N m)]
        self.floor = mj.geom("floor").id
        self.sole_geoms = {side: mj.geom(SOLE_FRAMES[side]).id for side in SOLE_FRAMES}
        self.is_sole = np.zeros(mj.ngeom, dtype=bool)  # mask over the geoms: True for a sole
        self.is_sole[list(self.sole_geoms.values())] = True
        self.sensor = SoleSensor(mj, self.sole_geoms)
        self.torso = mj.body("torso").id
        self.time = 0.0
        self.sensed: SoleSensing | None = None
        self.nominal_com_height = 0.0
        self._ramp_offsets: dict[int, np.ndarray] = {}  # substeps -> (substeps, 1) the ramp's step times [s]

    # -- the Plant interface ----------------------------------------------------------------
    def reset(self) -> Measurement:
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.model.key("home").id)
        mujoco.mj_forward(self.model, self.data)
        self.time = 0.0
        self.sensed = self.sensor.sense(self.data)
        self.nominal_com_height = float(self.data.subtree_com[1][2])
        return self._measure()

    def step(self, command: Command, until: float) -> Measurement:
        model, data = self.model, self.data
        t, h = self.time, self.timestep
        substeps = max(1, int(round((until - t) / h)))
        actuator_targets = command.joint_targets + self.servo_lead * command.joint_velocities
        if command.joint_torques is not None:
            actuator_targets += self.compliance * command.joint_torques
        ctrl = data.ctrl
        ctrl[:] = actuator_targets
        ramp = self.command_ramp and substeps > 1
        pushed = any(p.start < until and p.end > t for p in self.pushes)
        if pushed or ramp:
            if ramp:  # row sub: the targets moved on by sub steps (sub * h exactly as a scalar would)
                offsets = self._ramp_offsets.get(substeps)
                if offsets is None:
                    offsets = self._ramp_offsets[substeps] = (np.arange(substeps) * h)[:, None]  # (substeps, 1) [s]
                ramped = actuator_targets + offsets * command.joint_velocities
            for sub in range(substeps):  # the commands (and the forces of a push) physics step by physics step
                if ramp:
                    ctrl[:] = ramped[sub]
                if pushed:
                    ts = t + sub * h
                    data.xfrc_applied[:] = 0.0
                    for p, body in zip(self.pushes, self.push_bodies):
                        if p.active(ts):
                            data.xfrc_applied[body, :3] += p.force_in_world
                mujoco.mj_step(model, data)
            if pushed:
                data.xfrc_applied[:] = 0.0
        else:
            mujoco.mj_step(model, data, substeps)
        self.time = until
        self.sensed = self.sensor.sense(data)
        return self._measure()

    def fallen(self) -> str | None:
        """The first fall criterion met now (``scenario.fall``), or None."""
        model, data = self.model, self.data
        if not np.logical_and.reduce(np.isfinite(data.qpos)):  # (ndarray.all's Python wrapper costs more than the test)
            return "non-finite state"
        g = _call_floor_touch(data.contact.geom, self.floor, self.is_sole)
        if g >= 0:
            geom_name = model.geom(g).name or f"#{g}"
            return f"geom {geom_name} of body '{model.body(model.geom_bodyid[g]).name}' touched the floor"
        tilt = self.torso_tilt()
        if tilt > self.fall.tilt_max:
            return f"torso tilt {tilt:.0f} deg over {self.fall.tilt_max:.0f} deg"
        com_z = float(data.subtree_com[1][2])
        if com_z < self.fall.com_height_ratio * self.nominal_com_height:
            return (f"CoM height {com_z:.3f} m under {self.fall.com_height_ratio:.2f} of its nominal "
                    f"{self.nominal_com_height:.3f} m")
        return None

    def contact(self) -> SoleSensing | None:
        """The soles' contacts after the last step: ZMP, normal forces, support polygon, margin."""
        return self.sensed

    def com_in_world(self) -> np.ndarray:
        """(3,) [m] MuJoCo's CoM of the robot."""
        return self.data.subtree_com[1].copy()

    # -- for observers ----------------------------------------------------------------------
    def torso_tilt(self) -> float:
        """Angle [deg] between the torso's z axis and the world's."""
        return math.degrees(math.acos(min(max(float(self.data.xmat[self.torso, 8]), -1.0), 1.0)))

    def active_pushes(self, t: float) -> list[tuple[Push, np.ndarray]]:
        """The pushes acting at time t [s], each with its body's position (3,) in the world [m]."""
        return [(p, self.data.xipos[body].copy()) for p, body in zip(self.pushes, self.push_bodies) if p.active(t)]

    def _measure(self) -> Measurement:
        robot = self.robot
        qpos, qvel = self.data.qpos, self.data.qvel  # (each MjData attribute access builds a new view)
        return Measurement(
            time=self.time,
            base_position_in_world=qpos[:3].copy(),
            base_quaternion_in_world=qpos[3:7].copy(),
            base_linear_velocity_in_world=qvel[:3].copy(),
            base_angular_velocity_in_base=qvel[3:6].copy(),
            joint_positions=qpos[robot.mj_qpos_index],
            joint_velocities=qvel[robot.mj_qvel_index],
            sole_force=dict(self.sensed.force_by_side),
        )


def sole_pose_in_world(data: mujoco.MjData, site: str) -> np.ndarray:
    """(x, y, yaw) [m, m, rad] of a sole site in the world, as MuJoCo has it now (for observers:
    the controller has its own kinematics)."""
    s = data.site(site)
    R = s.xmat.reshape(3, 3)
    return np.array([s.xpos[0], s.xpos[1], np.arctan2(R[1, 0], R[0, 0])])
