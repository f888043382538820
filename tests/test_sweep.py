"""``walksim sweep``: the cell search, the journal and resume, interrupts, crashed runs."""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import walksim.app.sweep as sweep
from walksim.resources import scenarios_dir
from walksim.app.search import Found, bisection, grid, run_search, scan

SCENARIOS = scenarios_dir()  # the shipped ones: the tests also run against the installed wheel
PAPER = str(SCENARIOS / "paper.toml")


def issue_22(impulse: float) -> bool:
    """The stand-in of issue 22's cell: falls at 1.0 N s, survives 0.9 and 1.1-2.25, falls above."""
    return not (0.96 <= impulse <= 1.04 or impulse > 2.3)


def test_the_scan_reports_the_first_fall_and_the_largest_survived_impulse():
    """Where a bisection from 1.0 reports 0.94, the scan reports 0.95 below which everything tried
    survived (the fall at 1.0 resolved to the 0.1 N s resolution) and 2.25 survived."""
    found, tried = run_search(scan(0.25, 0.1, 10.0), issue_22)
    assert found == Found(0.95, 2.25)
    assert run_search(bisection(0.1), issue_22)[0].safe == pytest.approx(0.94375)
    first_fall = min(x for x, ok in tried.items() if not ok)
    assert all(tried[x] for x in tried if x < first_fall) and first_fall - found.safe <= 0.1 + 1e-12
    assert found.survived_max == max(x for x, ok in tried.items() if ok)
    # coarse multiples of 0.25 up to two consecutive falls (a batch of 4 finishes), then 0.85, 0.95
    assert sorted(tried) == [0.25, 0.5, 0.75, 0.85, 0.95, 1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5, 2.75, 3.0]


def test_the_scan_at_its_edges():
    """The smallest impulse falls: 0; nothing falls up to the ceiling: the ceiling, with a note."""
    assert run_search(scan(0.25, 0.1, 10.0), lambda x: False)[0] == Found(0.0, 0.0)
    found, tried = run_search(scan(0.25, 0.1, 1.0), lambda x: True)
    assert found.safe == 1.0 and "no fall up to 1 N s" in found.note and sorted(tried) == [0.25, 0.5, 0.75, 1.0]


def test_the_grid_counts_the_survivors_whatever_the_holes():
    """Every grid impulse is tried once; the area is the lowest plus a step per survivor after the
    first, so a hole costs one step wherever it sits, and the notes name the grid's open ends."""
    found, tried = run_search(grid(0.5, 0.1, 2.5), issue_22)
    assert sorted(tried) == [pytest.approx(0.5 + 0.1 * n) for n in range(21)]
    survivors = sum(tried.values())  # 0.5-0.9 and 1.1-2.3: the hole at 1.0, the falls above 2.3
    assert survivors == 18 and found.safe == pytest.approx(0.5 + 0.1 * (survivors - 1))
    assert found.survived_max == pytest.approx(2.3) and found.note == "survival area of the grid 0.5-2.5 N s by 0.1"
    assert run_search(grid(1.0, 0.1, 2.5), issue_22)[0].note.endswith("; fell at the grid's lowest 1 N s")
    assert run_search(grid(0.5, 0.25, 1.0), lambda x: True)[0] == \
           Found(1.0, 1.0, "survival area of the grid 0.5-1 N s by 0.25; survived the grid's highest 1 N s")
    assert run_search(grid(0.5, 0.25, 1.0), lambda x: False)[0].safe == 0.25  # (no survivor: one step below)


def _stand_in(limit_by_step):
    def survives(path, overrides, formulation, direction, phase, duration, impulse, recording=None, seconds=None,
                 observers=()):
        step = int([o for o in overrides if o.startswith("pushes.0.step=")][-1].split("=")[1])
        return issue_22(impulse) if limit_by_step is None else impulse <= limit_by_step(step, direction)
    return survives


