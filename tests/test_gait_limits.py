"""Reference steps as walk engines make them, and the loader's refusal of gaits the robot cannot walk."""

import itertools
import math

import numpy as np
import pytest

from walksim.errors import ScenarioError
from walksim.planning.footsteps import Gait, reference_footsteps, rotation
from walksim.plants.gait_limits import ENVELOPE, _corners, gait_problem, leg_geometry, sole_penetration
from walksim.scenario import scenario_from_dict

ZONE = (-0.08, 0.08, -0.02, 0.06)  # a safety zone [m] tighter than the default: NAO's longest step on its edge


def _in_support_frame(steps):
    """(x, y, relative yaw) of each step in its support foot's frame [m, m, rad]."""
    for prev, nxt in zip(steps[1:], steps[2:]):
        rel = rotation(prev.yaw).T @ (nxt.position_in_world - prev.position_in_world)
        yield prev, nxt, rel, nxt.yaw - prev.yaw


@pytest.mark.parametrize("lateral", [0.015, -0.04])
@pytest.mark.parametrize("first_swing", ["left", "right"])
def test_sideways_the_leading_foot_opens_and_the_trailing_one_closes_to_step_width(lateral, first_swing):
    """Sideways, a step is step_width + |step_lateral| apart (leading foot) or step_width (trailing),
    never narrower, and the centre line moves step_lateral every two steps."""
    gait = Gait(step_length=0.0, step_lateral=lateral, n_steps=8, first_swing=first_swing)
    steps = reference_footsteps(gait)
    for prev, nxt, rel, _ in _in_support_frame(steps[:-1]):
        sign = 1.0 if nxt.side == "left" else -1.0
        leading = sign * lateral > 0
        expected = gait.step_width + (abs(lateral) if leading else 0.0)
        assert sign * rel[1] == pytest.approx(expected, abs=1e-12)
    centre = [(a.position_in_world + b.position_in_world) / 2 for a, b in zip(steps, steps[1:])]
    assert centre[3][1] - centre[1][1] == pytest.approx(lateral, abs=1e-12)
    assert abs(steps[-1].position_in_world[1] - steps[-2].position_in_world[1]) == pytest.approx(gait.step_width)


@pytest.mark.parametrize("yaw", [0.4, -0.4, 0.1])
@pytest.mark.parametrize("length", [0.0, 0.08, -0.04])
def test_turning_the_turning_side_foot_opens_the_other_closes_and_they_never_cross(yaw, length):
    """Turning, the foot on the turning side opens the angle by yaw_per_step and the other closes it to
    parallel; every swing foot lands on its own side of the support foot, soles apart."""
    gait = Gait(step_length=length, yaw_per_step=yaw, n_steps=10)
    steps = reference_footsteps(gait)
    geometry = leg_geometry()
    for prev, nxt, rel, dyaw in _in_support_frame(steps):
        sign = 1.0 if nxt.side == "left" else -1.0
        opens = sign * yaw > 0 and nxt.index < len(steps) - 1
        assert dyaw == pytest.approx(yaw if opens else 0.0, abs=1e-12)
        assert sign * rel[1] > 0.0
        assert sole_penetration(_corners(prev, geometry.sole(prev.side)), _corners(nxt, geometry.sole(nxt.side))) < 0
    assert steps[-1].yaw == steps[-2].yaw  # the closing step brings the feet parallel


def test_the_whole_envelope_passes_the_loader_checks():
    """Every corner of the walk envelope and its forward x turning / forward x sideways combinations
    are reference gaits the loader accepts with the default step width, even in a safety zone
    tighter than the default (ZONE: 0.08 m forward against 0.09)."""
    geometry = leg_geometry()
    lengths, laterals, yaws = ENVELOPE["step_length"], ENVELOPE["step_lateral"], ENVELOPE["yaw_per_step"]
    cases = [dict(step_length=x, yaw_per_step=t) for x, t in itertools.product([*lengths, 0.0], [*yaws, 0.0])]
    cases += [dict(step_length=x, step_lateral=y) for x, y in itertools.product([*lengths, 0.0], laterals)]
    for kw in cases:
        gait = Gait(n_steps=20, **kw)
        assert gait_problem(reference_footsteps(gait), gait, ZONE, 0.26, geometry) is None, kw


