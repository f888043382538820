"""The closed loop on the real MuJoCo plant: walking, determinism, the result's fields."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import mujoco

from walksim import Observer, simulate
from walksim.plants.robot import Robot
from walksim.plants.sensing import convex_hull, polygon_margin, sense_soles
from walksim.scenario import load_scenario
from walksim.resources import scenarios_dir

SCENARIOS = scenarios_dir()  # the shipped ones: the tests also run against the installed wheel


@pytest.mark.parametrize("formulation", ["fixed", "l2", "l1", "linf"])
def test_walks_forward_without_a_fall(formulation):
    """6 s of forward walking on the MuJoCo robot: no fall, the robot advances, no MPC failure,
    every landed step is within 2 cm of where the controller put it, and l1 and linf, whose
    footstep QP starts from the measured state, move no step (1e-9 m: the measured errors stay
    inside their dead zone)."""
    scenario = load_scenario(SCENARIOS / "walk_forward.toml", ["duration=6.0"])
    result = simulate(scenario, formulation)
    assert not result.fell, result.fall_reason
    assert result.distance > 0.25
    assert result.mpc.failures == 0
    assert len(result.footsteps) >= 7
    if formulation in ("l1", "linf"):
        assert result.max_foot_deviation < 1e-9
    half_swing = 0.5 * scenario.gait.ss_samples * scenario.lipm.T
    for step in result.footsteps:
        assert np.hypot(step.actual[0] - step.planned[0], step.actual[1] - step.planned[1]) < 0.02
        # A touch-down is detected in the second half of the swing at the earliest.
        assert step.scheduled_time - half_swing - 1e-9 <= step.touchdown_time <= step.scheduled_time + 1e-9


def test_push_lateral_fixed_falls_and_the_adapted_steps_recover():
    """push_lateral (3.2 N s at mid single support, towards the swing foot): `fixed` falls after
    the push, with its reason; l1 and linf put the swing step further out than its reference (it
    lands further out than fixed's), recover, and bring the later steps back exactly onto their
    reference (1e-9 m)."""
    scenario = load_scenario(SCENARIOS / "push_lateral.toml")
    push = scenario.pushes[0]
    fixed = simulate(scenario, "fixed")
    assert fixed.fell and fixed.fall_time > push.start and fixed.fall_reason
    landed_fixed = {s.index: s for s in fixed.footsteps}
    swing = scenario.raw["pushes"][0]["step"] + 1  # the push acts in that step's single support
    assert swing in landed_fixed
    for formulation in ("l1", "linf"):
        result = simulate(scenario, formulation)
        assert not result.fell, (formulation, result.fall_reason)
        step = next(s for s in result.footsteps if s.index == swing)
        assert step.planned[1] - step.reference[1] > 0.01, (formulation, step)
        assert step.actual[1] > landed_fixed[swing].actual[1] + 0.005, (formulation, step)
        assert result.final_foot_deviation < 1e-9, formulation


@pytest.mark.slow
def test_push_beyond_the_fixed_limit_makes_fixed_fall():
    """A 4.6 N s lateral push at mid single support (beyond the 2.94-3.62 N s that the formulations
    survive, scripts/push_limits.py) makes `fixed` fall after the push, with its reason and time."""
    scenario = load_scenario(SCENARIOS / "push_lateral_strong.toml")
    result = simulate(scenario, "fixed")
    assert result.fell and result.fall_time > scenario.pushes[0].start
    assert result.fall_reason


def _same_footsteps(a, b, tol=1e-9):
    """Footsteps equal to ``tol`` metres (the last bits may differ between processes: SIMD
    reductions in the linear algebra depend on memory alignment, which address-space
    randomisation varies; measured at most 7e-11 m over 16 runs)."""
    assert [s["index"] for s in a] == [s["index"] for s in b]
    for s, t in zip(a, b):
        for key in ("reference", "planned", "actual"):
            assert np.allclose(s[key], t[key], atol=tol, rtol=0), (s, t)
    return True


def test_same_scenario_twice_gives_identical_footsteps(tmp_path):
    """Two runs of the same scenario (two processes) give the same outcome and the same
    footsteps (to 1e-9 m)."""
    outs = []
    for i in range(2):
        out = tmp_path / f"r{i}.json"
        subprocess.run([sys.executable, "-m", "walksim", "run", str(SCENARIOS / "push_lateral.toml"),
                        "--formulation", "l1", "--set", "duration=3.0", "--json", str(out)], capture_output=True)
        outs.append(json.loads(out.read_text()))
    assert _same_footsteps(outs[0]["footsteps"], outs[1]["footsteps"])
    assert outs[0]["fell"] == outs[1]["fell"] and outs[0]["fall_time"] == outs[1]["fall_time"]
    for key in ("distance", "zmp_margin_min", "ik", "realtime_factor"):
        assert key in outs[0]
    assert outs[0]["ik"]["solve_us_median"] > 0
    # The loop after the first tick (which loads the model and the kernels) runs faster than the
    # whole run on average; both are simulated over wall seconds.
    timing = outs[0]["timing"]
    assert 0 < timing["setup_s"] < outs[0]["wall_time"]
    assert timing["loop_realtime_factor"] > outs[0]["realtime_factor"]


def test_sole_sensing_standing():
    """Standing still on both soles: the decoded normal forces equal mj_contactForce's (1e-9 N),
    they carry the weight (the soles are the only contacts; 1 %), and the ZMP lies inside the
    hull of the two soles, which contains every contact point."""
    robot = Robot.load("nao_scale")
    model = robot.mj_model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    data.ctrl[:] = data.qpos[robot.mj_qpos_index]
    for _ in range(500):
        mujoco.mj_step(model, data)
    soles = {side: model.geom(f"{side[0]}_sole").id for side in ("left", "right")}
    sensed = sense_soles(model, data, soles)
    expected = dict.fromkeys(soles, 0.0)
    wrench = np.zeros(6)
    for i in range(data.ncon):
        contact = data.contact[i]
        mujoco.mj_contactForce(model, data, i, wrench)
        side = next(s for s, g in soles.items() if g in (contact.geom1, contact.geom2))
        expected[side] += abs(contact.frame.reshape(3, 3)[:, 2] @ wrench[:3])
        assert polygon_margin(contact.pos[:2].copy(), sensed.hull) >= -1e-9
    for side in soles:
        assert sensed.force_by_side[side] == pytest.approx(expected[side], abs=1e-9)
    assert sum(sensed.force_by_side.values()) == pytest.approx(robot.mass * 9.81, rel=0.01)
    assert sensed.margin > 0.0 and sensed.margin == pytest.approx(polygon_margin(sensed.zmp, sensed.hull))


def test_polygon_margin_signed_distance():
    """The ZMP margin is the signed distance to the support polygon (inside > 0)."""
    hull = convex_hull(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5]]))
    assert len(hull) == 4
    assert polygon_margin(np.array([0.5, 0.2]), hull) == pytest.approx(0.2)
    assert polygon_margin(np.array([2.0, 0.5]), hull) == pytest.approx(-1.0)
    assert polygon_margin(np.array([2.0, 2.0]), hull) == pytest.approx(-np.sqrt(2))


@pytest.mark.slow
def test_check_regression_of_every_scenario(tmp_path):
    """`walksim check scenarios/`: every (scenario, formulation) outcome matches its expectation
    (the fall / no-fall regression that CI keeps), and the table is written as JSON."""
    out = tmp_path / "check.json"
    proc = subprocess.run([sys.executable, "-m", "walksim", "check", str(SCENARIOS), "--json", str(out)],
                          capture_output=True, text=True)
    rows = json.loads(out.read_text())
    assert len(rows) >= 48
    bad = [(r["scenario"], r["formulation"], r["expected"], r["got"], r["detail"]) for r in rows if not r["ok"]]
    assert proc.returncode == 0 and not bad, bad


def test_sweep_writes_its_frontier_and_the_found_impulse_survives(tmp_path):
    """A one-cell sweep: CSV, JSON and PNG are written, the impulse it reports is survived and
    the recording of the smallest impulse that fell is kept."""
    from walksim.app.sweep import survives, run_sweep, write_outputs

    path = str(SCENARIOS / "push_lateral.toml")
    cells = run_sweep(path, ["fixed"], 1, [0.5], 0.1, 0.5, ["duration=4.0"], jobs=1, progress=None, rerun_dir=str(tmp_path))
    assert len(cells) == 1 and cells[0].impulse_max > 0
    assert survives(path, ["duration=4.0"], "fixed", 0.0, 0.5, 0.1, cells[0].impulse_max)
    files = write_outputs(cells, str(tmp_path / "frontier"))
    assert all(Path(f).stat().st_size > 0 for f in files)
    assert list(tmp_path.glob("fixed_0deg_phase0.5_fall.rrd"))


def test_a_sweep_cell_over_several_steps_reports_the_median(monkeypatch):
    """With several steps a cell is searched at each (the push moved to that step) and reports
    the median; steps with the other support foot are refused before anything runs. (A stand-in
    survival function, survived up to 1 + 0.25 step N s, in place of the simulations.)"""
    import walksim.app.sweep as sweep
    from walksim.errors import ScenarioError

    def survives(path, overrides, formulation, direction, phase, duration, impulse, recording=None, seconds=None,
                 observers=()):
        step = int([o for o in overrides if o.startswith("pushes.0.step=")][-1].split("=")[1])
        return impulse <= 1.0 + 0.25 * step

    monkeypatch.setattr(sweep, "survives", survives)  # forked into the worker
    path = str(SCENARIOS / "push_lateral.toml")
    cell = sweep.run_sweep(path, ["l1"], 4, [0.5], 0.1, 0.01, jobs=1, progress=None, steps=[3, 5, 9])[1]
    assert cell.direction_deg == 90.0 and cell.steps == [3, 5, 9]
    np.testing.assert_allclose(cell.impulse_by_step, [1.75, 2.25, 3.25], atol=0.01)
    assert cell.impulse_max == cell.impulse_by_step[1]
    with pytest.raises(ScenarioError, match="step 4 is a left support"):
        sweep.run_sweep(path, ["fixed"], 1, [0.5], 0.1, 0.5, steps=[3, 4], progress=None)


def _controller_in_a_swing():
    """walk_forward's l1 controller, made from the MuJoCo plant's first measurement (standing at
    home), and the swing of step 3: (scenario, robot, controller, step, side, lift-off and
    touch-down times [s])."""
    from walksim.simulate import make_controller, make_plant

    scenario = load_scenario(SCENARIOS / "walk_forward.toml")
    plant = make_plant(scenario)
    ctrl = make_controller(scenario, "l1", plant, plant.reset())
    T, timeline = scenario.lipm.T, ctrl.footholds.timeline
    swing = 3
    lift, land = timeline.liftoff[swing - 2] * T, timeline.touchdown[swing] * T
    return scenario, plant.robot, ctrl, swing, ctrl.footholds.side(swing), lift, land


def test_early_touchdown_holds_the_foot_and_fixes_the_step():
    """A swing sole that carries enough weight in the second half of its swing has landed: the
    controller holds it where it touched and the MPC no longer moves that step; in the first half
    of the swing, or with little force, nothing happens."""
    scenario, robot, ctrl, swing, side, lift, land = _controller_in_a_swing()
    T, pg = scenario.lipm.T, ctrl.pg
    weight = robot.mass * 9.81
    threshold = scenario.sim.touchdown_force
    early, late = lift + 0.3 * (land - lift), lift + 0.7 * (land - lift)
    assert ctrl.early_touchdown(early, {side: weight}) is None
    assert ctrl.early_touchdown(late, {side: 0.5 * threshold * weight}) is None
    assert ctrl.early_touchdown(late, {side: 2 * threshold * weight}) == swing
    k = int(np.floor(late / T))
    touched = np.array([0.15, 0.06, 0.01])
    ctrl.land(swing, touched, late, early=True)
    assert ctrl.early_touchdown(late, {side: weight}) is None  # landed once
    assert pg.touchdown[swing] == k and swing not in pg.window(k).variable_steps
    np.testing.assert_allclose(ctrl.feet_targets(late)[side], [0.15, 0.06, 0.0, 0.01])


def test_a_landed_sole_target_moves_continuously_to_where_it_landed():
    """At touch-down the sole's IK target is what it was commanded (no step in the joint
    targets); it reaches the landed pose, on the floor, after ``sim.touchdown_blend``, along a
    smoothstep (half-way at half the time)."""
    scenario, _, ctrl, swing, side, lift, land = _controller_in_a_swing()
    t0 = lift + 0.7 * (land - lift)
    blend = scenario.sim.touchdown_blend
    assert 0 < blend < land - t0
    commanded = np.array([0.14, 0.05, 0.012, 0.02])
    ctrl.feet_commanded = {side: commanded}
    ctrl.land(swing, np.array([0.15, 0.06, 0.01]), t0, early=True)
    landed = np.array([0.15, 0.06, 0.0, 0.01])
    np.testing.assert_allclose(ctrl.feet_targets(t0)[side], commanded, atol=1e-12)
    np.testing.assert_allclose(ctrl.feet_targets(t0 + blend / 2)[side], (commanded + landed) / 2, atol=1e-12)
    np.testing.assert_allclose(ctrl.feet_targets(t0 + blend)[side], landed, atol=1e-12)
    np.testing.assert_allclose(ctrl.feet_targets(t0 + 2 * blend)[side], landed, atol=1e-12)


def test_a_support_sole_measured_elsewhere_is_relocalised():
    """A landed support sole measured farther than ``sim.support_relocalise`` from where the
    controller has it (it slid, or landed again after a bounce) is moved there for the MPC (its
    ZMP box) and for the IK (its target, reached after ``sim.touchdown_blend``); closer than that,
    nothing changes, and nor does a sole that carries less than ``sim.touchdown_force``. The
    footstep record keeps the pose measured at touch-down and says how far the sole moved
    (`slid`)."""
    scenario, _, ctrl, swing, _, lift, land = _controller_in_a_swing()
    pg, T = ctrl.pg, scenario.lipm.T
    support = swing - 1
    side = pg.steps[support].side
    t = lift + 0.5 * (land - lift)
    k = int(np.floor(t / T))
    assert ctrl.support_steps(t) == []  # nothing has landed yet
    landed = np.r_[ctrl.footholds.to_world(pg.steps[support].position_in_world), pg.steps[support].yaw]
    ctrl.land(support, landed, lift - 0.2)
    assert ctrl.support_steps(t) == [support]
    tol = scenario.sim.support_relocalise
    centre_before = pg.window(k).centre[0].copy()

    assert not ctrl.relocalise(support, landed + [0.5 * tol, 0.0, 0.0], t)
    np.testing.assert_array_equal(ctrl.footholds.landed_pose[support], landed)

    moved = landed + [0.0, 3 * tol, 0.01]
    commanded = np.r_[landed[:2], 0.0, landed[2]]
    ctrl.feet_commanded = {side: commanded}
    light = {side: 0.9 * ctrl.touchdown_force}  # a sole that does not carry the weight is not re-localised
    assert ctrl.relocalise_supports(t, light, {side: moved}) == []
    np.testing.assert_array_equal(ctrl.footholds.landed_pose[support], landed)
    assert ctrl.relocalise_supports(t, {side: ctrl.touchdown_force}, {side: moved}) == [support]
    np.testing.assert_allclose(pg.planned[support], ctrl.footholds.from_world(moved[:2]), atol=1e-12)
    np.testing.assert_allclose(pg.window(k).centre[0] - centre_before, moved[:2] - landed[:2], atol=1e-12)
    blend = scenario.sim.touchdown_blend
    np.testing.assert_allclose(ctrl.feet_targets(t)[side], commanded, atol=1e-12)  # no jump
    np.testing.assert_allclose(ctrl.feet_targets(t + blend)[side], [moved[0], moved[1], 0.0, moved[2]], atol=1e-12)
    np.testing.assert_array_equal(ctrl.footholds.touchdown_pose[support], landed)
    records = ctrl.footholds.records(int(pg.timeline.touchdown[support]))
    record = next(r for r in records if r.index == support)
    np.testing.assert_allclose(record.actual, landed, atol=1e-12)
    assert record.slid == pytest.approx(3 * tol, abs=1e-12)


class _PhysicsSteps:
    """Stands in for the ``mujoco`` module inside ``walksim.plants.mujoco_plant``: every ``mj_step`` runs
    one physics step at a time and records, before it, the actuator commands (nu,) [rad] and,
    after it, the ZMP (2,) in the world [m] and whether one sole only carries the robot."""

    def __init__(self):
        self.ctrl, self.zmp, self.single_support = [], [], []

    def __getattr__(self, name):
        return getattr(mujoco, name)

    def mj_step(self, model, data, nstep=1):
        soles = {"left": model.geom("l_sole").id, "right": model.geom("r_sole").id}
        for _ in range(nstep):
            self.ctrl.append(data.ctrl.copy())
            mujoco.mj_step(model, data)
            sensed = sense_soles(model, data, soles)
            self.zmp.append(sensed.zmp if sensed.zmp is not None else np.full(2, np.nan))
            self.single_support.append(min(sensed.force_by_side.values()) == 0.0)


class _Ticks(Observer):
    """An observer keeping each tick's command and the plant's servo lead (nu,) [s]."""

    def __init__(self):
        self.outputs = []

    def start(self, scenario, plant, controller):
        self.servo_lead = plant.servo_lead
        self.compliance = plant.compliance

    def tick(self, record):
        self.outputs.append(record.command)


def _walk_physics_steps(monkeypatch, overrides):
    """1.5 s of walk_forward with l1, physics step by physics step: (_PhysicsSteps, _Ticks, scenario)."""
    import walksim.plants.mujoco_plant as mujoco_plant

    steps, ticks = _PhysicsSteps(), _Ticks()
    monkeypatch.setattr(mujoco_plant, "mujoco", steps)
    scenario = load_scenario(SCENARIOS / "walk_forward.toml", ["duration=1.5", *overrides])
    result = simulate(scenario, "l1", observers=[ticks])
    assert not result.fell, result.fall_reason
    return steps, ticks, scenario


def test_actuator_commands_between_two_ticks(monkeypatch):
    """The joint velocity of a tick is the IK's joint motion over the last re-plan interval; the
    actuator commands are the IK's joint targets plus the servos' damping lead on that velocity
    and the load feed-forward's torque over kp (``sim.load_feedforward``), and between two ticks
    they move on at it, physics step by physics step (``sim.command_ramp``; false: held)."""
    for ramp in (1.0, 0.0):
        steps, ticks, scenario = _walk_physics_steps(monkeypatch, [f"sim.command_ramp={'true' if ramp else 'false'}"])
        window = int(round(scenario.sim.control_rate / scenario.sim.replan_rate))
        period = 1.0 / scenario.sim.control_rate
        substeps = len(steps.ctrl) // len(ticks.outputs)
        dt = period / substeps
        targets = np.array([out.joint_targets for out in ticks.outputs])
        for n in range(window, len(ticks.outputs)):
            out = ticks.outputs[n]
            np.testing.assert_allclose(out.joint_velocities, (targets[n] - targets[n - window]) / (window * period),
                                       atol=1e-9)
            for j in range(substeps):
                actuator_targets = out.joint_targets + ticks.servo_lead * out.joint_velocities
                if out.joint_torques is not None:
                    actuator_targets = actuator_targets + ticks.compliance * out.joint_torques
                np.testing.assert_allclose(steps.ctrl[n * substeps + j],
                                           actuator_targets + ramp * j * dt * out.joint_velocities, atol=1e-12)


def test_command_ramp_smooths_the_measured_zmp(monkeypatch):
    """Held for a control period, the commands step at each tick and the ZMP measured at every
    physics step jumps with them; ramped, its deviation from its own 20 ms moving average in
    single support (rms over x and y) is less than half of that."""

    def chatter(ramp):
        steps, _, scenario = _walk_physics_steps(monkeypatch, [f"sim.command_ramp={ramp}"])  # false / true
        zmp, single = np.array(steps.zmp), np.array(steps.single_support)
        n = int(round(0.02 / Robot.load(scenario.model).mj_model.opt.timestep))
        mean = np.array([np.convolve(zmp[:, a], np.ones(n) / n, mode="same") for a in range(2)]).T
        keep = single & np.isfinite(zmp).all(axis=1)
        keep[:n] = keep[-n:] = False  # the moving average is whole only n steps in
        # ... and only where its whole window is in single support
        keep &= np.convolve(single.astype(float), np.ones(n), mode="same") == n
        return float(np.sqrt(np.mean(np.sum((zmp - mean)[keep] ** 2, axis=1))))

    held, ramped = chatter("false"), chatter("true")
    assert ramped < 0.5 * held, (ramped, held)


def _correction_controller(sets):
    """A controller of walk_forward with ``sets``, its swing step on the left, and a plan state
    (3, 2) whose capture point is the measured one (the gate's weight 1)."""
    from walksim.simulate import make_controller, make_plant

    scenario = load_scenario(SCENARIOS / "walk_forward.toml", sets)
    plant = make_plant(scenario)
    ctrl = make_controller(scenario, "fixed", plant, plant.reset())
    swing = next(m for m in range(2, len(ctrl.footholds.steps)) if ctrl.footholds.side(m) == "left")
    omega = np.sqrt(ctrl.lipm.gravity / ctrl.lipm.com_height)
    planned = np.zeros((3, 2))
    planned[0] = ctrl.footholds.from_world(ctrl.com_measured[:2]) + ctrl.com_velocity_measured[:2] / omega
    return plant, ctrl, swing, planned


@pytest.mark.parametrize("roll", [0.0, 0.02])
def test_the_swing_target_moves_against_the_trunk_error(roll):
    """With ``sim.swing_trunk_correction = "full"``, a measured trunk displaced by a rigid motion E
    of the IK's (joints at the IK's targets) moves the swing sole's target to where E's inverse
    would put the sole: translation by sole - E sole, rotation by E's inverse; with the trunk where
    the IK has it, or the correction off, the target is unchanged. ``sim.swing_leg_correction`` g
    adds g times the swing leg's own height error (joints at targets minus measured)."""
    import pinocchio as pin
    from walksim.simulate import make_controller, make_plant

    plant, ctrl, swing, planned = _correction_controller(["sim.swing_trunk_correction=full", "sim.swing_leg_correction=0.5"])
    model, data = plant.robot.pin_model, ctrl.data
    side = "left"
    frame = ctrl.sole_frame_ids[side]
    target = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, 0.1), np.array([0.05, 0.05, 0.01]))
    ctrl.q_measured = ctrl.q_ik.copy()
    same = ctrl.swing_correction(swing, target, planned)
    assert same.isApprox(target, 1e-12)

    error = pin.SE3(pin.rpy.rpyToMatrix(roll, 0.0, 0.0), np.array([0.001, -0.002, -0.003]))
    base = pin.XYZQUATToSE3(ctrl.q_ik[:7])
    ctrl.q_measured = ctrl.q_ik.copy()
    ctrl.q_measured[:7] = pin.SE3ToXYZQUAT(error * base)
    pin.framesForwardKinematics(model, data, ctrl.q_ik)
    sole = data.oMf[frame].copy()
    moved = ctrl.swing_correction(swing, target, planned)
    np.testing.assert_allclose(moved.translation, target.translation + sole.translation - (error * sole).translation,
                               atol=1e-12)
    np.testing.assert_allclose(moved.rotation, error.rotation.T @ target.rotation, atol=1e-12)

    knee = plant.robot.joint_names.index(f"{side[0]}_knee")
    ctrl.q_measured = ctrl.q_ik.copy()
    ctrl.q_measured[plant.robot.pin_q_index[knee]] += 0.01
    pin.framesForwardKinematics(model, data, ctrl.q_ik)
    at_targets = data.oMf[frame].translation[2]
    pin.framesForwardKinematics(model, data, ctrl.q_measured)
    measured = data.oMf[frame].translation[2]
    leg = ctrl.swing_correction(swing, target, planned)
    np.testing.assert_allclose(leg.translation, target.translation + [0, 0, 0.5 * (at_targets - measured)], atol=1e-12)

    off = load_scenario(SCENARIOS / "walk_forward.toml", ["sim.swing_trunk_correction=off"])
    ctrl_off = make_controller(off, "fixed", make_plant(off), make_plant(off).reset())
    ctrl_off.q_measured = ctrl.q_measured
    assert ctrl_off.swing_correction(swing, target, planned).isApprox(target, 1e-12)


