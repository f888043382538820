"""The compiled IK (``kinematics="compiled"``: ``tree``, ``tree_kernels``, ``ik_kernels.ik_solve``)
against the Pinocchio path: each kinematic quantity and whole solves agree to round-off, on the
shipped NAO and on TALOS (example-robot-data: other joint placements, RX/RY/RZ joints)."""

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from walksim.control import tree_kernels as tk
from walksim.control.ik import IkTargets, IkWeights, WholeBodyIK
from walksim.control.ik_kernels import normal_equations, yaw_rotation
from walksim.control.tree import KinematicTree
from walksim.plants.robot import Robot

# Each quantity is computed as Pinocchio computes it, in its order of operations, so that the two
# agree to the last bit where Pinocchio's Eigen sums as assumed; a build that sums otherwise
# (FMA, other vector widths) differs by round-off: a few ulps of O(1) quantities.
ROUND_OFF = 1e-12


def _nao():
    robot = Robot.load("nao_scale")
    q_home, _ = robot.mujoco_to_pinocchio(robot.home_qpos, np.zeros(robot.mj_model.nv))
    return robot.pin_model, q_home, ["l_sole", "r_sole"], "torso"


def _talos():
    prefix = next(Path(p) for p in sys.path if (Path(p) / "cmeel.prefix").is_dir()) / "cmeel.prefix"
    urdf = prefix / "share" / "example-robot-data" / "robots" / "talos_data" / "robots" / "talos_reduced.urdf"
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    q = pin.neutral(model)
    for side in ("left", "right"):  # bent knees, away from the straight-leg singularity
        for joint, angle in ((3, -0.4), (4, 0.8), (5, -0.4)):
            q[model.joints[model.getJointId(f"leg_{side}_{joint}_joint")].idx_q] = angle
    return model, q, ["left_sole_link", "right_sole_link"], "torso_2_link"


ROBOTS = {"nao": _nao, "talos": _talos}


def _random_configuration(model, q_ref, rng, scale):
    q = pin.integrate(model, q_ref, rng.normal(size=model.nv) * scale)
    q[:3] += rng.normal(size=3)
    return q


@pytest.mark.parametrize("name", ROBOTS)
def test_kinematics_equal_pinocchios(name):
    """At random configurations: joint and frame placements, CoM, world joint Jacobians, CoM
    Jacobian, LOCAL_WORLD_ALIGNED frame Jacobians and integrate (small to large steps) equal
    Pinocchio's to round-off."""
    model, q_ref, feet, torso = ROBOTS[name]()
    frame_ids = [model.getFrameId(f) for f in [*feet, torso]]
    tree = KinematicTree.from_model(model, frame_ids)
    data = model.createData()
    n = model.njoints
    rng = np.random.default_rng(5)
    for _ in range(50):
        q = _random_configuration(model, q_ref, rng, 1.0)
        liMi, oMi = np.zeros((n, 3, 4)), np.zeros((n, 3, 4))
        tk.forward_kinematics(q, tree.joints, tree.placements, liMi, oMi)
        pin.forwardKinematics(model, data, q)
        for i in range(1, n):
            np.testing.assert_allclose(oMi[i], data.oMi[i].homogeneous[:3], rtol=0, atol=ROUND_OFF)
        com = pin.centerOfMass(model, data, pin.KinematicLevel.POSITION, False)
        np.testing.assert_allclose(tk.center_of_mass(tree.joints, tree.inertias, liMi), com, rtol=0, atol=ROUND_OFF)
        J6 = np.zeros((6, model.nv))
        tk.joint_jacobians(tree.joints, oMi, J6)
        pin.computeJointJacobians(model, data)
        np.testing.assert_allclose(J6, data.J, rtol=0, atol=ROUND_OFF)
        Jcom = np.zeros((3, model.nv))
        tk.com_jacobian(tree.joints, tree.inertias, oMi, J6, Jcom)
        np.testing.assert_allclose(Jcom, pin.jacobianCenterOfMass(model, data, False), rtol=0, atol=ROUND_OFF)
        for k, fid in enumerate(frame_ids):
            oMf = np.zeros((3, 4))
            tk.se3_mul(oMi[tree.frame_joints[k]], tree.frame_placements[k], oMf)
            np.testing.assert_allclose(oMf, pin.updateFramePlacement(model, data, fid).homogeneous[:3], rtol=0,
                                       atol=ROUND_OFF)
            J = np.zeros((6, model.nv))
            tk.frame_jacobian(tree.joints, tree.frame_joints[k], oMf, J6, J, 0, False)
            np.testing.assert_allclose(J, pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED), rtol=0,
                                       atol=ROUND_OFF)
        for scale in (0.0, 1e-9, 1e-5, 1e-2, 1.0, 3.0):  # both sides of the exponentials' Taylor branches
            dv = rng.normal(size=model.nv) * scale
            out = np.zeros(model.nq)
            tk.integrate(tree.joints, q, dv, out)
            np.testing.assert_allclose(out, pin.integrate(model, q, dv), rtol=0, atol=ROUND_OFF)


