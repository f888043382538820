"""How fast the actuators can carry a swing sole: the bound of ``mpc.step_timing``'s touch-downs.

A position servo on a damped joint (MuJoCo's joint damping models the back-EMF of the motor) runs
at most at the speed where the damping torque uses up the actuator's whole torque: its no-load
speed forcerange / damping [rad/s] (nao_scale's hip roll: 12 N m / 2.9 N m s/rad = 4.1 rad/s, the
3-4 rad/s measured at stall in docs/push_recovery.md). The swing sole moves sideways by the hip
roll and forwards by the hip pitch; each turns the sole at its lever, the horizontal part of the
joint's column of the sole's Jacobian in the standing posture. The smaller of the two products
bounds the sole's speed in any horizontal direction.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import ConfigError
from ..plants.robot import SOLE_FRAMES, Robot

JOINTS = ("hip_roll", "hip_pitch")  # with the side's prefix: l_hip_roll, r_hip_pitch


def swing_sole_speed(robot: Robot, q: np.ndarray) -> float:
    """The largest horizontal speed [m/s] of either swing sole that its hip roll and pitch servos
    allow at the Pinocchio configuration q (nq,) (the standing posture): the least of no-load
    joint speed times lever over both legs and both joints."""
    mj, model = robot.mj_model, robot.pin_model
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    speeds = []
    for side, frame in SOLE_FRAMES.items():
        J = pin.getFrameJacobian(model, data, model.getFrameId(frame), pin.LOCAL_WORLD_ALIGNED)
        for joint in JOINTS:
            name = f"{side[0]}_{joint}"
            if name not in robot.joint_names:
                raise ConfigError(f"mpc.step_timing needs the actuated joint {name} of model {robot.name} "
                                  f"(its swing sole's speed bound, control/sole_speed.py)")
            actuator = robot.joint_names.index(name)
            torque = float(np.max(np.abs(mj.actuator_forcerange[actuator])))
            damping = float(mj.dof_damping[mj.jnt_dofadr[mj.actuator_trnid[actuator, 0]]])
            if not (mj.actuator_forcelimited[actuator] and damping > 0):
                raise ConfigError(f"mpc.step_timing needs a torque limit and joint damping on {name} of model "
                                  f"{robot.name} (its no-load speed bounds the swing sole, control/sole_speed.py)")
            lever = float(np.hypot(*J[:2, robot.pin_v_index[actuator]]))
            speeds.append(torque / damping * lever)
    return min(speeds)
