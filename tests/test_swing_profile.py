"""The swing sole's horizontal profile (``sim.swing_profile``): ``auto`` keeps the minimum jerk
unless the servos could not follow it on a step's reference swing."""

import numpy as np
import pytest

from walksim.control.swing import cubic, min_jerk, step_profiles
from walksim.planning.footsteps import Timeline
from walksim.resources import scenarios_dir
from walksim.scenario import load_scenario
from walksim.simulate import Observer, simulate

SCENARIOS = scenarios_dir()  # the shipped ones: the tests also run against the installed wheel


def test_step_profiles_take_the_cubic_exactly_where_the_minimum_jerk_would_outrun_the_servos():
    """Steps m swing from reference m - 2 to m over (touchdown[m] - liftoff[m - 2]) T; the minimum
    jerk peaks at 1.875 times the mean speed (its slope at s = 1/2), the cubic at 1.5."""
    T, bound = 0.1, 0.9
    x = np.array([0.0, 0.0, 0.1, 0.2, 0.44, 0.68])  # swings of 0.1, 0.2, 0.34, 0.48 m
    reference = np.column_stack([x, np.zeros_like(x)])
    liftoff = np.array([0, 5, 9, 13, 17, -1])
    touchdown = np.array([0, 0, 8, 12, 16, 20])
    none = np.zeros(0)  # (the profiles read only the steps' samples)
    profiles = step_profiles(reference, Timeline(none, none, none, touchdown, liftoff), T, bound)
    durations = np.array([0, 0, 0.8, 0.7, 0.7, 0.7])  # touchdown[m] - liftoff[m - 2], times T
    peaks = [1.875 * np.hypot(*(reference[m] - reference[m - 2])) / durations[m] for m in range(2, 6)]
    assert profiles[:2] == ("min_jerk", "min_jerk")
    assert profiles[2:] == tuple("cubic" if p > bound else "min_jerk" for p in peaks)
    assert "cubic" in profiles and profiles.count("min_jerk") > 2
    s = np.linspace(0.0, 1.0, 100001)
    for profile, peak in ((min_jerk, 1.875), (cubic, 1.5)):
        values = np.array([profile(v) for v in s])
        assert values[0] == 0.0 and values[-1] == 1.0
        assert np.diff(values).max() / (s[1] - s[0]) == pytest.approx(peak, rel=1e-6)


class _Profiles(Observer):
    def start(self, scenario, plant, controller):
        self.profiles = controller.swing_profiles


@pytest.mark.parametrize("name, cubic_swings", [("push_lateral", 0), ("envelope_fast_long_steps", 19)])
def test_auto_profile_changes_only_the_swings_the_servos_cannot_follow(name, cubic_swings):
    """push_lateral's gait (0.04 m steps: a 0.08 m swing in 0.4 s, peak 0.375 m/s with the minimum jerk) keeps it on
    every step; the 0.08 m steps in 0.3 s (peak 1.0 m/s against the hip servos' 0.92 m/s) take the
    cubic from the first full-length swing on."""
    scenario = load_scenario(SCENARIOS / f"{name}.toml", ["duration=2.0"])  # (push_lateral's push is at 1.9 s)
    observer = _Profiles()
    simulate(scenario, "fixed", observers=[observer], push=False)
    assert scenario.sim.swing_profile == "auto"
    assert observer.profiles.count("cubic") == cubic_swings
