"""The paper's Section VI on the ideal plant, end to end, and the command line."""

import json
import subprocess
import sys

import pytest

from walksim.app.cli import main
from walksim import simulate
from walksim.resources import scenarios_dir
from walksim.scenario import load_scenario

PAPER = scenarios_dir() / "paper.toml"


def test_fixed_does_not_survive_the_paper_push_and_says_why():
    """`fixed` falls after the paper's push; the result gives the time and the reason."""
    result = simulate(load_scenario(PAPER), "fixed")
    assert result.fell and result.fall_time is not None
    assert "capture point" in result.fall_reason
    push = load_scenario(PAPER).pushes[0]
    assert result.fall_time > push.start


@pytest.mark.parametrize("formulation", ["l2", "l1", "linf"])
def test_adaptive_formulations_survive_the_paper_push(formulation):
    """l2, l1 and linf absorb the paper's push by moving feet, with no solver failure."""
    result = simulate(load_scenario(PAPER), formulation)
    assert not result.fell
    assert result.mpc.failures == 0
    assert result.max_foot_deviation > 0.01


def test_run_is_deterministic(tmp_path):
    """The same scenario run twice (two processes, as a user or CI runs it) gives the same
    outcome and the same footsteps to 1e-9 m (SIMD reductions depend on memory alignment, so the
    last bits may differ between processes)."""
    results = []
    for i in range(2):
        out = tmp_path / f"r{i}.json"
        subprocess.run([sys.executable, "-m", "walksim", "run", str(PAPER), "--formulation", "l1", "--json", str(out)],
                       check=True, capture_output=True)
        results.append(json.loads(out.read_text()))
    for key in ("fell", "fall_time"):
        assert results[0][key] == results[1][key]
    for a, b in zip(results[0]["footsteps"], results[1]["footsteps"]):
        assert a["index"] == b["index"]
        for key in ("reference", "planned", "actual"):
            assert max(abs(x - y) for x, y in zip(a[key], b[key])) < 1e-9


def test_cli_json_and_exit_status(tmp_path, capsys):
    """`walksim run` writes the JSON result and exits 0 when the outcome matches, 1 when not."""
    out = tmp_path / "r.json"
    assert main(["run", str(PAPER), "--plant", "lipm", "--formulation", "linf", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    for key in ("scenario", "formulation", "plant", "fell", "fall_time", "fall_reason", "sim_time", "footsteps",
                "max_foot_deviation", "final_foot_deviation", "mpc", "wall_time"):
        assert key in data
    assert set(data["mpc"]) >= {"solves", "failures", "solve_us_median", "solve_us_p99"}
    assert data["footsteps"][0].keys() >= {"index", "side", "reference", "planned", "actual"}
    # Expect the opposite of what happens: exit 1.
    assert main(["run", str(PAPER), "--formulation", "fixed", "--set", "expect.fixed=\"no_fall\""]) == 1
    assert "FELL" in capsys.readouterr().out


@pytest.mark.parametrize(
    "content,needle",
    [
        ("duration = -1.0\n", "duration"),
        ("durration = 1.0\n", "did you mean 'duration'"),
        ("[gait]\nstep_length = 'long'\n", "gait.step_length"),
        ("[gait\n", "TOML syntax error"),
        ("[[pushes]]\nforce = [0, 1, 0]\n", "pushes.0.time"),
    ],
)
def test_bad_input_gives_one_line_and_status_2(tmp_path, content, needle):
    """Bad scenarios: one error line naming the file and key, exit status 2, no traceback."""
    path = tmp_path / "bad.toml"
    path.write_text(content)
    proc = subprocess.run([sys.executable, "-m", "walksim", "run", str(path), "--json", str(tmp_path / "o.json")],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0] and needle in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "o.json").exists()


def test_missing_file_gives_status_2(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "walksim", "run", str(tmp_path / "nope.toml")], capture_output=True, text=True)
    assert proc.returncode == 2 and "no such file" in proc.stderr


@pytest.mark.parametrize("formulation", ["l1", "linf"])
def test_steps_move_without_a_push_exactly_when_xi_is_below_its_bound(formulation):
    """The paper's gait without its push: the run reports the largest xi bound of Sec. V-E over
    its re-plans; with xi 5 % above it no step leaves its reference (1e-9 m) and the run never
    has xi below the bound, with xi 5 % below it the steps move (by more than 10 um; 0.8 mm for
    l1) and the run says xi was below the bound."""
    scenario = load_scenario(PAPER)
    bound = simulate(scenario, formulation, push=False).xi_bound["max"]
    assert bound > 0
    for factor, moves in ((1.05, False), (0.95, True)):
        sc = load_scenario(PAPER, [f"formulations.{formulation}.xi={factor * bound}"])
        result = simulate(sc, formulation, push=False)
        assert not result.fell
        assert (result.max_foot_deviation > 1e-5) if moves else (result.max_foot_deviation < 1e-9), (factor, result.max_foot_deviation)
        assert (result.xi_bound["below"] > 0) == moves
