"""The contact loads' feed-forward (``control/load.py``) and the landing speed of the swing sole:
the statics they rest on, and what they do to the soles' touch-downs on the robot."""

import numpy as np
import pinocchio as pin
import pytest

from walksim.app.envelope import EnvelopeGait, run_envelope
from walksim.control.load import ContactLoads, weight_shares
from walksim.control.swing import swing_pose
from walksim.plants.robot import SOLE_FRAMES, Robot


@pytest.fixture(scope="module")
def nao():
    robot = Robot.load("nao_scale")
    model = robot.pin_model
    frames = {side: model.getFrameId(f) for side, f in SOLE_FRAMES.items()}
    q_home, _ = robot.mujoco_to_pinocchio(robot.home_qpos, np.zeros(robot.mj_model.nv))
    return robot, frames, q_home


@pytest.mark.parametrize("side", ["left", "right", None])
def test_at_rest_with_the_zmp_under_the_com_the_loads_hold_the_robot_still(nao, side):
    """No CoM acceleration and the ZMP under the CoM: the joint torques and the soles' wrenches
    (each its share of the weight at its centre of pressure) balance gravity in every row of
    g(q) = S^T tau + sum_i J_i^T f_i, base rows included (to 1e-9 of the weight), at home and at a
    random configuration; the shares split a double support by the ZMP."""
    robot, frames, q_home = nao
    model, data = robot.pin_model, robot.pin_model.createData()
    loads = ContactLoads(model, frames, robot.pin_v_index)
    q_random = q_home.copy()
    q_random[robot.pin_q_index] = np.random.default_rng(0).uniform(robot.joint_lower, robot.joint_upper)
    weight = robot.mass * 9.81
    for q in (q_home, q_random):
        com = pin.centerOfMass(model, data, q)
        pin.framesForwardKinematics(model, data, q)
        soles = {s: data.oMf[f].translation.copy() for s, f in frames.items()}
        shares = weight_shares(com[:2], soles, side)
        tau = loads.torques(q, com[:2], np.zeros(2), shares)
        mean = sum(share * soles[s][:2] for s, share in shares.items())
        gravity = pin.computeGeneralizedGravity(model, data, q)
        pin.computeJointJacobians(model, data, q)
        generalized = np.zeros(model.nv)
        generalized[robot.pin_v_index] = tau
        for s, share in shares.items():
            force = np.array([0.0, 0.0, share * weight])
            pressure = np.array([*(soles[s][:2] + com[:2] - mean), soles[s][2]])
            J = pin.getFrameJacobian(model, data, frames[s], pin.LOCAL_WORLD_ALIGNED)
            generalized += J.T @ np.concatenate([force, np.cross(pressure - soles[s], force)])
        np.testing.assert_allclose(generalized, gravity, atol=1e-9 * weight)


def test_shares_follow_the_zmp_between_the_soles():
    soles = {"left": np.array([0.0, 0.05, 0.0, 0.0]), "right": np.array([0.0, -0.05, 0.0, 0.0])}
    assert weight_shares(np.array([0.0, 0.0]), soles, None) == pytest.approx({"left": 0.5, "right": 0.5})
    assert weight_shares(np.array([0.01, 0.03]), soles, None) == pytest.approx({"left": 0.8, "right": 0.2})
    assert weight_shares(np.array([0.0, -0.2]), soles, None) == {"left": 0.0, "right": 1.0}
    assert weight_shares(np.array([0.0, -0.2]), soles, "left") == {"left": 1.0}


def test_the_swing_sole_lands_on_its_target_at_the_descent_asked():
    """Height 0 at lift-off and landing, vertical slope 0 at lift-off and -descent [m per unit of
    swing] at landing (finite differences, to their truncation error); the flat profile's apex."""
    z = lambda s, d: swing_pose(np.zeros(2), 0.0, np.ones(2), 0.0, s, 0.02, d)[0][2]
    eps = 1e-6
    for descent in (0.0, 0.02):
        assert z(0.0, descent) == 0.0 and z(1.0, descent) == pytest.approx(0.0, abs=1e-15)
        assert z(eps, descent) / eps == pytest.approx(0.0, abs=1e-4)
        assert (z(1.0, descent) - z(1.0 - eps, descent)) / eps == pytest.approx(-descent, abs=1e-4)
    assert z(0.5, 0.0) == pytest.approx(0.02)


@pytest.mark.slow
def test_with_both_the_soles_touch_down_on_time_and_on_target():
    """Unpushed, 20 steps of 0.04 m at 0.4 s single support on the robot, with
    ``sim.load_feedforward`` and ``sim.landing_speed = 0.05`` (the defaults, set here so that the
    test keeps them): every touch-down within 15 ms of its schedule and every landing within 3 mm
    of the plan (issue 19's targets), fixed and l1; with neither, the touch-downs are early."""
    both = ["sim.load_feedforward=true", "sim.landing_speed=0.05"]
    neither = ["sim.load_feedforward=false", "sim.landing_speed=0.0"]
    gait = [EnvelopeGait(0.04, 0.0, 0.0, 4)]
    for c in run_envelope(gait, ["fixed", "l1"], overrides=both, n_steps=20, jobs=2, progress=None):
        assert c.outcome == "no_fall", c
        assert abs(c.touchdown_error_max) <= 0.015 and c.landing_error_max <= 0.003, c
    for c in run_envelope(gait, ["fixed"], overrides=neither, n_steps=20, jobs=1, progress=None):
        assert c.outcome == "no_fall" and c.touchdown_error_median < -0.015, c
