"""Step timing (``mpc.step_timing``, planning/timing.py): the retimed timeline, the swing's time
warp, the cost that compares timelines, and its outcomes on the ideal plant."""

from pathlib import Path

import numpy as np
import pytest

from walksim.resources import scenarios_dir
from walksim.control.swing import cubic, min_jerk
from walksim.errors import ScenarioError
from walksim.planning.footsteps import DS, SS, Gait, Timeline
from walksim.planning.lipm import Lipm
from walksim.planning.mpc.params import Gains, MpcParams
from walksim.planning.mpc.qp import build_qp
from walksim.planning.pattern_generator import PatternGenerator
from walksim.planning.timing import TimingBounds, peak_slope, plan_cost, swing_fraction
from walksim.scenario import load_scenario
from walksim.simulate import simulate

PAPER = str(scenarios_dir() / "paper.toml")  # the shipped ones: the tests also run against the installed wheel


def _phases(timeline: Timeline) -> list[tuple[int, int, int]]:
    """(kind, step, length) of each run of equal samples."""
    runs = []
    for kind, step in zip(timeline.kind, timeline.step):
        if runs and runs[-1][:2] == (kind, step):
            runs[-1] = (kind, step, runs[-1][2] + 1)
        else:
            runs.append((int(kind), int(step), 1))
    return runs


@pytest.mark.parametrize("shift", [-3, -1, 1, 2])
def test_retimed_moves_one_touchdown_and_every_later_phase(shift):
    """Only the single support on step 3 changes length (by shift); every other phase keeps its
    length; the samples before the end of that single support (kept part) are unchanged; the
    touch-downs of steps 4 on and the lift-offs of steps 3 on move by shift; undoing the shift
    gives the timeline back."""
    timeline = Timeline.build(Gait(n_steps=6), 9, tail_samples=15)
    retimed = timeline.retimed(3, shift)
    before, after = _phases(timeline), _phases(retimed)
    assert len(before) == len(after)
    for (k0, s0, n0), (k1, s1, n1) in zip(before, after):
        assert (k0, s0) == (k1, s1)
        assert n1 == n0 + (shift if (k0, s0) == (SS, 3) else 0)
    end = int(np.flatnonzero((timeline.kind == SS) & (timeline.step == 3))[-1]) + 1 + min(shift, 0)
    assert np.array_equal(retimed.kind[:end], timeline.kind[:end])
    assert np.array_equal(retimed.theta[:end], timeline.theta[:end])
    assert np.array_equal(retimed.touchdown[:4], timeline.touchdown[:4])
    assert np.array_equal(retimed.touchdown[4:], timeline.touchdown[4:] + shift)
    moved = timeline.liftoff >= 0
    moved[:3] = False
    assert np.array_equal(retimed.liftoff[moved], timeline.liftoff[moved] + shift)
    assert np.array_equal(retimed.liftoff[~moved], timeline.liftoff[~moved])
    undone = retimed.retimed(3, -shift)
    for name in ("kind", "step", "theta", "touchdown", "liftoff"):
        assert np.array_equal(getattr(undone, name), getattr(timeline, name))
    # the double supports keep their theta profile
    assert np.array_equal(retimed.theta[retimed.kind == DS][:20], timeline.theta[timeline.kind == DS][:20])


@pytest.mark.parametrize("shift", [-3, -1])
def test_retimed_earlier_keeping_the_later_phases_lengthens_the_double_support_after_it(shift):
    """``keep_later``: the single support on step 3 is -shift samples shorter, the double support
    after it as much longer (its theta rising evenly over its new length from above 0 to below 1,
    as ``Timeline.build`` spreads a double support); step 4 lands shift samples sooner, and every
    other touch-down, every lift-off and every sample from the next single support on is unchanged."""
    timeline = Timeline.build(Gait(n_steps=6), 9, tail_samples=15)
    retimed = timeline.retimed(3, shift, keep_later=True)
    assert len(retimed.kind) == len(timeline.kind)
    before, after = _phases(timeline), _phases(retimed)
    for (k0, s0, n0), (k1, s1, n1) in zip(before, after):
        assert (k0, s0) == (k1, s1)
        assert n1 == n0 + {(SS, 3): shift, (DS, 3): -shift}.get((k0, s0), 0)
    ds = np.flatnonzero((retimed.kind == DS) & (retimed.step == 3))
    length = Gait().ds_samples - shift
    assert len(ds) == length
    assert np.allclose(retimed.theta[ds], np.arange(1, length + 1) / (length + 1), rtol=0, atol=1e-15)
    after_ds = ds[-1] + 1
    for name in ("kind", "step", "theta"):
        assert np.array_equal(getattr(retimed, name)[after_ds:], getattr(timeline, name)[after_ds:])
        assert np.array_equal(getattr(retimed, name)[:ds[0] + shift], getattr(timeline, name)[:ds[0] + shift])
    expected = timeline.touchdown.copy()
    expected[4] += shift
    assert np.array_equal(retimed.touchdown, expected)
    assert np.array_equal(retimed.liftoff, timeline.liftoff)


