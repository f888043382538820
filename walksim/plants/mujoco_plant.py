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
from .contact_kernels import plant_state
from .pushes import Push
from .robot import SOLE_FRAMES, Robot
from .sensing import SoleSensing, SoleSensor

_call_plant_state = compiled(plant_state)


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
        # MjData's fixed-size fields, one view each: every attribute access builds a new view, and
        # these point into MjData's own buffer, which lives as long as ``data`` (the contact and
        # constraint fields are re-read each tick: their sizes change with the contacts).
        d = self.data
        self._ctrl, self._qpos, self._qvel = d.ctrl, d.qpos, d.qvel
        self._xmat, self._subtree_com, self._geom_xpos, self._geom_xmat = d.xmat, d.subtree_com, d.geom_xpos, d.geom_xmat
        self._qpos_index = np.ascontiguousarray(robot.mj_qpos_index, dtype=np.int64)  # (nu,)
        self._qvel_index = np.ascontiguousarray(robot.mj_qvel_index, dtype=np.int64)  # (nu,)
        # What ``fallen`` tests, read by ``_measure`` with the sensing (None before the first reset):
        # (every qpos finite, a non-sole geom touching the floor or -1, the torso's z axis' world z,
        # the CoM's height [m]).
        self._fall_state: tuple[bool, int, float, float] | None = None

    # -- the Plant interface ----------------------------------------------------------------
    def reset(self) -> Measurement:
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.model.key("home").id)
        mujoco.mj_forward(self.model, self.data)
        self.time = 0.0
        self.nominal_com_height = float(self.data.subtree_com[1][2])
        return self._measure()

    def step(self, command: Command, until: float) -> Measurement:
        model, data, ctrl = self.model, self.data, self._ctrl
        t, h = self.time, self.timestep
        substeps = max(1, int(round((until - t) / h)))
        velocities = command.joint_velocities
        actuator_targets = command.joint_targets + self.servo_lead * velocities
        torques = command.joint_torques
        if torques is not None:
            actuator_targets += self.compliance * torques
        ramped = None
        if self.command_ramp and substeps > 1:  # row sub: the targets moved on by sub steps (sub * h as a scalar)
            offsets = self._ramp_offsets.get(substeps)
            if offsets is None:
                offsets = self._ramp_offsets[substeps] = (np.arange(substeps) * h)[:, None]  # (substeps, 1) [s]
            ramped = actuator_targets + offsets * velocities  # (row 0 is actuator_targets: + 0 * velocities)
        else:
            ctrl[:] = actuator_targets
        if self.pushes and any(p.start < until and p.end > t for p in self.pushes):
            self._step_pushed(ramped, t, substeps)
        elif ramped is not None:  # the commands physics step by physics step
            for row in ramped:
                ctrl[:] = row
                mujoco.mj_step(model, data)
        else:
            mujoco.mj_step(model, data, substeps)
        self.time = until
        return self._measure()

    def _step_pushed(self, ramped: np.ndarray | None, t: float, substeps: int) -> None:
        """``substeps`` physics steps from time t [s] with the forces of the pushes acting at each
        step, and the ramped commands (substeps, nu) [rad] at each (None: ``ctrl`` as it is)."""
        model, data, ctrl, h = self.model, self.data, self._ctrl, self.timestep
        xfrc_applied = data.xfrc_applied
        for sub in range(substeps):
            if ramped is not None:
                ctrl[:] = ramped[sub]
            ts = t + sub * h
            xfrc_applied[:] = 0.0
            for p, body in zip(self.pushes, self.push_bodies):
                if p.active(ts):
                    xfrc_applied[body, :3] += p.force_in_world
            mujoco.mj_step(model, data)
        xfrc_applied[:] = 0.0

    def fallen(self) -> str | None:
        """The first fall criterion met (``scenario.fall``) in the state of the last ``step`` or
        ``reset`` (read with its measurement), or None (also before the first reset)."""
        if self._fall_state is None:
            return None
        finite, g, torso_z, com_z = self._fall_state
        if not finite:
            return "non-finite state"
        if g >= 0:
            model = self.model
            geom_name = model.geom(g).name or f"#{g}"
            return f"geom {geom_name} of body '{model.body(model.geom_bodyid[g]).name}' touched the floor"
        tilt = _tilt(torso_z)
        if tilt > self.fall.tilt_max:
            return f"torso tilt {tilt:.0f} deg over {self.fall.tilt_max:.0f} deg"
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
        return _tilt(float(self._xmat[self.torso, 8]))

    def active_pushes(self, t: float) -> list[tuple[Push, np.ndarray]]:
        """The pushes acting at time t [s], each with its body's position (3,) in the world [m]."""
        return [(p, self.data.xipos[body].copy()) for p, body in zip(self.pushes, self.push_bodies) if p.active(t)]

    def _measure(self) -> Measurement:
        """The measurement now; senses the soles (``sensed``) and reads what ``fallen`` tests, in
        one compiled call (``contact_kernels.plant_state``)."""
        data, sensor = self.data, self.sensor
        c = data.contact
        (zmp, force, hull, margin, position, quaternion, linear, angular, q, v, finite, touch, torso_z,
         com_z) = _call_plant_state(c.geom, c.frame, c.efc_address, c.dim, c.friction, c.pos, data.efc_force,
                                    sensor.pyramidal, sensor.sole_ids, self._geom_xpos, self._geom_xmat,
                                    sensor.geom_size, self._qpos, self._qvel, self._qpos_index, self._qvel_index,
                                    self.floor, self.is_sole, self._xmat, self._subtree_com, self.torso)
        forces = force.tolist()
        has_zmp = math.isfinite(zmp[0])
        self.sensed = SoleSensing(zmp if has_zmp else None, dict(zip(sensor.sides, forces)), hull,
                                  margin if has_zmp else None)
        self._fall_state = (finite, touch, torso_z, com_z)
        return Measurement(
            time=self.time,
            base_position_in_world=position,
            base_quaternion_in_world=quaternion,
            base_linear_velocity_in_world=linear,
            base_angular_velocity_in_base=angular,
            joint_positions=q,
            joint_velocities=v,
            sole_force=dict(zip(sensor.sides, forces)),
        )


def _tilt(torso_z: float) -> float:
    """Angle [deg] between the torso's z axis and the world's, from the former's world z."""
    return math.degrees(math.acos(min(max(torso_z, -1.0), 1.0)))


def sole_pose_in_world(data: mujoco.MjData, site: str) -> np.ndarray:
    """(x, y, yaw) [m, m, rad] of a sole site in the world, as MuJoCo has it now (for observers:
    the controller has its own kinematics)."""
    s = data.site(site)
    R = s.xmat.reshape(3, 3)
    return np.array([s.xpos[0], s.xpos[1], np.arctan2(R[1, 0], R[0, 0])])
