"""Whole-body IK: Jacobians, tracking, limits, unreachable targets, another robot."""

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from walksim.control.ik import IkTargets, WholeBodyIK, log3
from walksim.plants.robot import Robot

FEET = ["l_sole", "r_sole"]


@pytest.fixture(scope="module")
def nao():
    robot = Robot.load("nao_scale")
    q_home, _ = robot.mujoco_to_pinocchio(robot.home_qpos, np.zeros(robot.mj_model.nv))
    return robot.pin_model, q_home


def _poses(model, q):
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return pin.centerOfMass(model, data, q), {f: data.oMf[model.getFrameId(f)].copy() for f in FEET}


def test_log3_equals_pinocchio():
    """The compiled log3 of the IK's orientation errors equals Pinocchio's (1e-9 rad), for small,
    generic and near-pi rotations (both signs of the axis)."""
    rng = np.random.default_rng(3)
    for angle in [0.0, 1e-9, 1e-5, 1e-3, 0.3, 1.5, 3.0, np.pi - 1e-3, np.pi - 1e-6, np.pi]:
        for _ in range(20):
            axis = rng.normal(size=3)
            w = angle * axis / np.linalg.norm(axis)
            R = pin.exp3(w)
            expected = pin.log3(R)
            got = log3(R)
            if angle > np.pi - 1e-5:  # w and -w are the same rotation at pi
                assert np.linalg.norm(got) == pytest.approx(np.linalg.norm(expected), abs=1e-9)
                np.testing.assert_allclose(pin.exp3(got), R, atol=1e-9)
            else:
                np.testing.assert_allclose(got, expected, atol=1e-9)


def test_task_jacobians_match_finite_differences(nao):
    """The CoM and sole Jacobians the IK uses equal central finite differences (1e-6)."""
    model, q_home = nao
    ik = WholeBodyIK(model, FEET, "torso", q_home)
    rng = np.random.default_rng(1)
    q = pin.integrate(model, q_home, rng.normal(size=model.nv) * 0.1)
    com, feet = _poses(model, q)
    ik._errors(q, IkTargets(com, feet))
    J = ik._jacobian(q).copy()
    eps = 1e-6
    J_fd = np.zeros((3 + 12, model.nv))
    for i in range(model.nv):
        dv = np.zeros(model.nv)
        dv[i] = eps
        c_p, f_p = _poses(model, pin.integrate(model, q, dv))
        c_m, f_m = _poses(model, pin.integrate(model, q, -dv))
        J_fd[:3, i] = (c_p - c_m) / (2 * eps)
        for n, f in enumerate(FEET):
            J_fd[3 + 6 * n : 6 + 6 * n, i] = (f_p[f].translation - f_m[f].translation) / (2 * eps)
            J_fd[6 + 6 * n : 9 + 6 * n, i] = pin.log3(f_p[f].rotation @ f_m[f].rotation.T) / (2 * eps)
    np.testing.assert_allclose(J[:15], J_fd, atol=1e-6)


def _walking_targets(com0, feet0, t):
    """CoM sway and a left foot lifting and landing 4 cm ahead, over t in [0, 1] s."""
    com = com0 + np.array([0.02 * t, 0.03 * np.sin(2 * np.pi * t), -0.005 * np.sin(np.pi * t)])
    left = feet0["l_sole"].copy()
    phase = np.clip((t - 0.2) / 0.6, 0.0, 1.0)
    left.translation = left.translation + np.array([0.04 * phase, 0.0, 0.02 * np.sin(np.pi * phase)])
    left.rotation = pin.rpy.rpyToMatrix(0.0, 0.1 * np.sin(np.pi * phase), 0.05 * phase)
    return IkTargets(com, {"l_sole": left, "r_sole": feet0["r_sole"].copy()})


