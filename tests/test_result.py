"""RunResult.to_dict: the same dict as dataclasses.asdict with NaN and infinity made None (the
definition it had, kept here as the reference)."""

import json
import math
from dataclasses import asdict

from walksim import simulate
from walksim.result import FootstepRecord, RunResult, TimingStats
from walksim.scenario import load_scenario
from walksim.resources import scenarios_dir


def _finite_or_none(obj):
    """NaN and infinity as None, through dicts and lists."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite_or_none(v) for v in obj]
    return obj


def _by_asdict(result: RunResult) -> dict:
    d = asdict(result)
    d["outcome"] = result.outcome
    return _finite_or_none(d)


def test_to_dict_is_asdict_with_nan_and_infinity_as_none():
    step = FootstepRecord(2, "left", [0.1, 0.05, 0.0], [0.1, math.nan, 0.0], None, 0.8, 0.8, 0.0, None)
    result = RunResult("s", "l1", "mujoco", True, 1.5, "fell", 1.5, [step, step], math.inf, 0.0,
                       TimingStats(3, 1, 20.0, math.nan, 40.0), 0.1, ik={"residual_max": -math.inf, "n": 3},
                       pushes=[{"t": 1.0, "force": [0.0, 5.0, math.nan]}], timing={"setup_s": 0.01})
    d = result.to_dict()
    assert d == _by_asdict(result)
    assert d["footsteps"][0]["planned"][1] is None and d["max_foot_deviation"] is None and d["ik"]["residual_max"] is None
    json.dumps(d, allow_nan=False)  # valid JSON


def test_to_dict_of_a_run_is_asdict_with_nan_and_infinity_as_none():
    result = simulate(load_scenario(scenarios_dir() / "push_lateral.toml", ["duration=2"]), "l1")
    assert result.to_dict() == _by_asdict(result)
