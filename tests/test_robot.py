"""The NAO-scale MJCF model in MuJoCo and Pinocchio."""


import mujoco
import numpy as np
import pinocchio as pin
import pytest

from walksim.plants.robot import Robot
from walksim.resources import scenarios_dir


@pytest.fixture(scope="module")
def robot():
    return Robot.load("nao_scale")


def test_scene_stands_holding_home_without_warnings(robot):
    """The scene compiles, and 3 s holding `home` raise no MuJoCo warning and the robot stays up."""
    m = robot.mj_model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    mujoco.mj_forward(m, d)
    com0 = d.subtree_com[1].copy()
    for _ in range(int(3.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    assert all(w.number == 0 for w in d.warning), [w.number for w in d.warning]
    z_axis = d.xmat[m.body("torso").id].reshape(3, 3)[:, 2]
    assert np.degrees(np.arccos(z_axis[2])) < 5.0
    assert abs(d.subtree_com[1][2] - com0[2]) < 0.01
    assert np.linalg.norm(d.subtree_com[1][:2] - com0[:2]) < 0.01
    # Only the soles touch the floor.
    floor = m.geom("floor").id
    for c in d.contact[: d.ncon]:
        other = c.geom2 if c.geom1 == floor else c.geom1
        assert m.geom(other).name in ("l_sole", "r_sole")


def test_home_keyframe_is_a_walking_crouch(robot):
    """`home`: CoM at about 0.26 m, soles flat on the floor."""
    m = robot.mj_model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    mujoco.mj_forward(m, d)
    assert abs(d.subtree_com[1][2] - 0.26) < 0.005
    for side in ("l_sole", "r_sole"):
        assert abs(d.site(side).xpos[2]) < 1e-6
        np.testing.assert_allclose(d.site(side).xmat.reshape(3, 3), np.eye(3), atol=1e-9)


def test_every_joint_has_a_named_position_actuator_with_damping(robot):
    m = robot.mj_model
    assert robot.joint_names == [m.actuator(a).name for a in range(m.nu)]
    for name in robot.joint_names:
        j = m.joint(name)
        assert j.armature[0] > 0 and j.damping[0] > 0


def test_mujoco_and_pinocchio_agree(robot):
    """Over seeded random configurations and velocities: total mass, CoM, CoM velocity and sole
    poses agree between the two engines to 1e-9."""
    m = robot.mj_model
    d = mujoco.MjData(m)
    pm = robot.pin_model
    pd = pm.createData()
    assert abs(pin.computeTotalMass(pm) - robot.mass) < 1e-9
    rng = np.random.default_rng(0)
    for _ in range(20):
        qpos = robot.home_qpos.copy()
        qpos[:3] = rng.normal(size=3) * 0.1
        quat = rng.normal(size=4)
        qpos[3:7] = quat / np.linalg.norm(quat)
        lo, hi = robot.joint_lower, robot.joint_upper
        qpos[robot.mj_qpos_index] = rng.uniform(lo, hi)
        qvel = rng.normal(size=m.nv)
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_forward(m, d)
        mj_com_vel = np.zeros(3)
        # CoM velocity in MuJoCo: mass-weighted body CoM velocities.
        for b in range(1, m.nbody):
            vel = np.zeros(6)
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, b, vel, 0)
            lin_origin = vel[3:]
            offset = d.xipos[b] - d.xpos[b]
            mj_com_vel += m.body_mass[b] * (lin_origin + np.cross(vel[:3], offset))
        mj_com_vel /= robot.mass
        q, v = robot.mujoco_to_pinocchio(qpos, qvel)
        pin.centerOfMass(pm, pd, q, v)
        pin.framesForwardKinematics(pm, pd, q)
        np.testing.assert_allclose(pd.com[0], d.subtree_com[1], atol=1e-9)
        np.testing.assert_allclose(pd.vcom[0], mj_com_vel, atol=1e-9)
        for side in ("l_sole", "r_sole"):
            pose = pd.oMf[pm.getFrameId(side)]
            np.testing.assert_allclose(pose.translation, d.site(side).xpos, atol=1e-9)
            np.testing.assert_allclose(pose.rotation, d.site(side).xmat.reshape(3, 3), atol=1e-9)


def test_damping_lead_cancels_the_servo_lag_on_a_ramp(robot):
    """A position servo kp (ctrl - q) on a joint with damping b follows a target moving at speed w
    with a lag (b / kp) w; with the MuJoCo plant's servo lead, ctrl = target + (b / kp) w, the lag
    is gone. Checked on one hinge with the hip roll's damping, armature and gain (no gravity),
    after the transient of its inertia."""
    from walksim.plants.mujoco_plant import MujocoPlant

    model = robot.mj_model
    a = robot.joint_names.index("l_hip_roll")
    dof = model.jnt_dofadr[model.actuator_trnid[a, 0]]
    b, kp, armature = model.dof_damping[dof], model.actuator_gainprm[a, 0], model.dof_armature[dof]
    plant = MujocoPlant(robot, [])
    assert plant.servo_lead[a] == pytest.approx(b / kp, rel=1e-12)
    hinge = mujoco.MjModel.from_xml_string(f"""
      <mujoco><option gravity="0 0 0" timestep="0.001"/>
        <worldbody><body><joint name="j" type="hinge" damping="{b}" armature="{armature}"/>
          <geom type="sphere" size="0.01" mass="1e-6"/></body></worldbody>
        <actuator><position joint="j" kp="{kp}"/></actuator></mujoco>""")
    speed = 1.0  # [rad/s]
    for lead, lag in ((0.0, b / kp * speed), (plant.servo_lead[a], 0.0)):
        data = mujoco.MjData(hinge)
        for i in range(1000):  # 1 s: about 50 time constants b / kp
            data.ctrl[0] = speed * data.time + lead * speed
            mujoco.mj_step(hinge, data)
        assert speed * data.time - data.qpos[0] == pytest.approx(lag, abs=1e-4)


LEFT_LEG, RIGHT_LEG = ("l_thigh", "l_shin", "l_sole"), ("r_thigh", "r_shin", "r_sole")


def _can_touch(m, a: str, b: str) -> bool:
    ga, gb = m.geom(a), m.geom(b)
    return bool((ga.contype[0] & gb.conaffinity[0]) or (gb.contype[0] & ga.conaffinity[0]))


def test_each_leg_collides_with_the_other_and_with_the_floor_not_with_itself(robot):
    """Foot-foot, shin-shin, thigh-thigh and foot-shin pairs across the legs collide; no pair within
    one leg does; every leg geom still touches the floor."""
    m = robot.mj_model
    for a in LEFT_LEG:
        assert _can_touch(m, a, "floor")
        for b in RIGHT_LEG:
            assert _can_touch(m, a, b), (a, b)
    for leg in (LEFT_LEG, RIGHT_LEG):
        for a in leg:
            for b in leg:
                assert not _can_touch(m, a, b), (a, b)


def test_standing_at_step_width_the_legs_do_not_touch_and_a_crossing_leg_does(robot):
    """At `home` (feet 0.10 m apart) the legs are apart (the soles 24 mm); a left hip rolled inward to
    its limit carries the left foot into the right leg, and MuJoCo reports that contact."""
    m = robot.mj_model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    mujoco.mj_forward(m, d)
    leg_ids = {m.geom(n).id for n in LEFT_LEG + RIGHT_LEG}
    assert not [c for c in d.contact[: d.ncon] if c.geom1 in leg_ids and c.geom2 in leg_ids]
    gap = mujoco.mj_geomDistance(m, d, m.geom("l_sole").id, m.geom("r_sole").id, 0.1, None)
    assert gap == pytest.approx(0.024, abs=1e-6)
    d.qpos[m.jnt_qposadr[m.joint("l_hip_roll").id]] = m.jnt_range[m.joint("l_hip_roll").id][0]
    mujoco.mj_forward(m, d)
    pairs = {frozenset((m.geom(c.geom1).name, m.geom(c.geom2).name)) for c in d.contact[: d.ncon]}
    assert any(p <= set(LEFT_LEG + RIGHT_LEG) and len(p & set(LEFT_LEG)) == 1 for p in pairs), pairs


def test_each_load_has_its_own_models_equal_to_a_fresh_compile(tmp_path):
    """``Robot.load`` compiles a folder once per process and hands out copies: each robot's models
    are its own (a change to one reaches no other) and equal a fresh compile of the files, and a
    folder whose file changed is compiled again."""
    import shutil

    from walksim.resources import model_folder, robot_file

    a, b = Robot.load("nao_scale"), Robot.load("nao_scale")
    assert a.mj_model is not b.mj_model and a.pin_model is not b.pin_model
    folder = model_folder("nao_scale")
    fresh_mj = mujoco.MjModel.from_xml_path(str(folder / "scene.xml"))
    fresh_pin = pin.buildModelFromMJCF(str(robot_file(folder)))
    for field in ("body_mass", "body_inertia", "geom_size", "actuator_gainprm", "dof_damping", "qpos0", "key_qpos"):
        assert getattr(a.mj_model, field).tobytes() == getattr(fresh_mj, field).tobytes(), field
    assert a.mj_model.opt.timestep == fresh_mj.opt.timestep and a.joint_names == b.joint_names
    assert a.pin_model == fresh_pin
    a.mj_model.body_mass[1] += 1.0
    assert b.mj_model.body_mass[1] == fresh_mj.body_mass[1] == Robot.load("nao_scale").mj_model.body_mass[1]
    copy = tmp_path / "nao_scale"
    shutil.copytree(folder, copy)
    assert Robot.load(str(copy)).mj_model.opt.timestep == fresh_mj.opt.timestep
    scene = copy / "scene.xml"
    text = scene.read_text()
    assert "<option" not in text  # (the option added below is the edit)
    scene.write_text(text.replace("</mujoco>", '  <option timestep="0.004"/>\n</mujoco>'))
    assert Robot.load(str(copy)).mj_model.opt.timestep == 0.004


def test_a_file_outside_the_folder_that_the_model_includes_is_part_of_its_cache_key(tmp_path):
    """A model folder whose scene.xml includes a file outside it: an edit of that file (of the
    same size) is compiled again, as an edit inside the folder is."""
    import shutil

    from walksim.resources import model_folder

    folder = tmp_path / "robots" / "nao_scale"
    shutil.copytree(model_folder("nao_scale"), folder)
    shared = tmp_path / "shared" / "option.xml"
    shared.parent.mkdir()
    shared.write_text('<mujoco><option timestep="0.002"/></mujoco>\n')
    scene = folder / "scene.xml"
    scene.write_text(scene.read_text().replace("</mujoco>", '  <include file="../../shared/option.xml"/>\n</mujoco>'))
    assert Robot.load(str(folder)).mj_model.opt.timestep == 0.002
    shared.write_text('<mujoco><option timestep="0.004"/></mujoco>\n')
    assert Robot.load(str(folder)).mj_model.opt.timestep == 0.004


def test_the_key_names_the_asset_files_outside_the_folder(tmp_path):
    """Meshes under a <compiler meshdir> outside the folder, a cube texture's faces, an absolute
    path: each named file is stamped (none inside the folder, which _folder_stamp stamps)."""
    from walksim.plants.robot import _outside_stamp

    folder, meshes = tmp_path / "bot", tmp_path / "meshes"
    folder.mkdir()
    meshes.mkdir()
    (meshes / "foot.stl").write_bytes(b"solid")
    (tmp_path / "up.png").write_bytes(b"png")
    (folder / "scene.xml").write_text('<mujoco>\n  <include file="bot.xml"/>\n</mujoco>\n')
    (folder / "bot.xml").write_text(
        '<mujoco>\n  <compiler meshdir="../meshes"/>\n  <asset>\n    <mesh name="foot" file="foot.stl"/>\n'
        f'    <texture type="cube" fileup="{tmp_path / "up.png"}" fileleft=\'left.png\'/>\n  </asset>\n</mujoco>\n')
    stamp = dict(_outside_stamp(folder))
    assert stamp[str(meshes / "foot.stl")] == (5, (meshes / "foot.stl").stat().st_mtime_ns)
    assert stamp[str(tmp_path / "up.png")][0] == 3
    assert stamp[str(meshes / "left.png")] is None  # (a name with no file: a file made there is another model)
    assert not any(path.startswith(str(folder) + "/") for path in stamp)
