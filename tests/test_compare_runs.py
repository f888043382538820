"""scripts/compare_runs.py's records: the --set they were made with, and old records without it."""

import json

import pytest

from conftest import load_script


RUN = {"scenario": "walk_forward", "formulation": "l1", "fell": False, "fall_time": None, "fall_reason": None,
       "sim_time": 6.0, "zmp_margin_min": 0.01,
       "footsteps": [{"index": 2, "side": "left", "reference": [0.1, 0.05, 0.0], "planned": [0.1, 0.05, 0.0],
                      "actual": [0.1, 0.05, 0.0], "touchdown_time": 0.8, "contact_time": 0.79}]}


@pytest.fixture
def compare_runs():
    return load_script("compare_runs")


def test_records_with_other_sets_are_not_compared(compare_runs, tmp_path, capsys):
    """An old record (a bare list of runs) has no sets: it compares with a new one without sets,
    not with one made with a --set (status 2, one line)."""
    old, plain, with_set = tmp_path / "old.json", tmp_path / "plain.json", tmp_path / "set.json"
    old.write_text(json.dumps([RUN]))
    plain.write_text(json.dumps({"sets": [], "runs": [RUN]}))
    with_set.write_text(json.dumps({"sets": ["sim.ik_max_iterations=30"], "runs": [RUN]}))
    assert compare_runs.compare(str(old), str(plain), 1e-9) == 0
    capsys.readouterr()
    assert compare_runs.compare(str(old), str(with_set), 1e-9) == 2
    out = capsys.readouterr()
    assert out.out == "" and len(out.err.splitlines()) == 1 and "sim.ik_max_iterations=30" in out.err
    moved = {**RUN, "footsteps": [{**RUN["footsteps"][0], "actual": [0.1, 0.0501, 0.0]}]}
    (tmp_path / "moved.json").write_text(json.dumps({"sets": ["sim.ik_max_iterations=30"], "runs": [moved]}))
    assert compare_runs.compare(str(with_set), str(tmp_path / "moved.json"), 1e-9) == 1


def test_a_set_a_scenario_rejects_stops_the_record(compare_runs, tmp_path, capsys):
    """Before any run: status 2, one line, no record written."""
    out = tmp_path / "r.json"
    assert compare_runs.record(str(out), 1, ["nonsense.key=1"]) == 2
    assert len(capsys.readouterr().err.splitlines()) == 1 and not out.exists()