def test_retiming_earlier_keeping_the_later_phases_moves_that_touchdown_alone():
    """``PatternGenerator.retime(..., keep_later=True)``: the swing still lands (s = 1) at its new
    touch-down, and the footholds' touch-downs of every other step are the ones before."""
    pg = PatternGenerator(Lipm(), MpcParams(step_timing=True), Gains("fixed"), Gait(n_steps=6),
                          timing=TimingBounds(0.2, 2, 0.5, earlier_keeps_later=True))
    T, swing = pg.lipm.T, 3
    t = (pg.timeline.liftoff[swing - 2] + 1.5) * T
    before = pg.footholds.swing_fraction(swing, t)
    touchdown = pg.touchdown.copy()
    pg.retime(swing - 1, -1, t, before, keep_later=True)
    assert pg.footholds.swing_fraction(swing, t) == pytest.approx(before, abs=1e-12)
    assert pg.footholds.swing_fraction(swing, pg.timeline.touchdown[swing] * T) == pytest.approx(1.0, abs=1e-12)
    expected = touchdown.copy()
    expected[swing] -= 1
    assert np.array_equal(pg.touchdown, expected) and np.array_equal(pg.timeline.touchdown, expected)


def test_retimed_refuses_a_single_support_of_no_sample():
    timeline = Timeline.build(Gait(n_steps=4, ss_samples=4), 7, tail_samples=5)
    with pytest.raises(ValueError):
        timeline.retimed(2, -4)


@pytest.mark.parametrize("support, shift", [(3, 1), (3, 0), (7, -1)])
def test_retimed_keeps_the_later_phases_only_for_an_earlier_touchdown_before_a_double_support(support, shift):
    """``keep_later`` with a later (or no) touch-down, or before the final double support (step
    7 of 9: the closing step lands after it), is refused rather than half done."""
    timeline = Timeline.build(Gait(n_steps=6), 9, tail_samples=15)
    with pytest.raises(ValueError, match="keep_later"):
        timeline.retimed(support, shift, keep_later=True)


def test_swing_fraction_continues_from_the_retiming_and_lands_at_the_new_time():
    """Without an anchor s is linear from lift-off (0) to touch-down (1); with one (t0, s0), s is
    s0 at t0 and 1 at the new touch-down, linear between."""
    assert swing_fraction(0.5, 0.4, 0.8) == pytest.approx(0.25, abs=1e-15)
    t0, s0, land = 0.62, 0.55, 0.7
    assert swing_fraction(t0, 0.4, land, (t0, s0)) == pytest.approx(s0, abs=1e-15)
    assert swing_fraction(land, 0.4, land, (t0, s0)) == pytest.approx(1.0, abs=1e-15)
    assert swing_fraction(0.66, 0.4, land, (t0, s0)) == pytest.approx(s0 + (1 - s0) * 0.5, abs=1e-12)


@pytest.mark.parametrize("profile", [min_jerk, cubic])
@pytest.mark.parametrize("s0", [0.0, 0.2, 0.5, 0.7, 0.95, 1.0])
def test_peak_slope_is_the_largest_slope_of_the_rest_of_the_profile(s0, profile):
    s = np.linspace(s0, 1.0, 20001)
    h = 1e-6
    slope = (np.array([profile(x + h) for x in s]) - np.array([profile(x - h) for x in s])) / (2 * h)
    inside = (s > h) & (s < 1 - h)
    expected = slope[inside].max() if inside.any() else 0.0
    assert peak_slope(profile.__name__, s0) == pytest.approx(expected, abs=1e-6)