def _walking_targets(com0, feet0, names, t):
    """CoM sway and the first foot stepping 4 cm ahead with a pitch and a yaw, t in [0, 1] s."""
    com = com0 + np.array([0.02 * t, 0.03 * np.sin(2 * np.pi * t), -0.005 * np.sin(np.pi * t)])
    feet = {f: p.copy() for f, p in feet0.items()}
    phase = np.clip((t - 0.2) / 0.6, 0.0, 1.0)
    swing = feet[names[0]]
    swing.translation = swing.translation + np.array([0.04 * phase, 0.0, 0.02 * np.sin(np.pi * phase)])
    swing.rotation = pin.rpy.rpyToMatrix(0.0, 0.1 * np.sin(np.pi * phase), 0.05 * phase) @ swing.rotation
    return IkTargets(com, feet, pin.rpy.rpyToMatrix(0.0, 0.0, 0.02 * t))


def _assert_same_result(a, b):
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=ROUND_OFF)
    assert a.iterations == b.iterations and a.converged == b.converged
    for key in ("com_error", "foot_position_error", "foot_orientation_error", "torso_error"):
        assert getattr(a, key) == pytest.approx(getattr(b, key), rel=0, abs=ROUND_OFF), key


@pytest.mark.parametrize("lm", [0.0, 10.0])
@pytest.mark.parametrize("name", ROBOTS)
def test_solves_equal_the_pinocchio_paths(name, lm):
    """Whole solves: warm-started along a walking trajectory (the compiled solve then reuses its last
    kinematics), then from random configurations (it recomputes them) and towards an unreachable
    target (iterations at the cap, bounds active): the same q, residuals and iterations, with and
    without the Levenberg-Marquardt damping."""
    model, q_ref, feet, torso = ROBOTS[name]()
    weights = IkWeights(lm_damping=lm)
    compiled = WholeBodyIK(model, feet, torso, q_ref, weights)
    reference = WholeBodyIK(model, feet, torso, q_ref, weights, kinematics="pinocchio")
    assert compiled.kinematics == "compiled" and reference.kinematics == "pinocchio"
    data = model.createData()
    pin.framesForwardKinematics(model, data, q_ref)
    com0 = pin.centerOfMass(model, data, q_ref)
    feet0 = {f: data.oMf[model.getFrameId(f)].copy() for f in feet}
    q_a = q_b = q_ref.copy()
    for k in range(60):
        targets = _walking_targets(com0, feet0, feet, k / 60)
        a, b = compiled.solve(q_a, targets), reference.solve(q_b, targets)
        _assert_same_result(a, b)
        q_a, q_b = a.q, b.q
    rng = np.random.default_rng(2)
    for _ in range(20):
        q = _random_configuration(model, q_ref, rng, 0.2)
        q[7:] = np.clip(q[7:], model.lowerPositionLimit[7:], model.upperPositionLimit[7:])
        targets = _walking_targets(com0, feet0, feet, rng.uniform())
        _assert_same_result(compiled.solve(q, targets), reference.solve(q, targets))
    far = _walking_targets(com0, feet0, feet, 0.5)
    far.feet[feet[0]].translation = far.feet[feet[0]].translation + np.array([0.5, 0.0, 0.0])
    for ik in (compiled, reference):
        ik.max_iterations = 12
    a, b = compiled.solve(q_ref, far), reference.solve(q_ref, far)
    _assert_same_result(a, b)
    assert a.iterations == 12 and not a.converged


