"""The tick's joint command in one compiled call (``control/command.py``): the same bits as the IK's
``solve_poses``, the joint targets and velocities numpy computes, and ``ContactLoads.torques``."""

import numpy as np
import pinocchio as pin
import pytest

from walksim.control.command import JointCommand
from walksim.control.ik import WholeBodyIK
from walksim.control.load import ContactLoads, weight_shares
from walksim.plants.robot import SOLE_FRAMES, Robot

from test_ik_compiled import walking_poses


@pytest.mark.parametrize("with_loads, ik_options", [(True, {}), (False, {}), (True, {"halvings": 3}),
                                                     (True, {"max_iterations": 1})])
def test_one_call_gives_the_separate_calls_bits(with_loads, ik_options):
    """Along a walk of yawing soles and a swaying CoM, single and double supports alternating:
    q, residuals and iterations of ``solve_poses``, ``q[q_index]``, ``(targets - oldest) / span``
    and the loads' torques (at the joint placements the IK keeps from its last evaluation), each
    equal to the bit (the two IKs warm-started alike), with and without the line search."""
    robot = Robot.load("nao_scale")
    model = robot.pin_model
    q_home, _ = robot.mujoco_to_pinocchio(robot.home_qpos, np.zeros(robot.mj_model.nv))
    frames = {side: model.getFrameId(f) for side, f in SOLE_FRAMES.items()}
    ik_a, ik_b = (WholeBodyIK(model, list(SOLE_FRAMES.values()), "torso", q_home, **ik_options) for _ in range(2))
    loads = ContactLoads(model, frames, robot.pin_v_index) if with_loads else None
    command = JointCommand(ik_a, loads, robot.pin_q_index)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q_home)
    com0 = pin.centerOfMass(model, data, q_home)
    poses0 = [np.r_[data.oMf[f].translation, 0.0] for f in frames.values()]
    q_a = q_b = q_home.copy()
    oldest = q_home[robot.pin_q_index].copy()
    for k in range(40):
        t = k / 40
        com, poses, yaw = walking_poses(com0, poses0, t)
        zmp, acceleration = com[:2] + np.array([0.01, -0.02]) * t, np.array([0.3, -0.2]) * t
        feet = dict(zip(SOLE_FRAMES, poses))
        shares = weight_shares(zmp, feet, None if k % 3 == 0 else ("left", "right")[k % 2]) if with_loads else None
        a, targets, velocities, torques = command.solve(q_a, com, poses, yaw, oldest, 0.02, zmp, acceleration, shares)
        b = ik_b.solve_poses(q_b, com, poses, yaw)
        assert a.q.tobytes() == b.q.tobytes() and a.iterations == b.iterations and a.converged == b.converged
        assert (a.com_error, a.foot_position_error, a.foot_orientation_error, a.torso_error) == \
            (b.com_error, b.foot_position_error, b.foot_orientation_error, b.torso_error)
        expected = b.q[robot.pin_q_index]
        assert targets.tobytes() == expected.tobytes()
        assert velocities.tobytes() == ((expected - oldest) / 0.02).tobytes()
        if with_loads:
            assert torques.tobytes() == loads.torques(b.q, zmp, acceleration, shares).tobytes()
        else:
            assert torques is None
        q_a, q_b, oldest = a.q, b.q, expected


def test_loads_on_other_soles_than_the_iks_feet_are_refused():
    """The kernel takes the loads' soles as the IK's first frames: another order is refused."""
    robot = Robot.load("nao_scale")
    model = robot.pin_model
    q_home, _ = robot.mujoco_to_pinocchio(robot.home_qpos, np.zeros(robot.mj_model.nv))
    ik = WholeBodyIK(model, ["r_sole", "l_sole"], "torso", q_home)
    loads = ContactLoads(model, {side: model.getFrameId(f) for side, f in SOLE_FRAMES.items()}, robot.pin_v_index)
    with pytest.raises(ValueError, match="must be the IK's foot frames"):
        JointCommand(ik, loads, robot.pin_q_index)
