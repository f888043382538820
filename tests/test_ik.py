"""Whole-body IK: Jacobians, tracking, limits, unreachable targets, another robot."""

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from walksim.control.ik import IkTargets, IkWeights, WholeBodyIK, lm_damping, log3, merit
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


@pytest.mark.parametrize("lm", [0.0, 10.0])
def test_tracks_a_walking_trajectory_within_limits(nao, lm):
    """Along a walking-like trajectory at 100 Hz, warm-started: CoM and feet within 1 mm, feet and
    torso orientations within 1 mrad, joint limits never exceeded; with and without the
    Levenberg-Marquardt damping (it acts only while a target is missed)."""
    model, q_home = nao
    ik = WholeBodyIK(model, FEET, "torso", q_home, IkWeights(lm_damping=lm))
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


def test_levenberg_marquardt_damping_is_the_weighted_squared_error():
    """mu = damping + lm sum_i w_i e_i^2, and exactly ``damping`` with lm = 0 (the undamped IK)."""
    e, w = np.array([0.01, -0.02, 0.003]), np.array([100.0, 100.0, 30.0])
    assert lm_damping(e, w, 1e-8, 0.0) == 1e-8
    assert lm_damping(e, w, 1e-8, 10.0) == pytest.approx(1e-8 + 10.0 * (100 * 1e-4 + 100 * 4e-4 + 30 * 9e-6), rel=1e-12)


def _sidestep_targets(model, q_home):
    """121 targets at 100 Hz: the CoM moves 0.045 m over the left sole in 0.6 s, then the right
    sole lifts 0.02 m and moves 0.1 m outwards in 0.6 s, flat: beyond what the right leg reaches
    with a flat sole (its ankle roll's bound)."""
    com0, feet0 = _poses(model, q_home)
    for k in range(121):
        right = feet0["r_sole"].copy()
        b = max(0.0, (k - 60) / 60)
        right.translation = right.translation + np.array([0.0, -0.10 * b, 0.02 * min(1.0, 3 * b)])
        com = com0 + np.array([0.0, 0.045 * min(k / 60, 1.0), 0.0])
        yield IkTargets(com, {"l_sole": feet0["l_sole"].copy(), "r_sole": right})


def _sidestep_solutions(model, q_home, lm):
    """Joint solutions (121, nu) [rad] and residuals [m] along ``_sidestep_targets``, warm-started."""
    ik = WholeBodyIK(model, FEET, "torso", q_home, IkWeights(lm_damping=lm))
    q, joints, residuals = q_home.copy(), [], []
    for targets in _sidestep_targets(model, q_home):
        result = ik.solve(q, targets)
        q = result.q
        joints.append(q[7:].copy())
        residuals.append(result.residual)
    return np.array(joints), np.array(residuals)


def test_an_unreachable_target_moving_smoothly_gives_a_smooth_compromise(nao):
    """With the Levenberg-Marquardt damping (lm 10), once the right sole's target is out of reach
    (residual over 1 cm) the solution moves by at most 0.05 rad a tick while the target moves
    1.7 mm a tick (the reachable part of the motion moves the joints by about 0.012 rad a tick):
    no jumps between ticks. Gauss-Newton steps alone (lm 0) jump by over 0.3 rad there: the IK
    chatter that made the stance sole of the 0.08 m + 0.04 m sideways gait hop
    (docs/gait_envelope.md)."""
    model, q_home = nao
    for lm, jumps in ((10.0, False), (0.0, True)):
        joints, residuals = _sidestep_solutions(model, q_home, lm)
        moves = np.abs(np.diff(joints, axis=0)).max(axis=1)  # per tick k -> k + 1
        out_of_reach = np.flatnonzero(residuals[:-1] > 0.01)
        assert out_of_reach.size > 20, residuals.max()
        assert bool(moves[out_of_reach].max() > 0.3) is jumps, (lm, moves[out_of_reach].max())
        if not jumps:
            assert moves[out_of_reach].max() <= 0.05, moves[out_of_reach]


def test_the_line_search_never_raises_the_cost_of_a_solve(nao):
    """With the line search (4 halvings) no solve ends at a higher cost (``merit``: the weighted
    squared task errors and the posture term) than it started from, along the side step whose
    right sole goes out of reach; whole Gauss-Newton steps (0 halvings) do raise it there."""
    model, q_home = nao
    raised = {}
    for halvings in (4, 0):
        ik = WholeBodyIK(model, FEET, "torso", q_home, halvings=halvings)
        q, worst = q_home.copy(), -np.inf
        for targets in _sidestep_targets(model, q_home):
            e, _ = ik._errors(q, targets)
            before = merit(e, ik._task_weights, ik.weights.posture, ik.q_reference, q)
            q = ik.solve(q, targets).q
            e, _ = ik._errors(q, targets)
            worst = max(worst, merit(e, ik._task_weights, ik.weights.posture, ik.q_reference, q) - before)
        raised[halvings] = worst
    assert raised[4] <= 1e-12 and raised[0] > 1e-6, raised  # (1e-12: the compiled and Pinocchio kinematics round apart)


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