def test_a_sweep_cell_is_the_same_whatever_the_number_of_workers(monkeypatch):
    """The impulses a cell tries and its numbers depend on the outcomes only (a stand-in survival
    function, forked into the workers)."""
    monkeypatch.setattr(sweep, "survives", _stand_in(lambda step, d: 1.0 + 0.1 * step + d / 360))
    runs = [sweep.run_sweep(PAPER, ["fixed", "l1"], 3, [0.25, 0.5], 0.1, 0.05, jobs=jobs, progress=None, steps=[1, 3])
            for jobs in (1, 2)]
    assert [c.tried for c in runs[0]] == [c.tried for c in runs[1]]
    assert [(c.impulse_max, c.impulse_survived_max, c.runs) for c in runs[0]] == \
           [(c.impulse_max, c.impulse_survived_max, c.runs) for c in runs[1]]
    cell = runs[0][3]  # fixed, 120 degrees, phase 0.5: limits 1.1 + 1/3 at step 1 and 1.3 + 1/3 at step 3
    assert (cell.formulation, cell.direction_deg, cell.phase) == ("fixed", 120.0, 0.5)
    assert cell.impulse_by_step == [1.4, 1.6] and cell.impulse_max == pytest.approx(1.5)


def test_a_crashed_run_and_a_dead_worker_are_recorded_in_their_cells(monkeypatch, tmp_path):
    """A run that raises makes its cell 'error' with the exception; a worker that dies once is
    replaced and its run retried (the cell is whole); one that always dies is 'error' after the
    retries; the other cells are whole."""
    marker = tmp_path / "died-once"

    def survives(path, overrides, formulation, direction, phase, duration, impulse, recording=None, seconds=None,
                 observers=()):
        if direction == 90.0 and impulse == 0.5:
            raise RuntimeError("a stand-in crash")
        if direction == 180.0 and impulse == 0.5 and not marker.exists():
            marker.touch()
            os._exit(3)
        if direction == 270.0 and impulse == 0.5:
            os._exit(3)
        return impulse < 1.2

    monkeypatch.setattr(sweep, "survives", survives)
    cells = sweep.run_sweep(PAPER, ["fixed"], 4, [0.5], 0.1, 0.1, jobs=2, progress=None, journal=str(tmp_path / "j.jsonl"))
    assert [c.status for c in cells][0::2] == ["ok", "ok"] and [c.impulse_max for c in cells][0::2] == [1.1, 1.1]
    assert cells[1].status == "error: RuntimeError: a stand-in crash" and math.isnan(cells[1].impulse_max)
    assert cells[3].status == "error: worker process died 3 times" and math.isnan(cells[3].impulse_max)
    rows = [json.loads(line) for line in (tmp_path / "j.jsonl").read_text().splitlines()]
    assert len(rows) == 5 and rows[0]["walksim_sweep"] == 1 and {r["status"] for r in rows[1:]} >= {"ok"}


def test_a_grid_sweep_reports_the_survival_area_and_its_journal_refuses_another_grid(monkeypatch, tmp_path):
    """``search="grid"``: each step's number is the area of its grid, the cell the median; a
    journal written from one grid is not resumed with another; a grid above the ceiling is refused."""
    monkeypatch.setattr(sweep, "survives", _stand_in(None))
    journal = tmp_path / "g.cells.jsonl"
    cells = sweep.run_sweep(PAPER, ["fixed"], 2, [0.5], 0.1, 0.1, jobs=1, progress=None, steps=[1, 3],
                            max_impulse=2.5, search="grid", grid_from=0.5, journal=str(journal))
    assert [c.impulse_by_step for c in cells] == [[pytest.approx(2.2)] * 2] * 2 and cells[0].runs == 42
    assert cells[0].impulse_max == pytest.approx(2.2) and cells[0].impulse_survived_max == pytest.approx(2.3)
    with pytest.raises(sweep.ScenarioError, match="grid_from was 0.5"):
        sweep.run_sweep(PAPER, ["fixed"], 2, [0.5], 0.1, 0.1, jobs=1, progress=None, steps=[1, 3], max_impulse=2.5,
                        search="grid", grid_from=0.7, journal=str(journal), resume=True)
    with pytest.raises(sweep.ScenarioError, match="--grid-from 3.0"):
        sweep.run_sweep(PAPER, ["fixed"], 2, [0.5], 0.1, 0.1, jobs=1, progress=None, max_impulse=2.5,
                        search="grid", grid_from=3.0)


