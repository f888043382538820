"""The controller tick's compiled kinematics (``tick_kernels``: the contact loads' torques and the
measured state's CoM, CoM velocity and soles) against their Pinocchio paths, on random
configurations of the shipped NAO and of TALOS (example-robot-data), to round-off."""

import numpy as np
import pinocchio as pin
import pytest
from test_ik_compiled import ROBOTS, ROUND_OFF, _model_with, _random_configuration

from walksim.control import tree_kernels as tk
from walksim.control.estimate import MeasuredKinematics
from walksim.control.load import ContactLoads, weight_shares
from walksim.control.tree import KinematicTree
from walksim.plants.base import Measurement
from walksim.plants.robot import Robot


def _robot(name):
    """A ``Robot`` (its Pinocchio part only for TALOS: every revolute joint actuated), its soles'
    frame ids by side and a reference configuration."""
    model, q_ref, feet, _ = ROBOTS[name]()
    robot = Robot.load("nao_scale") if name == "nao" else Robot(name, None, model, list(model.names[2:]))
    model = robot.pin_model
    return robot, {side: model.getFrameId(f) for side, f in zip(("left", "right"), feet)}, q_ref


@pytest.mark.parametrize("name", ROBOTS)
def test_gravity_and_com_velocity_equal_pinocchios(name):
    """Generalized gravity (computeGeneralizedGravity) and the CoM velocity (centerOfMass at q, v)
    from the tree's joint placements, at random configurations and velocities."""
    robot, soles, q_ref = _robot(name)
    model = robot.pin_model
    tree = KinematicTree.from_model(model, list(soles.values()))
    data = model.createData()
    n = model.njoints
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = _random_configuration(model, q_ref, rng, 1.0)
        v = rng.normal(size=model.nv)
        liMi, oMi = np.zeros((n, 3, 4)), np.zeros((n, 3, 4))
        tk.forward_kinematics(q, tree.joints, tree.placements, liMi, oMi)
        g = np.zeros(model.nv)
        tk.generalized_gravity(tree.joints, tree.inertias, liMi, np.ascontiguousarray(model.gravity.linear), g)
        np.testing.assert_allclose(g, pin.computeGeneralizedGravity(model, data, q), rtol=0, atol=ROUND_OFF)
        vcom = np.zeros(3)
        tk.com_velocity(v, tree.joints, tree.inertias, liMi, vcom)
        pin.centerOfMass(model, data, q, v)
        np.testing.assert_allclose(vcom, data.vcom[0], rtol=0, atol=ROUND_OFF)


@pytest.mark.parametrize("name", ROBOTS)
def test_contact_torques_equal_the_pinocchio_paths(name):
    """``ContactLoads.torques``: single supports on either sole and double supports (a share 0
    included), with random ZMPs and CoM accelerations."""
    robot, soles, q_ref = _robot(name)
    model = robot.pin_model
    loads = ContactLoads(model, soles, robot.pin_v_index)
    reference = ContactLoads(model, soles, robot.pin_v_index, kinematics="pinocchio")
    assert loads.kinematics == "compiled"
    data = model.createData()
    rng = np.random.default_rng(4)
    for k in range(60):
        q = _random_configuration(model, q_ref, rng, 0.3)
        pin.framesForwardKinematics(model, data, q)
        feet = {s: np.r_[data.oMf[f].translation[:2], 0.0, 0.0] for s, f in soles.items()}
        zmp = (feet["left"][:2] + feet["right"][:2]) / 2 + rng.normal(size=2) * 0.05
        if k % 7 == 0:
            zmp = feet["left"][:2] + 2 * (feet["left"][:2] - feet["right"][:2])  # beyond a sole: shares 1 and 0
        stance = (None, "left", "right")[k % 3]
        shares = weight_shares(zmp, feet, stance)
        acceleration = rng.normal(size=2)
        tau = loads.torques(q, zmp, acceleration, shares)
        assert tau.shape == (len(robot.joint_names),)
        np.testing.assert_allclose(tau, reference.torques(q, zmp, acceleration, shares), rtol=0, atol=ROUND_OFF)


@pytest.mark.parametrize("name", ROBOTS)
def test_measured_kinematics_equal_the_pinocchio_paths(name):
    """``MeasuredKinematics``: q (as ``Robot.pinocchio_state``), CoM, CoM velocity and the soles'
    (x, y, yaw), for random measured states (the quaternion a little off unit, as MuJoCo's)."""
    robot, soles, q_ref = _robot(name)
    model = robot.pin_model
    compiled, reference = MeasuredKinematics(robot, soles), MeasuredKinematics(robot, soles, kinematics="pinocchio")
    rng = np.random.default_rng(5)
    nu = len(robot.joint_names)
    for _ in range(60):
        q = _random_configuration(model, q_ref, rng, 1.0)
        quaternion = rng.normal(size=4)
        quaternion *= (1.0 + 1e-7 * rng.normal()) / np.linalg.norm(quaternion)
        m = Measurement(0.0, base_position_in_world=q[:3].copy(), base_quaternion_in_world=quaternion,
                        base_linear_velocity_in_world=rng.normal(size=3), base_angular_velocity_in_base=rng.normal(size=3),
                        joint_positions=q[robot.pin_q_index].copy(), joint_velocities=rng.normal(size=nu))
        for a, b in zip(compiled.update(m), reference.update(m)):
            np.testing.assert_allclose(a, b, rtol=0, atol=ROUND_OFF)
        q_state, _ = robot.pinocchio_state(m.base_position_in_world, m.base_quaternion_in_world,
                                           m.base_linear_velocity_in_world, m.base_angular_velocity_in_base,
                                           m.joint_positions, m.joint_velocities)
        np.testing.assert_array_equal(compiled.update(m)[0], q_state)
        a, b = compiled.sole_poses(), reference.sole_poses()
        assert list(a) == list(b) == list(soles)
        for side in soles:
            np.testing.assert_allclose(a[side], b[side], rtol=0, atol=ROUND_OFF)


def test_unsupported_models_take_the_pinocchio_paths():
    """A joint the tree refuses: ValueError for the compiled paths; the Pinocchio paths run it."""
    model = _model_with(pin.JointModelSpherical())
    soles = {"left": model.getFrameId("l_sole"), "right": model.getFrameId("r_sole")}
    with pytest.raises(ValueError, match="'child'"):
        ContactLoads(model, soles, np.array([6, 7, 8]))
    q = pin.neutral(model)
    loads = ContactLoads(model, soles, np.array([6, 7, 8]), kinematics="pinocchio")
    assert loads.torques(q, np.zeros(2), np.zeros(2), {"left": 1.0}).shape == (3,)
    robot = Robot("sphere", None, model, [])
    with pytest.raises(ValueError, match="'child'"):
        MeasuredKinematics(robot, soles)
    with pytest.raises(ValueError, match="kinematics"):
        MeasuredKinematics(robot, soles, kinematics="numpy")
    with pytest.raises(ValueError, match="kinematics"):
        ContactLoads(model, soles, np.array([6, 7, 8]), kinematics="numpy")