def test_yaw_rotation_is_pinocchios_rpy_to_matrix_to_the_bit():
    """``ik_kernels.yaw_rotation`` equals ``pin.rpy.rpyToMatrix(0, 0, yaw)`` bit for bit, zeros'
    signs included, over yaws of every size and sign (the IK's flat-sole targets rely on it)."""
    rng = np.random.default_rng(7)
    yaws = np.concatenate([rng.uniform(-10.0, 10.0, 4000), rng.normal(0.0, 1e-3, 500), rng.uniform(-1e4, 1e4, 500),
                           [0.0, -0.0, np.pi, -np.pi, 2 * np.pi, -2 * np.pi, 1e-300, -1e-300, 5e-324]])
    out = np.zeros((3, 3))
    for yaw in yaws:
        yaw_rotation(float(yaw), out)
        assert out.tobytes() == pin.rpy.rpyToMatrix(0.0, 0.0, float(yaw)).tobytes(), yaw


def walking_poses(com0, poses0, t):
    """At t in [0, 1]: the CoM (3,) [m] swaying from com0, the soles' (x, y, z, yaw) poses (n, 4)
    from poses0, the first lifting 0.02 m and moving 0.04 m ahead, each yawing, and the torso's yaw
    [rad] between them."""
    com = com0 + np.array([0.02 * t, 0.03 * np.sin(2 * np.pi * t), -0.005 * np.sin(np.pi * t)])
    poses = np.array([p + np.array([0.04 * t * (n == 0), 0.0, 0.02 * np.sin(np.pi * t) * (n == 0), 0.3 * t - 0.1 * n])
                      for n, p in enumerate(poses0)])
    return com, poses, float(poses[:, 3].sum() / 2)


@pytest.mark.parametrize("kinematics", ["compiled", "pinocchio"])
def test_solve_poses_is_solve_with_the_targets_built(kinematics):
    """``solve_poses`` (flat soles as x, y, z, yaw and a torso yaw) gives what ``solve`` gives with
    the SE3 and rotations built by Pinocchio, to the bit, along a walk of yawing soles."""
    model, q_ref, feet, torso = _nao()
    ik = WholeBodyIK(model, feet, torso, q_ref, kinematics=kinematics)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q_ref)
    com0 = pin.centerOfMass(model, data, q_ref)
    poses0 = [np.r_[data.oMf[model.getFrameId(f)].translation, 0.0] for f in feet]
    q_a = q_b = q_ref.copy()
    for k in range(40):
        com, poses, yaw = walking_poses(com0, poses0, k / 40)
        targets = IkTargets(com, {f: pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, p[3]), p[:3]) for f, p in zip(feet, poses)},
                            pin.rpy.rpyToMatrix(0.0, 0.0, yaw))
        a, b = ik.solve_poses(q_a, com, poses, yaw), ik.solve(q_b, targets)
        assert a.q.tobytes() == b.q.tobytes() and a.iterations == b.iterations
        assert (a.com_error, a.foot_position_error, a.foot_orientation_error, a.torso_error) == \
            (b.com_error, b.foot_position_error, b.foot_orientation_error, b.torso_error)
        q_a, q_b = a.q, b.q


def test_a_wrong_configuration_size_is_refused():
    model, q_home, feet, torso = _nao()
    com, targets = np.zeros(3), {}
    with pytest.raises(ValueError, match="shape"):
        WholeBodyIK(model, feet, torso, q_home).solve(q_home[:-1], IkTargets(com, targets))


