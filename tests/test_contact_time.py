"""The measured touch-down (``FootstepRecord.contact_time``): early and late, not only early."""

import pytest

from walksim import simulate
from walksim.app.envelope import _touchdown_error
from walksim.resources import scenarios_dir
from walksim.scenario import load_scenario

SCENARIOS = scenarios_dir()


def _run(delay: float):
    scenario = load_scenario(SCENARIOS / "walk_forward.toml", ["duration=6.0", f"sim.landing_delay={delay}"])
    return scenario, simulate(scenario, "fixed")


def test_contact_is_measured_in_the_second_half_of_the_swing_and_not_after_an_early_touchdown():
    """Every landed step has a contact time, from the second half of its swing on; a step the
    controller landed early (its sole took sim.touchdown_force) met the floor then or before
    (a lighter load than the controller's threshold)."""
    scenario, result = _run(0.0)
    assert not result.fell
    half_swing = 0.5 * scenario.gait.ss_samples * scenario.lipm.T
    for step in result.footsteps:
        assert step.contact_time is not None
        assert step.contact_time >= step.scheduled_time - half_swing - 1e-9
        if step.touchdown_time < step.scheduled_time - 1e-9:
            assert step.contact_time <= step.touchdown_time + 1e-9


def test_a_late_sole_reads_late():
    """With the swing height reaching the floor 50 ms after the schedule, the controller lands
    each step at its schedule (its touch-down time cannot be later), but the soles meet the floor
    later: the contact time, and the envelope's touch-down error from it, say so. Unpushed they
    meet it 40-50 ms late (the height target is 0.05 m/s x 50 ms = 2.5 mm up at the schedule)."""
    scenario, result = _run(0.05)
    assert not result.fell
    for step in result.footsteps:
        assert step.touchdown_time == pytest.approx(step.scheduled_time)
        assert step.contact_time > step.scheduled_time + 0.015
        assert _touchdown_error(step, measured=True) == pytest.approx(step.contact_time - step.scheduled_time)
    assert "met the floor 0.05 s late" in result.summary()


def test_the_ideal_plant_lands_on_schedule():
    """On the LIPM plant there is no sole to measure: the envelope's error is the controller's."""
    scenario = load_scenario(SCENARIOS / "walk_forward.toml", ["duration=4.0", "plant='lipm'"])
    result = simulate(scenario, "fixed")
    for step in result.footsteps:
        assert step.contact_time is None
        assert _touchdown_error(step, measured=False) == pytest.approx(0.0)
