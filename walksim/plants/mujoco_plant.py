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
from .contact_kernels import plant_state, tilt_degrees
from .pushes import Push
from .robot import SOLE_FRAMES, Robot
from .sensing import SoleSensing, SoleSensor
from .servo_kernels import actuator_commands

_call_plant_state = compiled(plant_state)
_call_actuator_commands = compiled(actuator_commands)
_NO_TORQUES = np.empty(0)  # actuator_commands' joint_torques for none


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
        # rows -> ((rows, nu) the actuator commands of a tick's physics steps [rad], its rows as views)
        self._commands: dict[int, tuple[np.ndarray, list[np.ndarray]]] = {}
        self._vector = (mj.nu,)
        # MjData's fixed-size fields, one view each: every attribute access builds a new view, and
        # these point into MjData's own buffer, which lives as long as ``data``. The contact list
        # reads MjData's contacts and their count when a field is read (the tests hold it to a
        # fresh one each tick); the constraint forces are re-read each tick: their size changes.
        d = self.data
        self._contact = d.contact
        self._ctrl, self._qpos, self._qvel = d.ctrl, d.qpos, d.qvel
        self._xmat, self._subtree_com = d.xmat, d.subtree_com
        self._geom_xpos, self._geom_xmat = d.geom_xpos, d.geom_xmat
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
        rows = self._actuator_commands(command, substeps)
        mj_step = mujoco.mj_step
        if self.pushes and any(p.start < until and p.end > t for p in self.pushes):
            self._step_pushed(rows, t, substeps)
        elif len(rows) > 1:  # the ramped commands physics step by physics step
            for row in rows:
                ctrl[...] = row
                mj_step(model, data)
        else:
            ctrl[...] = rows[0]
            mj_step(model, data, substeps)
        self.time = until
        return self._measure()

    def _actuator_commands(self, command: Command, substeps: int) -> list[np.ndarray]:
        """The actuator commands (nu,) [rad] of each of the tick's ``substeps`` physics steps (one
        for all if they do not ramp): the joint targets led by ``servo_lead`` times the joint
        velocities and offset by ``compliance`` times the torques, moving on at the velocities
        (``command_ramp``). Views of a buffer kept for the next tick."""
        rows = substeps if self.command_ramp and substeps > 1 else 1
        kept = self._commands.get(rows)
        if kept is None:
            buffer = np.empty((rows, self.model.nu))
            kept = self._commands[rows] = (buffer, list(buffer))
        out, views = kept
        targets, velocities, torques = command.joint_targets, command.joint_velocities, command.joint_torques
        vector = self._vector
        if (type(targets) is np.ndarray and targets.dtype == np.float64 and targets.shape == vector
                and type(velocities) is np.ndarray and velocities.dtype == np.float64 and velocities.shape == vector
                and (torques is None or (type(torques) is np.ndarray and torques.dtype == np.float64
                                         and torques.shape == vector))):
            _call_actuator_commands(out, targets, velocities, _NO_TORQUES if torques is None else torques,
                                    self.servo_lead, self.compliance, self.timestep, rows > 1)
        else:  # anything else numpy takes (lists, other dtypes, broadcasting), with numpy's errors
            actuator_targets = targets + self.servo_lead * velocities
            if torques is not None:
                actuator_targets += self.compliance * torques
            if rows > 1:  # row sub: the targets moved on by sub steps (sub * h as a scalar)
                out[...] = actuator_targets + (np.arange(rows) * self.timestep)[:, None] * velocities
            else:
                out[...] = actuator_targets
        return views

    def _step_pushed(self, rows: list[np.ndarray], t: float, substeps: int) -> None:
        """``substeps`` physics steps from time t [s] with the forces of the pushes acting at each
        step, and the commands ``rows`` (one per step, or one for all)."""
        model, data, ctrl, h = self.model, self.data, self._ctrl, self.timestep
        xfrc_applied = data.xfrc_applied
        for sub in range(substeps):
            ctrl[...] = rows[sub] if len(rows) > 1 else rows[0]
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
        data, sensor, c = self.data, self.sensor, self._contact
        (zmp, force, hull, margin, position, quaternion, linear, angular, q, v, finite, touch, torso_z,
         com_z) = _call_plant_state(c.geom, c.frame, c.efc_address, c.dim, c.friction, c.pos, data.efc_force,
                                    sensor.pyramidal, sensor.sole_ids, self._geom_xpos, self._geom_xmat,
                                    sensor.geom_size, self._qpos, self._qvel, self._qpos_index, self._qvel_index,
                                    self.floor, self.is_sole, self._xmat, self._subtree_com, self.torso)
        force_by_side = dict(zip(sensor.sides, force.tolist()))
        has_zmp = math.isfinite(zmp[0])
        self.sensed = SoleSensing(zmp if has_zmp else None, force_by_side, hull, margin if has_zmp else None)
        self._fall_state = (finite, touch, torso_z, com_z)
        # Measurement's fields in order (time, base position, quaternion, linear and angular velocity,
        # joint positions and velocities, sole forces): positional, a third of the keywords' cost.
        return Measurement(self.time, position, quaternion, linear, angular, q, v, force_by_side.copy())


_tilt = tilt_degrees.py_func  # (the same code as the recorder's kernel)


def sole_pose_in_world(data: mujoco.MjData, site: str) -> np.ndarray:
    """(x, y, yaw) [m, m, rad] of a sole site in the world, as MuJoCo has it now (for observers:
    the controller has its own kinematics)."""
    s = data.site(site)
    R = s.xmat.reshape(3, 3)
    return np.array([s.xpos[0], s.xpos[1], np.arctan2(R[1, 0], R[0, 0])])
