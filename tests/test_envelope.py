"""``walksim envelope``: the grid, its cells and its outputs (on the ideal LIPM plant, a few steps)."""

import csv
import json

from walksim.app.cli import main
from walksim.app.envelope import EnvelopeGait, default_grid, full_grid, run_envelope, write_outputs
from walksim.plants.gait_limits import ENVELOPE


def test_grids_stay_inside_the_envelope_and_reach_its_limits():
    """Every gait of both grids is inside ENVELOPE; the default grid reaches each limit of step
    length, opening lateral step and turning (both directions) and both extreme single supports."""
    for grid in (default_grid(), full_grid()):
        for g in grid:
            for name in ENVELOPE:
                lo, hi = ENVELOPE[name]
                assert lo <= getattr(g, name) <= hi
    d = default_grid()
    for name in ENVELOPE:
        assert {min(getattr(g, name) for g in d), max(getattr(g, name) for g in d)} == set(ENVELOPE[name])
    assert {g.ss_samples for g in d} == {3, 4, 5}


def test_cells_report_outcome_timing_and_a_refused_gait(tmp_path):
    """On the ideal plant a step lands on time where it was planned; a gait outside the safety zone
    is a 'refused' cell carrying the loader's message; CSV and JSON hold every cell."""
    grid = [EnvelopeGait(0.04, 0.0, 0.2, 4), EnvelopeGait(0.08, 0.0, 0.0, 4)]
    cells = run_envelope(grid, ["fixed", "l1"], overrides=["plant='lipm'", "mpc.safety_zone=[-0.06, 0.06, -0.02, 0.06]"],
                         n_steps=4, jobs=1, progress=None)
    assert [c.outcome for c in cells] == ["no_fall", "no_fall", "refused", "refused"]
    assert cells[0].touchdown_error_max == 0.0 and cells[0].landing_error_max == 0.0 and cells[0].steps_landed == 5
    assert "gait.step_length: 0.08" in cells[2].detail
    paths = write_outputs(cells, str(tmp_path / "env"))
    with open(paths[0]) as f:
        assert len(list(csv.DictReader(f))) == 4
    assert len(json.load(open(paths[1]))) == 4


def test_on_the_ideal_plant_l1_and_linf_keep_every_step_of_the_envelope():
    """Unpushed, on the ideal plant, over the default grid with the schema's defaults, l1 (20) and
    linf (21) leave every step on its reference (the paper's exact zero displacement of an
    unperturbed walk; to round-off), while l2 (18), whose penalty has no dead band, moves them."""
    cells = run_envelope(default_grid(), ["l2", "l1", "linf"], overrides=["plant='lipm'"], n_steps=8, jobs=2,
                         progress=None)
    assert all(c.outcome == "no_fall" for c in cells), [c for c in cells if c.outcome != "no_fall"]
    for c in cells:
        if c.formulation != "l2":
            assert c.step_moved_max <= 1e-9, c
    assert max(c.step_moved_max for c in cells if c.formulation == "l2") > 1e-4


def test_cli_refuses_bad_input_with_status_2(capsys):
    assert main(["envelope", "--formulations", "l3"]) == 2
    assert "--formulations" in capsys.readouterr().err


def test_on_the_robot_a_hop_is_measured_as_airborne_time():
    """On the robot, unpushed: 0.04 m steps at 0.4 s keep a sole on the floor at every tick (0 s
    airborne); 0.08 m + 0.04 m sideways at 0.5 s single support, where the swing ankle roll sits at
    its joint bound, leaves the floor with both soles (docs/gait_envelope.md), whether it falls
    later or not."""
    cells = run_envelope([EnvelopeGait(0.04, 0.0, 0.0, 4), EnvelopeGait(0.08, 0.04, 0.0, 5)], ["fixed"], n_steps=8,
                         jobs=1, progress=None)
    assert cells[0].outcome == "no_fall" and cells[0].airborne_time == 0.0
    assert cells[1].airborne_time > 0.0
