"""The swing leg's sideways reach (walksim.control.reach) and the bound it puts on the swing step."""

import numpy as np
import pinocchio as pin
import pytest

from walksim.planning.footsteps import SS, Gait
from walksim.control.ik import IkTargets, WholeBodyIK
from walksim.planning.lipm import Lipm
from walksim.planning.mpc.params import Gains, MpcParams
from walksim.planning.mpc.window import Z_HI, Z_NEXT_VAR
from walksim.planning.pattern_generator import PatternGenerator
from walksim.control.reach import LateralReach, RESIDUAL
from walksim.plants.robot import Robot

COM_HEIGHT = 0.26


@pytest.fixture(scope="module")
def nao():
    robot = Robot.load("nao_scale")
    q_home, _ = robot.mujoco_to_pinocchio(robot.home_qpos, np.zeros(robot.mj_model.nv))
    return robot, q_home, LateralReach.measure(robot.pin_model, q_home, COM_HEIGHT)


def _solve(model, q, com_x, offset, y):
    """The IK continued to convergence (or 60 iterations) towards flat soles: right at the
    origin, left at (0, y, 0), the CoM at (com_x, offset, COM_HEIGHT)."""
    ik = WholeBodyIK(model, ["l_sole", "r_sole"], "torso", q)
    flat = np.eye(3)
    targets = IkTargets(np.array([com_x, offset, COM_HEIGHT]),
                        {"r_sole": pin.SE3(flat, np.zeros(3)), "l_sole": pin.SE3(flat, np.array([0.0, y, 0.0]))}, flat)
    for _ in range(10):
        result = ik.solve(q, targets)
        if result.converged:
            break
        q = result.q
    return result


def test_the_reach_is_where_the_swing_ankle_roll_runs_out(nao):
    """2 mm inside the tabled separation (twice its resolution) the IK meets flat soles with the
    swing (left) ankle roll at its bound (within 0.02 rad, about 4 mm of sideways reach), and
    5 mm beyond it cannot; the reach grows with the CoM's offset towards the swing side."""
    robot, q_home, reach = nao
    model = robot.pin_model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q_home)
    com_x = float(pin.centerOfMass(model, data, q_home)[0] - data.oMf[model.getFrameId("r_sole")].translation[0])
    ankle_roll = model.joints[model.getJointId("l_ankle_roll")].idx_q
    for offset in (0.0, 0.03):
        separation = reach(offset)
        # Reached by continuation from the standing posture, as the table was measured.
        q = q_home.copy()
        for y in np.linspace(0.08, separation - 0.002, 20):
            result = _solve(model, q, com_x, offset, y)
            q = result.q
        assert result.residual <= RESIDUAL and result.foot_orientation_error <= 0.02
        assert abs(q[ankle_roll] - model.lowerPositionLimit[ankle_roll]) < 0.02
        beyond = _solve(model, q, com_x, offset, separation + 0.005)
        assert beyond.residual > RESIDUAL or beyond.foot_orientation_error > 0.02
    assert np.all(np.diff(reach.separation) > 0)


def _swing_sample(pg):
    """A sample in the middle of a single support with the swing step still variable."""
    timeline = pg.timeline
    for k in range(timeline.duration_samples):
        kind, i, _ = timeline.phase(k)
        if kind == SS and i >= 3 and timeline.liftoff[i - 1] < k:
            return k, i
    raise AssertionError("no single support")


@pytest.mark.parametrize("formulation", ["l2", "l1", "linf"])
def test_swing_reach_bounds_the_landing_point_and_keeps_the_qp_feasible(formulation):
    """A CoM state running towards the swing side moves the landing point out; with a reach the
    swing step lands no further from the stance step sideways than the reach (1e-9 m), and with a
    reach already passed by the landing point the QP stays feasible, the point moving in by at
    most max_swing_speed * T."""
    params = MpcParams(safety_zone=(-0.06, 0.06, -0.005, 0.06))
    gait = Gait(n_steps=8)
    pg = PatternGenerator(Lipm(), params, Gains.paper(formulation), gait)
    k, i = _swing_sample(pg)
    swing = i + 1
    stance_y = pg.planned[i, 1]
    towards = np.sign(pg.reference[swing, 1] - stance_y)
    state = np.array([[pg.planned[i, 0], stance_y + towards * 0.02], [0.1, towards * 0.8], [0.0, 0.0]])
    free = PatternGenerator(Lipm(), params, Gains.paper(formulation), gait)
    assert free.plan(k, state).found
    separation_free = abs(free.planned[swing, 1] - stance_y)
    reach = gait.step_width + 0.01
    assert separation_free > reach + 0.005  # the push does move it out
    window = pg.window(k, swing_reach=reach)
    row = window.zone_table[window.zone_table[:, Z_NEXT_VAR] == window.swing][0]
    assert towards < 0 or row[Z_HI + 1] == pytest.approx(reach)
    assert pg.plan(k, state, swing_reach=reach).found
    assert abs(pg.planned[swing, 1] - stance_y) <= reach + 1e-9
    # A reach the landing point is already 0.1 m beyond: it may only come in at its speed.
    pg.footholds.planned = pg.planned.copy()
    pg.planned[swing, 1] = stance_y + towards * (gait.step_width + 0.06)
    before = abs(pg.planned[swing, 1] - stance_y)
    assert pg.plan(k + 1, state, swing_reach=before - 0.1).found
    assert abs(pg.planned[swing, 1] - stance_y) >= before - params.max_swing_speed * pg.lipm.T - 1e-9
