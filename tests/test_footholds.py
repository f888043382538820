"""Footholds: measured landings kept next to the plan."""

import numpy as np

from walksim.planning.footsteps import Gait
from walksim.planning.lipm import Lipm
from walksim.planning.mpc.params import Gains, MpcParams
from walksim.planning.pattern_generator import PatternGenerator


def _wrap(angle):
    """Into (-pi, pi], as a sole's yaw is measured (atan2)."""
    return float(np.arctan2(np.sin(angle), np.cos(angle)))


def test_a_measured_yaw_lands_next_to_the_reference_past_half_a_turn():
    """Turning 0.4 rad a step for 20 steps (4 rad, past pi both ways): every landed and touch-down
    yaw, measured wrapped, is kept within pi of the step's reference yaw (so the mean of two feet's
    yaws, the torso's target, never jumps by pi), and the measured angle itself is unchanged."""
    for direction in (1.0, -1.0):
        pg = PatternGenerator(Lipm(), MpcParams(), Gains("fixed"),
                              Gait(step_length=0.0, yaw_per_step=direction * 0.4, n_steps=20))
        footholds = pg.footholds
        assert max(abs(s.yaw) for s in footholds.steps) > np.pi  # the test reaches the wrap
        error = 0.03  # a landing 0.03 rad off the reference
        for m, step in enumerate(footholds.steps[2:], start=2):
            measured = np.array([0.0, 0.0, _wrap(step.yaw + error)])
            footholds.touch_down(m, measured, m * 0.1)
            for pose in (footholds.landed_pose[m], footholds.touchdown_pose[m]):
                assert abs(pose[2] - (step.yaw + error)) < 1e-12
            footholds.fix(m, np.array([0.0, 0.0, _wrap(step.yaw - error)]))
            assert abs(footholds.landed_pose[m][2] - (step.yaw - error)) < 1e-12
        yaws = [footholds.landed_pose[m][2] for m in range(2, len(footholds.steps))]
        assert max(abs(np.diff(yaws))) < 0.4 + 2 * error + 1e-9