def test_the_sagittal_trunk_correction_is_the_full_one_without_roll_or_sideways():
    """``sim.swing_trunk_correction = "sagittal"``: a trunk error in the heading's sagittal plane
    (pitch about the base's y, displacement forwards and up) moves the target as ``full`` does;
    a roll about the base's x or a sideways displacement alone leaves it where it was."""
    import pinocchio as pin

    _, full, swing, planned = _correction_controller(["sim.swing_trunk_correction=full"])
    _, sagittal, _, _ = _correction_controller(["sim.swing_trunk_correction=sagittal"])
    target = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, 0.1), np.array([0.05, 0.05, 0.01]))
    R_ik = pin.Quaternion(full.q_ik[3:7]).toRotationMatrix()
    yaw = np.arctan2(R_ik[1, 0], R_ik[0, 0])
    forward, lateral = np.array([np.cos(yaw), np.sin(yaw), 0.0]), np.array([-np.sin(yaw), np.cos(yaw), 0.0])

    def measured(rotation_in_base, displacement):
        q = full.q_ik.copy()
        q[:3] += displacement
        q[3:7] = pin.Quaternion(R_ik @ rotation_in_base).coeffs()
        return q

    in_plane = measured(pin.exp3(np.array([0.0, 0.03, 0.0])), 0.004 * forward + [0.0, 0.0, -0.003])
    out_of_plane = measured(pin.exp3(np.array([0.02, 0.0, 0.0])), 0.002 * lateral)
    for q, same_as_full in ((in_plane, True), (out_of_plane, False)):
        full.q_measured, sagittal.q_measured = q, q.copy()
        by_full, by_sagittal = full.swing_correction(swing, target, planned), sagittal.swing_correction(swing, target, planned)
        assert not by_full.isApprox(target, 1e-6)
        assert by_sagittal.isApprox(by_full if same_as_full else target, 1e-12)


def test_the_swing_corrections_fade_once_the_capture_point_leaves_the_plan():
    """The corrections' weight is 1 with the measured capture point within ``sim.swing_correction_gate``
    of the plan's, 0 beyond twice that, linear between, and never rises again within one swing."""
    _, ctrl, swing, planned = _correction_controller(["sim.swing_trunk_correction=sagittal", "sim.swing_correction_gate=0.01"])
    omega = np.sqrt(ctrl.lipm.gravity / ctrl.lipm.com_height)

    def weight(step, capture_point_error):
        moved = planned.copy()
        moved[1, 1] -= capture_point_error * omega  # the plan's capture point moved by the error, sideways
        return ctrl.swing_correction_weight(step, moved)

    assert weight(swing, 0.0) == 1.0
    assert weight(swing, 0.0099) == 1.0
    assert weight(swing, 0.015) == pytest.approx(0.5, abs=1e-9)
    assert weight(swing, 0.0) == pytest.approx(0.5, abs=1e-9)  # held for the rest of this swing
    assert weight(swing, 0.021) == 0.0
    assert weight(swing + 1, 0.0) == 1.0  # the next swing starts afresh