@pytest.mark.parametrize("formulation", ["fixed", "l2"])
def test_plan_cost_is_the_objective_14_with_its_footstep_penalty(formulation):
    """On a window of the paper's gait, from a pushed state: ``plan_cost`` of the QP's solution
    equals the cost (14) evaluated from the plan's jerks, CoM velocities and ZMP against the
    window's reference, plus mu / 2 |dF|^2 for l2, to 1e-9 relative."""
    lipm, params = Lipm(), MpcParams()
    gains = Gains.paper(formulation)
    pg = PatternGenerator(lipm, params, gains, Gait(n_steps=8))
    k = 6  # single support on step 1
    state = np.array([[0.0, -0.01], [0.05, 0.3], [0.0, 0.0]])
    window = pg.window(k)
    objective = pg.objective_for(None)
    qp = build_qp(window, objective, state, gains)
    solution = pg.solver.solve(qp, None)
    assert solution.found
    zmp = (qp.Z_map @ solution.x + qp.Z_offset).reshape(-1, 2)
    jerks = objective.jerks_from_zmp(state, zmp)
    velocity = lipm.P_vs @ state + lipm.P_vu @ jerks
    expected = (0.5 * params.gamma * np.sum(jerks ** 2) + 0.5 * params.alpha * np.sum(velocity ** 2)
                + 0.5 * params.beta * np.sum((zmp - window.zmp_ref) ** 2))
    if formulation == "l2":
        expected += 0.5 * gains.mu * np.sum((qp.dF_map @ solution.x) ** 2)
    assert plan_cost(qp, solution.x, window.zmp_ref, objective, state) == pytest.approx(expected, rel=1e-9)


def _simulate(scenario, formulation: str, push: bool):
    """(result, the controller's pattern generator) of a run."""
    captured = {}

    class Keep:
        def start(self, scenario, plant, controller):
            captured["controller"] = controller

        def __getattr__(self, name):
            return lambda *args, **kwargs: None

    result = simulate(scenario, formulation, observers=[Keep()], push=push)
    return result, captured["controller"].pg


def _run(impulse: float, phase: float, formulation: str, timing: bool, earlier: str = "shift"):
    scenario = load_scenario(PAPER, [f"pushes.0.force=[0.0, {impulse / 0.1}, 0.0]", f"pushes.0.phase={phase}",
                                     f"mpc.step_timing={'true' if timing else 'false'}", f"mpc.timing_earlier={earlier}"])
    return _simulate(scenario, formulation, impulse > 0)


@pytest.mark.parametrize("formulation", ["fixed", "l1"])
def test_unpushed_walking_keeps_the_nominal_timing_and_its_plan(formulation):
    """On the ideal plant without a push every timing decision keeps the nominal touch-down, and
    the run's footsteps are those of the run without step timing (to the last bit)."""
    with_timing, pg = _run(0.0, 0.25, formulation, True)
    without, _ = _run(0.0, 0.25, formulation, False)
    assert pg.timing_choices and all(c.shift == 0 for c in pg.timing_choices)
    assert not with_timing.fell and with_timing.mpc.failures == 0
    assert [s.planned for s in with_timing.footsteps] == [s.planned for s in without.footsteps]
    assert [s.scheduled_time for s in with_timing.footsteps] == [s.scheduled_time for s in without.footsteps]