def test_resume_skips_the_finished_cells_and_refuses_other_settings(monkeypatch, tmp_path):
    """A resumed sweep runs only the cells its journal lacks (and the crashed ones again), gives
    the same cells as a whole sweep, and refuses a journal written with another resolution."""
    monkeypatch.setattr(sweep, "survives", _stand_in(lambda step, d: 0.8 + d / 360))
    journal = tmp_path / "s.cells.jsonl"
    whole = sweep.run_sweep(PAPER, ["fixed"], 4, [0.5], 0.1, 0.1, jobs=1, progress=None, journal=str(journal))
    lines = journal.read_text().splitlines()
    broken = json.loads(lines[3]) | {"status": "error: stand-in", "impulse_max": None}
    journal.write_text("\n".join(lines[:3] + [json.dumps(broken)]) + "\n" + lines[4][:20])  # cell 3 lost mid-write
    resumed = sweep.run_sweep(PAPER, ["fixed"], 4, [0.5], 0.1, 0.1, jobs=1, progress=None, journal=str(journal),
                              resume=True)
    assert [c.tried for c in resumed] == [c.tried for c in whole]
    assert [c.runs for c in resumed] == [c.runs for c in whole]
    again = [json.loads(line) for line in journal.read_text().splitlines()[5:]]
    assert sorted(r["direction_deg"] for r in again) == [180.0, 270.0]  # cells 0, 1 kept; 2 crashed, 3 half-written
    with pytest.raises(sweep.ScenarioError, match="resolution was 0.1, this sweep has 0.05"):
        sweep.run_sweep(PAPER, ["fixed"], 4, [0.5], 0.1, 0.05, jobs=1, progress=None, journal=str(journal), resume=True)


@pytest.mark.slow
def test_an_interrupt_stops_the_sweep_at_once_keeps_the_finished_cells_and_resume_ends_it(tmp_path):
    """SIGINT (Ctrl-C) to a running sweep: it exits 130 (no hang), its workers are gone, the cells
    finished before are in the journal, stderr says how to go on; the resumed sweep runs only the
    rest and ends with every cell."""
    out = tmp_path / "frontier"
    argv = [sys.executable, "-m", "walksim", "sweep", PAPER, "--formulations", "fixed,l2,l1,linf", "--directions", "8",
            "--jobs", "2", "--out", str(out)]
    # As a terminal's Ctrl-C finds it: a job started in the background of a non-interactive shell
    # (as a CI script may start this suite) inherits SIGINT ignored, and Python then keeps it so.
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    journal = Path(f"{out}.cells.jsonl")
    while proc.poll() is None and not (journal.exists() and len(journal.read_text().splitlines()) >= 2):
        time.sleep(0.2)
    workers = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True).stdout.split()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)  # the issue's hang lasted minutes
    assert proc.returncode == 130, err
    assert workers and not [w for w in workers if Path(f"/proc/{w}").exists()]
    kept = len(journal.read_text().splitlines()) - 1
    assert 1 <= kept < 32 and f"{kept} of 32 cells finished" in err and "--resume" in err.splitlines()[-1]
    done = subprocess.run(argv + ["--resume"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    rows = [json.loads(line) for line in journal.read_text().splitlines()[1:]]
    assert len(rows) == 32 and len({(r["formulation"], r["direction_deg"]) for r in rows}) == 32
    assert len(json.loads(Path(f"{out}.json").read_text())) == 32


def test_both_numbers_go_to_the_csv_and_json_and_come_back(monkeypatch, tmp_path):
    """A cell whose largest survived impulse lies above its first fall: CSV and JSON hold both
    numbers and every tried impulse; the figure's reader gets both back from the CSV."""
    from walksim.app.figures import read_sweep_csv

    monkeypatch.setattr(sweep, "survives", _stand_in(None))
    cells = sweep.run_sweep(PAPER, ["fixed"], 1, [0.5], 0.1, 0.1, jobs=1, progress=None)
    assert (cells[0].impulse_max, cells[0].impulse_survived_max) == (0.95, 2.25)
    csv_file, json_file, *_ = sweep.write_outputs(cells, str(tmp_path / "frontier"))
    back = read_sweep_csv(csv_file)[0]
    assert (back.impulse_max, back.impulse_survived_max, back.survived_max_by_step) == (0.95, 2.25, [2.25])
    row = json.loads(Path(json_file).read_text())[0]
    assert row["impulse_survived_max"] == 2.25 and [0.95, True] in row["tried"][0] and [1.0, False] in row["tried"][0]


def test_the_command_line_refuses_backend_options_it_cannot_use(capsys, tmp_path):
    from walksim.app.cli import main

    for argv in (["sweep", PAPER, "--address", "auto", "--out", str(tmp_path / "s")],
                 ["check", PAPER, "--address", "127.0.0.1:6379"],
                 ["sweep", PAPER, "--scan", "0", "--out", str(tmp_path / "s")],
                 ["sweep", PAPER, "--grid-from", "20", "--out", str(tmp_path / "s")]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err, err
    assert not list(tmp_path.iterdir())