def test_leg_geometry_is_read_from_the_model():
    """Leg length is thigh + tibia of the MJCF, the reach closes the right triangle L^2 = r^2 + h^2,
    and the soles are the MJCF's sole boxes around the ankle's projection."""
    g = leg_geometry()
    assert g.leg_length == pytest.approx(0.100 + 0.1029, abs=1e-12)
    assert g.hip_offset_y == pytest.approx(0.05) and g.foot_height == pytest.approx(0.04519)
    h, r = g.hip_height_above_ankle(0.26), g.reach(0.26)
    assert r * r + h * h == pytest.approx(g.leg_length**2, rel=1e-12)
    assert g.sole_left == pytest.approx((-0.047, 0.110, -0.038, 0.050), abs=1e-9)
    assert g.sole_right == pytest.approx((-0.047, 0.110, -0.050, 0.038), abs=1e-9)
    assert math.isnan(g.reach(0.30))  # hips higher than the straight leg


def test_sole_penetration_is_the_overlap_depth():
    """Two unit squares shifted by d overlap by 1 - d (negative: their gap)."""
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    for d in (0.25, 1.5):
        assert sole_penetration(square, square + [d, 0.0]) == pytest.approx(1 - d)


@pytest.mark.parametrize(
    "gait,mpc,key,needles",
    [
        ({"step_length": 0.10}, {}, "gait.step_length", ["0.1:", "x_max 0.09"]),
        ({"step_length": 0.08}, {"safety_zone": [-0.06, 0.06, -0.005, 0.06]}, "gait.step_length", ["0.08:", "x_max 0.06"]),
        ({"step_lateral": 0.07}, {}, "gait.step_lateral", ["0.07:", "outward_max 0.06"]),
        ({"step_width": 0.06}, {"safety_zone": False}, "gait.step_width", ["0.06:", "overlap by 16.0 mm"]),
        ({"step_width": 0.08, "yaw_per_step": -0.4}, {"safety_zone": False}, "gait.yaw_per_step", ["overlap"]),
        ({"step_length": 0.25}, {"safety_zone": False}, "gait.step_length", ["reach 2 r = 0.1957 m"]),
        ({"vx": 0.1, "step_length": 0.04}, {}, "gait.vx", ["gait.step_length"]),
    ],
)
def test_the_loader_refuses_a_gait_the_robot_cannot_walk(gait, mpc, key, needles):
    """One line naming the file, the key, its value and the limit."""
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict({"gait": gait, "mpc": mpc}, "x.toml")
    message = str(err.value)
    assert message.startswith(f"x.toml: {key}: ") and "\n" not in message
    for needle in needles:
        assert needle in message


def test_a_pendulum_above_the_hips_reach_is_refused():
    with pytest.raises(ScenarioError, match=r"x.toml: lipm.com_height: 0.3 m .* beyond the legs' length 0.2029 m"):
        scenario_from_dict({"lipm": {"com_height": 0.30}}, "x.toml")


def test_a_walk_command_becomes_steps_clipped_to_the_envelope_and_says_so():
    """vx -> step_length = vx (ss + ds) T; vy and yaw_rate -> twice that per step (they act every
    two steps); a velocity beyond the envelope is clipped and one note says so."""
    sc = scenario_from_dict({"gait": {"vx": 0.05, "vy": -0.02, "yaw_rate": 0.1}})
    period = (sc.gait.ss_samples + sc.gait.ds_samples) * sc.lipm.T
    assert sc.gait.step_length == pytest.approx(0.05 * period)
    assert sc.gait.step_lateral == pytest.approx(-0.04 * period)
    assert sc.gait.yaw_per_step == pytest.approx(0.2 * period)
    assert sc.notes == ()
    sc = scenario_from_dict({"gait": {"vx": 1.0, "yaw_rate": -2.0}})
    assert sc.gait.step_length == ENVELOPE["step_length"][1] and sc.gait.yaw_per_step == ENVELOPE["yaw_per_step"][0]
    assert len(sc.notes) == 2 and all("\n" not in n and "clipped" in n for n in sc.notes)
    assert sc.notes[0].startswith("gait.vx: 1 m/s asks step_length = 0.6 m, clipped to the walk envelope's 0.08 m")