@pytest.mark.parametrize("earlier", ["shift", "double_support"])
@pytest.mark.parametrize("formulation, impulse", [("fixed", 0.4), ("l1", 0.8)])
def test_timing_absorbs_a_push_that_the_same_formulation_cannot_without_it(formulation, impulse, earlier):
    """The paper's +y push at 0.25 of the first right single support, between the limit of the
    formulation without timing and with it (on a 0.05 N s grid, scripts/lipm_push_limits.py with
    and without --set mpc.step_timing=true: fixed survives 0.20 and falls at 0.25 without, survives
    0.80 with; l1 0.60 and 0.65 without, 1.45 with; with --set mpc.timing_earlier=double_support
    as well, 0.65 and 1.25): without timing it falls, with it it walks on, and every chosen
    touch-down is within the bounds."""
    without, _ = _run(impulse, 0.25, formulation, False)
    assert without.fell
    result, pg = _run(impulse, 0.25, formulation, True, earlier)
    assert not result.fell, result.fall_reason
    moved = [c for c in pg.timing_choices if c.shift]
    assert moved and any(c.shift < 0 for c in moved)  # it stepped sooner
    bounds, T, ss = pg.timing, pg.lipm.T, pg.gait.ss_samples
    for c in moved:
        taken = next(x for x in c.candidates if x.shift == c.shift)
        assert taken.feasible and taken.found and taken.touchdown_sample >= c.k + 1
    # the single supports that were walked
    for step in range(1, len(pg.steps) - 2):
        length = int(np.count_nonzero((pg.timeline.kind == SS) & (pg.timeline.step == step)))
        assert length * T >= bounds.min_single_support - 1e-9
        assert abs(length - ss) <= bounds.max_shift
    assert result.mpc.failures == 0


def test_retiming_carries_the_swing_on_from_where_it_was():
    """After ``PatternGenerator.retime`` at time t the swing fraction at t is the one before (the
    sole's target does not jump), the swing lands (s = 1) at the new touch-down, the footholds hold
    the retimed timeline and the later touch-downs moved by the shift."""
    pg = PatternGenerator(Lipm(), MpcParams(step_timing=True), Gains("fixed"), Gait(n_steps=6),
                          timing=TimingBounds(0.2, 2, 0.5))
    T, swing = pg.lipm.T, 3
    t = (pg.timeline.liftoff[swing - 2] + 1.5) * T
    before = pg.footholds.swing_fraction(swing, t)
    touchdown = pg.touchdown.copy()
    pg.retime(swing - 1, -1, t, before)
    assert pg.footholds.swing_fraction(swing, t) == pytest.approx(before, abs=1e-12)
    assert pg.footholds.swing_fraction(swing, pg.timeline.touchdown[swing] * T) == pytest.approx(1.0, abs=1e-12)
    assert pg.footholds.timeline is pg.timeline
    assert np.array_equal(pg.touchdown[swing:], touchdown[swing:] - 1)
    assert np.array_equal(pg.touchdown[:swing], touchdown[:swing])


@pytest.mark.parametrize("override", ["mpc.timing_hysteresis=1.5", "mpc.min_single_support=0", "mpc.max_timing_shift=-1",
                                      "mpc.step_timing=3", "mpc.timing_earlier=later"])
def test_bad_timing_keys_are_refused(override):
    with pytest.raises(ScenarioError, match="mpc"):
        load_scenario(PAPER, [override])


def test_unpushed_robot_walking_keeps_the_nominal_timing():
    """On the robot (push_lateral's gait, 4 s, fixed) without a push no re-timing is taken, no
    candidate QP fails, and every candidate taken into account respects the sole speed bound or
    is the present timing."""
    scenario = load_scenario(str(Path(PAPER).with_name("push_lateral.toml")), ["mpc.step_timing=true", "duration=4.0"])
    result, pg = _simulate(scenario, "fixed", False)
    assert not result.fell and result.mpc.failures == 0
    assert pg.timing_choices and all(c.shift == 0 for c in pg.timing_choices)
    for c in pg.timing_choices:
        for x in c.candidates:
            assert not x.feasible or x.shift == 0 or x.sole_speed <= pg.timing.sole_speed