def _model_with(joint):
    """A free-flyer root, then ``joint`` carrying the feet and the torso frames."""
    model = pin.Model()
    root = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
    child = model.addJoint(root, joint, pin.SE3(np.eye(3), np.array([0.0, 0.0, -0.1])), "child")
    for j in (root, child):
        model.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())
    for name, j in (("l_sole", child), ("r_sole", child), ("torso", root)):
        model.addFrame(pin.Frame(name, j, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    return model


def test_unsupported_joints_are_refused_with_the_pinocchio_path_named():
    """A joint other than RX/RY/RZ (here unaligned revolute, spherical), or a root that is not a
    free flyer, is refused by the compiled path, naming the joint; the Pinocchio path takes it."""
    for joint in (pin.JointModelRevoluteUnaligned(np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)), pin.JointModelSpherical()):
        model = _model_with(joint)
        q = pin.neutral(model)
        with pytest.raises(ValueError, match=r"'child'.*kinematics='pinocchio'"):
            WholeBodyIK(model, ["l_sole", "r_sole"], "torso", q)
        WholeBodyIK(model, ["l_sole", "r_sole"], "torso", q, kinematics="pinocchio")
    fixed = pin.Model()
    fixed.addJoint(0, pin.JointModelRX(), pin.SE3.Identity(), "hinge")
    for name in ("l_sole", "r_sole", "torso"):
        fixed.addFrame(pin.Frame(name, 1, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    with pytest.raises(ValueError, match="free-flyer root"):
        KinematicTree.from_model(fixed, [1, 2, 3])


def test_the_options_combine_as_documented():
    """proxsuite implies the Pinocchio path (and solves as the box QP does, to the solver's
    tolerance); compiled with proxsuite, or an unknown kinematics, is refused."""
    model, q_home, feet, torso = _nao()
    assert WholeBodyIK(model, feet, torso, q_home, qp_solver="proxsuite").kinematics == "pinocchio"
    with pytest.raises(ValueError, match="box"):
        WholeBodyIK(model, feet, torso, q_home, qp_solver="proxsuite", kinematics="compiled")
    with pytest.raises(ValueError, match="kinematics"):
        WholeBodyIK(model, feet, torso, q_home, kinematics="numpy")
    data = model.createData()
    pin.framesForwardKinematics(model, data, q_home)
    com0 = pin.centerOfMass(model, data, q_home)
    feet0 = {f: data.oMf[model.getFrameId(f)].copy() for f in feet}
    targets = _walking_targets(com0, feet0, feet, 0.5)
    a = WholeBodyIK(model, feet, torso, q_home).solve(q_home, targets)
    b = WholeBodyIK(model, feet, torso, q_home, qp_solver="proxsuite").solve(q_home, targets)
    assert a.converged and b.converged
    np.testing.assert_allclose(a.q, b.q, atol=1e-6)  # proxsuite's eps_abs 1e-9 on the steps' optimality


def test_normal_equations_equal_the_dense_products():
    """The normal equations summed over each row's nonzero columns equal J^T W J + damping and
    posture, -J^T W e - posture (q_ref - q), to round-off relative to the terms' sizes."""
    rng = np.random.default_rng(4)
    n_tasks, nv = 18, 24
    for _ in range(50):
        J = rng.normal(size=(n_tasks, nv)) * (rng.random((n_tasks, nv)) < 0.4)
        e, w = rng.normal(size=n_tasks), rng.uniform(1.0, 100.0, n_tasks)
        q, q_ref = rng.normal(size=nv + 1), rng.normal(size=nv + 1)
        lower, upper = -np.ones(nv - 6) - rng.random(nv - 6), np.ones(nv - 6) + rng.random(nv - 6)
        H, g, lb, ub = np.zeros((nv, nv)), np.zeros(nv), np.full(nv, -np.inf), np.full(nv, np.inf)
        normal_equations(J, e, w, 1e-8, 1e-4, q_ref, q, lower, upper, H, g, lb, ub)
        posture = np.r_[np.zeros(6), np.full(nv - 6, 1e-4)]
        H_dense = J.T @ (w[:, None] * J) + 1e-8 * np.eye(nv) + np.diag(posture)
        g_dense = -J.T @ (w * e) - posture * (q_ref[1:] - q[1:])
        scale = np.abs(J).T @ (w[:, None] * np.abs(J))  # the sum of the terms' magnitudes
        assert np.all(np.abs(H - H_dense) <= 1e-14 * (scale + 1.0))
        np.testing.assert_allclose(g, g_dense, rtol=0, atol=1e-12 * (np.abs(J).T @ (w * np.abs(e))).max())
        np.testing.assert_array_equal(H, H.T)
        np.testing.assert_array_equal(lb[6:], np.minimum(lower - q[7:], 0.0))
        np.testing.assert_array_equal(ub[6:], np.maximum(upper - q[7:], 0.0))