def test_tracks_a_walking_trajectory_within_limits(nao):
    """Along a walking-like trajectory at 100 Hz, warm-started: CoM and feet within 1 mm, feet and
    torso orientations within 1 mrad, joint limits never exceeded."""
    model, q_home = nao
    ik = WholeBodyIK(model, FEET, "torso", q_home)
    com0, feet0 = _poses(model, q_home)
    q = q_home.copy()
    for k in range(101):
        result = ik.solve(q, _walking_targets(com0, feet0, k / 100))
        q = result.q
        assert result.com_error < 1e-3 and result.foot_position_error < 1e-3, (k, result)
        assert result.foot_orientation_error < 1e-3 and result.torso_error < 1e-3, (k, result)
        assert np.all(q[7:] >= model.lowerPositionLimit[7:]) and np.all(q[7:] <= model.upperPositionLimit[7:])


@pytest.mark.parametrize("case", ["com_too_low", "foot_too_far"])
def test_unreachable_target_is_met_as_closely_as_limits_allow(nao, case):
    """An unreachable target gives a finite configuration within the limits and a reported
    residual, never NaN."""
    model, q_home = nao
    ik = WholeBodyIK(model, FEET, "torso", q_home, max_iterations=30)
    com0, feet0 = _poses(model, q_home)
    targets = IkTargets(com0.copy(), {f: p.copy() for f, p in feet0.items()})
    if case == "com_too_low":
        targets.com[2] = 0.05
    else:
        targets.feet["l_sole"].translation = feet0["l_sole"].translation + np.array([0.5, 0.0, 0.0])
    result = ik.solve(q_home, targets)
    assert np.all(np.isfinite(result.q))
    assert np.all(result.q[7:] >= model.lowerPositionLimit[7:] - 1e-12)
    assert np.all(result.q[7:] <= model.upperPositionLimit[7:] + 1e-12)
    assert not result.converged and result.residual > 0.01


def _erd_robots():
    prefix = next(Path(p) for p in sys.path if (Path(p) / "cmeel.prefix").is_dir()) / "cmeel.prefix"
    return prefix / "share" / "example-robot-data" / "robots"


def test_ik_runs_on_talos_from_example_robot_data():
    """The IK is not tied to one robot: TALOS (example-robot-data) reaches a lowered, shifted CoM
    with its feet held, to 1 mm."""
    urdf = _erd_robots() / "talos_data" / "robots" / "talos_reduced.urdf"
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    q = pin.neutral(model)
    for side in ("left", "right"):  # bent knees, away from the straight-leg singularity
        q[model.joints[model.getJointId(f"leg_{side}_3_joint")].idx_q] = -0.4
        q[model.joints[model.getJointId(f"leg_{side}_4_joint")].idx_q] = 0.8
        q[model.joints[model.getJointId(f"leg_{side}_5_joint")].idx_q] = -0.4
    feet = ["left_sole_link", "right_sole_link"]
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    com = pin.centerOfMass(model, data, q)
    targets = IkTargets(com + np.array([0.02, 0.03, -0.03]), {f: data.oMf[model.getFrameId(f)].copy() for f in feet})
    ik = WholeBodyIK(model, feet, "torso_2_link", q, max_iterations=30)
    result = ik.solve(q, targets)
    assert result.converged and result.residual < 1e-3, result


def test_the_iteration_cap_bounds_the_iterations_and_reaches_the_controller(nao):
    """``sim.ik_max_iterations`` is the controller's IK cap, and no solve iterates beyond its cap:
    from home towards a foot target 0.3 m away (unreachable) the solve stops at the cap."""
    from walksim.resources import scenarios_dir
    from walksim.scenario import load_scenario
    from walksim.simulate import make_controller, make_plant

    # the shipped scenario: the tests also run against the installed wheel
    scenario = load_scenario(scenarios_dir() / "walk_forward.toml", ["sim.ik_max_iterations=3"])
    plant = make_plant(scenario)
    ik = make_controller(scenario, "l1", plant, plant.reset()).ik
    assert ik.max_iterations == 3 and ik.kinematics == "compiled"  # the controller's IK: the compiled solve
    model, q_home = nao
    com0, feet0 = _poses(model, q_home)
    targets = IkTargets(com0.copy(), {f: p.copy() for f, p in feet0.items()})
    targets.feet["l_sole"].translation = feet0["l_sole"].translation + np.array([0.3, 0.0, 0.0])
    for cap in (1, 3, 12):
        result = WholeBodyIK(model, FEET, "torso", q_home, max_iterations=cap).solve(q_home, targets)
        assert result.iterations == cap and not result.converged