def test_swing_sole_speed_is_the_slowest_hip_servo_no_load_speed_times_its_lever():
    """The bound equals, for the slowest of both hips' roll and pitch joints, forcerange / damping
    times the sole's horizontal displacement per radian of that joint (a finite difference of the
    forward kinematics, 1e-6 rad), in the standing posture; and it is below every one of them."""
    import pinocchio as pin

    from walksim.control.sole_speed import swing_sole_speed
    from walksim.plants.robot import SOLE_FRAMES, Robot

    robot = Robot.load("nao_scale")
    model, data = robot.pin_model, robot.pin_model.createData()
    q = pin.neutral(model)
    q[robot.pin_q_index[robot.joint_names.index("l_knee")]] = 0.5
    bound = swing_sole_speed(robot, q)
    mj = robot.mj_model
    speeds = []
    for side, frame in SOLE_FRAMES.items():
        for joint in ("hip_roll", "hip_pitch"):
            a = robot.joint_names.index(f"{side[0]}_{joint}")
            torque = mj.actuator_forcerange[a, 1]
            damping = mj.dof_damping[mj.jnt_dofadr[mj.actuator_trnid[a, 0]]]
            moved = q.copy()
            moved[robot.pin_q_index[a]] += 1e-6
            pin.framesForwardKinematics(model, data, q)
            before = data.oMf[model.getFrameId(frame)].translation[:2].copy()
            pin.framesForwardKinematics(model, data, moved)
            lever = np.hypot(*(data.oMf[model.getFrameId(frame)].translation[:2] - before)) / 1e-6
            speeds.append(torque / damping * lever)
    assert bound == pytest.approx(min(speeds), rel=1e-5)
    assert 0.5 < bound < 2.0  # NAO-scale legs: 4.1 rad/s at the hip roll, a lever of about 0.2 m



def _pushed_lateral_with_timing(overrides: list[str], on_start=None):
    """The controller after push_lateral's push with step timing (fixed, 3.5 s, ``overrides``);
    ``on_start(controller)`` before its first tick."""

    class Watch:
        def start(self, scenario, plant, controller):
            if on_start is not None:
                on_start(controller)
            self.controller = controller

        def __getattr__(self, name):
            return lambda *args, **kwargs: None

    scenario = load_scenario(str(Path(PAPER).with_name("push_lateral.toml")),
                             ["mpc.step_timing=true", "duration=3.5", *overrides])
    watch = Watch()
    simulate(scenario, "fixed", observers=[watch], push=True)
    return watch.controller


@pytest.mark.slow
def test_a_retimed_step_lands_at_its_chosen_time_on_the_robot():
    """push_lateral's push (fixed, 3.5 s) makes the controller re-time steps; every step that
    lands at its scheduled sample (not early, on its sole's force) lands at the sample the
    timeline has for it then (the chosen one), not at its nominal one."""
    scheduled = {}  # step -> sample at which the scheduled path landed it

    def watch(controller):
        inner = controller._scheduled_touchdowns

        def watched(k, t):
            before = set(controller.footholds.landed_pose)
            inner(k, t)
            for m in set(controller.footholds.landed_pose) - before:
                scheduled[m] = k
        controller._scheduled_touchdowns = watched

    pg = _pushed_lateral_with_timing([], watch).pg
    moved = {c.step for c in pg.timing_choices if c.shift != 0}
    assert moved, "the push re-times no step: the test proves nothing"
    assert scheduled, "no step landed at its scheduled sample"
    assert moved & set(scheduled), "no re-timed step landed at its scheduled sample: the test proves nothing"
    for m, k in scheduled.items():
        assert k == pg.timeline.touchdown[m], (m, k, pg.timeline.touchdown[m])


@pytest.mark.slow
def test_earlier_touchdown_keeps_the_later_steps_times_on_the_robot():
    """``mpc.timing_earlier = "double_support"``: push_lateral's push (fixed, 3.5 s) brings a
    touch-down earlier; that step alone moves, every other step keeps its nominal touch-down."""
    pg = _pushed_lateral_with_timing(["mpc.timing_earlier=double_support"]).pg
    moved: dict[int, int] = {}
    for c in pg.timing_choices:
        if c.shift != 0:
            moved[c.step] = moved.get(c.step, 0) + c.shift
    assert moved and all(c.shift <= 0 for c in pg.timing_choices), moved  # (else the test proves nothing)
    nominal = Timeline.build(pg.gait, len(pg.steps), pg.timeline.duration_samples).touchdown
    expected = nominal.copy()
    for step, shift in moved.items():
        expected[step] += shift
    assert np.array_equal(pg.timeline.touchdown, expected)


def test_phase_reset_ends_the_single_support_with_the_landing_sample():
    """``PatternGenerator.reset_phase`` after an early touch-down of step 4 in the first of the
    last two samples of the single support before it: that single support ends with the landing's sample, every
    later touch-down and lift-off moves earlier by the samples removed, the landed step stays
    fixed from its landing sample, its record keeps the schedule it landed against, and the
    closing step is never reset."""
    gait = Gait(n_steps=6)
    pg = PatternGenerator(Lipm(), MpcParams(), Gains("l1"), gait)
    before = pg.timeline
    scheduled = int(before.touchdown[4])
    k = scheduled - 2  # in the single support on step 3, two samples before the schedule
    assert before.phase(k)[:2] == (SS, 3)
    t = (k + 0.5) * pg.lipm.T
    pg.footholds.touch_down(4, np.array([*pg.footholds.to_world(pg.reference[4]), 0.0]), t, early=True)
    shift = pg.reset_phase(4, k)
    after = pg.timeline
    assert shift == k + 1 - scheduled == -1
    assert int(after.touchdown[4]) == k + 1
    assert np.array_equal(after.touchdown[5:], before.touchdown[5:] + shift)
    moved = before.liftoff >= 0
    moved[:3] = False
    assert np.array_equal(after.liftoff[moved], before.liftoff[moved] + shift)
    assert after.phase(k)[:2] == (SS, 3) and after.phase(k + 1)[:2] == (DS, 3)
    assert pg.footholds.touchdown[4] == k
    assert np.array_equal(pg.footholds.touchdown[5:], before.touchdown[5:] + shift)
    record = next(r for r in pg.footholds.records(10**6) if r.index == 4)
    assert record.scheduled_time == pytest.approx(scheduled * pg.lipm.T)
    assert record.touchdown_time == pytest.approx(t)
    assert pg.reset_phase(4, k) == 0  # nothing left to remove
    last = len(pg.steps) - 1
    assert pg.reset_phase(last, int(after.touchdown[last]) - 2) == 0


@pytest.mark.slow
def test_phase_reset_on_the_robot_lifts_the_next_swing_off_sooner():
    """push_lateral's push (l1, 3.4 s) sets the swing sole down early; with ``sim.phase_reset``
    the next step is scheduled earlier by the whole samples its single support lost (its
    own record keeps the schedule it landed against)."""
    path = str(Path(PAPER).with_name("push_lateral.toml"))
    runs = {reset: simulate(load_scenario(path, [f"sim.phase_reset={str(reset).lower()}", "duration=3.4"]), "l1")
            for reset in (False, True)}
    nominal = {f.index: f.scheduled_time for f in runs[False].footsteps}
    steps = {f.index: f for f in runs[True].footsteps}
    early = [f for f in runs[True].footsteps if f.scheduled_time - f.touchdown_time >= 0.1 - 1e-9]
    assert early, "no step landed a whole sample early: the test proves nothing"
    m = early[0].index
    T = load_scenario(path).lipm.T
    # the sample the step was scheduled in, less one, less the sample it landed in
    removed = round(steps[m].scheduled_time / T) - 1 - int(np.floor(steps[m].touchdown_time / T + 1e-9))
    assert steps[m].scheduled_time == pytest.approx(nominal[m])
    assert removed >= 1
    assert steps[m + 1].scheduled_time == pytest.approx(nominal[m + 1] - removed * T)


def _steps_in_contact(timeline: Timeline, k: int, N: int) -> list[int]:
    """horizon_steps by its definition: every sample's support step, and the next in double support."""
    steps = set()
    for j in range(k, k + N + 1):
        kind, i, _ = timeline.phase(j)
        steps |= {i, i + 1} if kind == DS else {i}
    return sorted(steps)


@pytest.mark.parametrize("ss, ds", [(4, 2), (3, 1), (1, 1), (2, 3)])
def test_horizon_steps_are_the_steps_in_contact_on_built_and_retimed_timelines(ss, ds):
    timeline = Timeline.build(Gait(n_steps=6, ss_samples=ss, ds_samples=ds), 9, tail_samples=7)
    variants = [timeline, timeline.retimed(3, 2), timeline.retimed(2, 1).retimed(4, 3)]
    if ss > 1:
        variants += [timeline.retimed(3, -1), timeline.retimed(3, -1, keep_later=True)]
    for tl in variants:
        for k in range(len(tl.kind) + 3):
            for N in (0, 1, 5, 16):
                assert tl.horizon_steps(k, N) == _steps_in_contact(tl, k, N), (k, N)
