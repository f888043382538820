"""Nothing a scenario can say hangs or crashes walksim (issue 21), and outputs are written safely.

The property test draws scenarios from the schema's whole valid range (seeded: the same draws on
every run), runs each for a short simulated time on both plants in a subprocess with a wall-clock
guard, and fails on a hang, a traceback, a refusal that is not one line, or a non-finite number in
a result. A value may be refused at load (one line, ``ScenarioError``) or run to its end.
"""

import json
import math
import os
import random
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from walksim.errors import ScenarioError
from walksim.resources import scenarios_dir
from walksim.scenario import PUSH_SCHEMA, SCHEMA, Key

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = scenarios_dir()  # the shipped ones: the tests also run against the installed wheel
RUNNER = Path(__file__).with_name("scenario_runner.py")
RUN_LIMIT_S = 120.0  # wall clock per run (the machine may be loaded); a solve is bounded well below
BODIES = ["torso", "head", "l_foot", "r_tibia", "l_lower_arm", "no_such_body"]
# (lipm.T, sim.control_rate, sim.replan_rate) that fit each other, so that rate draws also run.
RATES = [(0.1, 100.0, 50.0), (0.1, 100.0, 10.0), (0.1, 50.0, 50.0), (0.05, 100.0, 100.0), (0.2, 50.0, 25.0),
         (0.02, 500.0, 50.0), (0.1, 500.0, 100.0), (0.01, 100.0, 100.0), (0.5, 100.0, 2.0), (1.0, 100.0, 1.0),
         (0.1, 20.0, 10.0), (0.3, 250.0, 250.0)]


def _leaves(schema: dict, prefix: tuple = ()) -> list[tuple[tuple, Key]]:
    out = []
    for name, key in schema.items():
        out += _leaves(key, (*prefix, name)) if isinstance(key, dict) else [((*prefix, name), key)]
    return out


LEAVES = [leaf for leaf in _leaves(SCHEMA) if leaf[0] not in (("name",), ("description",), ("plant",), ("duration",))]


def _number(rng: random.Random, lo: float, hi: float, integer: bool) -> float:
    """A value in [lo, hi]: an end point, uniform, or log-uniform across a wide positive range."""
    lo_c, hi_c = max(lo, -1e15), min(hi, 1e15)
    pick = rng.random()
    if pick < 0.15:
        v = lo_c
    elif pick < 0.3:
        v = hi_c
    elif pick < 0.65 and lo_c > 0 and hi_c / lo_c > 100:
        v = math.exp(rng.uniform(math.log(lo_c), math.log(hi_c)))
    else:
        v = rng.uniform(lo_c, hi_c)
    return int(round(min(max(v, lo), hi))) if integer else min(max(v, lo), hi)


def _value(rng: random.Random, key: Key):
    if key.kind in ("float", "int"):
        return _number(rng, key.lo, key.hi, key.kind == "int")
    if key.kind == "bool":
        return rng.random() < 0.5
    if key.kind == "choice":
        return rng.choice(key.choices)
    if key.kind == "str":
        return "drawn"
    if key.kind == "floats":
        if key.optional and rng.random() < 0.15:
            return False
        v = [_number(rng, key.lo, key.hi, False) for _ in range(key.size)]
        if key.size == 4 and rng.random() < 0.85:  # mostly ordered boxes, so that they run
            v = sorted(v[:2]) + sorted(v[2:])
            if rng.random() < 0.7:
                v = [x * rng.uniform(0.02, 0.15) for x in v]  # foot-sized
        return v
    if key.kind == "directions":
        n = rng.randint(3, 8)
        angles = sorted(rng.uniform(0, 2 * math.pi) for _ in range(n))
        return [[math.cos(a), math.sin(a)] for a in angles]
    raise AssertionError(key.kind)


def _push(rng: random.Random, duration: float) -> dict:
    push = {k: _value(rng, PUSH_SCHEMA[k]) for k in ("force", "duration") if rng.random() < 0.8}
    if "force" in push and rng.random() < 0.7:
        push["force"] = [f * 10 ** rng.uniform(-4, -1) for f in push["force"]]  # mostly survivable sizes
    push["body"] = rng.choice(BODIES)
    if rng.random() < 0.7:
        push["time"] = rng.uniform(0.0, 1.1 * duration)
    else:
        push["step"] = rng.randint(1, 3)
        push["phase"] = rng.random()
    return push


def draw_documents(n: int, seed: int) -> list[dict]:
    """``n`` scenario documents: a shipped scenario with 1 to 6 keys drawn from the schema's valid
    range, pushes drawn, and a short duration (0.1 to 1.5 s simulated)."""
    rng = random.Random(seed)
    bases = [tomllib.loads((SCENARIOS / f).read_text()) for f in ("walk_forward.toml", "push_lateral.toml", "paper.toml")]
    docs = []
    for _ in range(n):
        doc = json.loads(json.dumps(rng.choice(bases)))
        for path, key in rng.sample(LEAVES, rng.randint(1, 6)):
            node = doc
            for part in path[:-1]:
                node = node.setdefault(part, {})
            node[path[-1]] = _value(rng, key)
        if rng.random() < 0.5:
            T, control, replan = rng.choice(RATES)
            doc.setdefault("lipm", {})["T"] = T
            doc.setdefault("sim", {}).update(control_rate=control, replan_rate=replan)
        doc["duration"] = round(rng.uniform(0.1, 1.5), 3)
        doc.pop("pushes", None)  # the shipped ones act after the short runs here
        if rng.random() < 0.5:
            doc["pushes"] = [_push(rng, doc["duration"]) for _ in range(rng.randint(1, 2))]
        docs.append(doc)
    return docs


def run_drawn(n: int, seed: int) -> list[dict]:
    """Each drawn document on both plants; every outcome (see the module docstring)."""
    jobs = []
    rng = random.Random(seed + 1)
    for doc in draw_documents(n, seed):
        for plant in ("lipm", "mujoco"):
            jobs.append({"doc": doc | {"plant": plant}, "formulation": rng.choice(["fixed", "l2", "l1", "linf"]),
                         "limit_s": RUN_LIMIT_S})
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    try:
        proc = subprocess.run([sys.executable, str(RUNNER)], input=json.dumps(jobs), capture_output=True, text=True,
                              timeout=RUN_LIMIT_S * len(jobs) + 120, env=env)
        stdout, stderr = proc.stdout, proc.stderr
    except subprocess.TimeoutExpired as exc:  # a hang in compiled code: the last job started is it
        stdout, stderr = exc.stdout or "", "runner timed out"
        if isinstance(stdout, bytes):
            stdout = stdout.decode()
    lines = [json.loads(line) for line in stdout.splitlines() if line.strip()]
    outcomes = [line for line in lines if "status" in line]
    started = [line["start"] for line in lines if "start" in line]
    if len(outcomes) < len(jobs):  # the runner died or hung in the middle of a job
        stuck = started[-1] if started else 0
        outcomes.append({"job": stuck, "status": "hang", "message": stderr[-2000:]})
    for outcome in outcomes:
        outcome["input"] = jobs[outcome["job"]]
    return outcomes


def _problems(outcomes: list[dict]) -> list[str]:
    bad = []
    for o in outcomes:
        if o["status"] in ("refused",) and "\n" not in o["message"] and o["message"].startswith("<drawn>: "):
            continue
        if o["status"] == "ran":
            continue
        bad.append(json.dumps({k: o[k] for k in o if k != "input"})[:1500] + "\n  input: " + json.dumps(o["input"]))
    return bad


def _report(outcomes: list[dict]) -> str:
    counts: dict[str, int] = {}
    for o in outcomes:
        counts[o["status"]] = counts.get(o["status"], 0) + 1
    return ", ".join(f"{v} {k}" for k, v in sorted(counts.items()))


def test_drawn_scenarios_run_to_their_end_or_are_refused_in_one_line():
    """20 drawn documents x 2 plants (seeded)."""
    outcomes = run_drawn(20, seed=21)
    print(_report(outcomes))
    bad = _problems(outcomes)
    assert not bad, "\n".join(bad)
    assert sum(o["status"] == "ran" for o in outcomes) >= 6  # the draws reach the simulation, not only the loader


@pytest.mark.slow
def test_many_drawn_scenarios_run_to_their_end_or_are_refused_in_one_line():
    """150 drawn documents x 2 plants (seeded, another seed than the fast test). A run of 1000
    documents (seed 7) found one run past the limit: T = 0.01 s, N = 188 on the MuJoCo plant with
    l2 and alpha = 1e9, whose re-plans (about 380 variables) fail in the active-set solver 4 times
    in 10 and fall back to proxsuite at about 12 s of CPU each: bounded, but slow."""
    outcomes = run_drawn(150, seed=2026)
    print(_report(outcomes))
    bad = _problems(outcomes)
    assert not bad, "\n".join(bad)


# -- refusals at load ------------------------------------------------------------------------------

@pytest.mark.parametrize("overrides,key", [
    (["mpc.safety_zone=[0.06, -0.06, -0.005, 0.06]"], "mpc.safety_zone"),  # hung in proxsuite
    (["lipm.N=35"], "lipm.N"),  # the Z-space Hessian's Cholesky fails: a traceback with l1
    (["lipm.N=200"], "lipm.N"),  # hung with fixed
    (["lipm.T=1.0", "sim.replan_rate=1"], "lipm.N"),
    (["lipm.T=0.5", "sim.replan_rate=2"], "lipm.N"),
    (["sim.control_rate=1000"], "sim.control_rate"),  # ran the control at 500 Hz, re-planned at 25 Hz
    (["sim.control_rate=400"], "sim.control_rate"),
    (["pushes.0.step=9", "duration=3.0"], "pushes.0.step"),
    (["mpc.zmp_box_left=[-0.03, 0.12, -0.022, 0.035]"], "mpc.zmp_box_left"),  # the sole ends at x = 0.11 m
])
def test_values_that_hung_or_crashed_a_run_are_refused_at_load_in_one_line(overrides, key):
    from walksim.scenario import load_scenario

    with pytest.raises(ScenarioError) as err:
        load_scenario(SCENARIOS / "push_lateral.toml", overrides)
    message = str(err.value)
    assert "\n" not in message and f": {key}:" in message and "valid" in message


def test_a_push_after_the_end_is_refused_and_dropped_pushes_are_not_checked():
    from walksim.scenario import load_scenario

    with pytest.raises(ScenarioError, match="pushes.0.time"):
        load_scenario(SCENARIOS / "walk_forward.toml", ["duration=1.5", "pushes=[{time=100.0, force=[0, 1, 0]}]"])
    assert load_scenario(SCENARIOS / "push_lateral.toml", ["duration=0.5"], pushes=False).pushes == []


def test_the_horizon_limit_keeps_every_shipped_horizon_and_its_neighbours():
    """The limit is where the plans went wrong (see scenario._check_horizon), not below."""
    from walksim.scenario import load_scenario

    for N in (15, 27):
        load_scenario(SCENARIOS / "walk_forward.toml", [f"lipm.N={N}"])
    with pytest.raises(ScenarioError, match="lipm.N"):
        load_scenario(SCENARIOS / "walk_forward.toml", ["lipm.N=30"])


def test_the_lipm_plant_has_no_sole_to_check_the_zmp_box_against():
    from walksim.scenario import load_scenario

    box = ["mpc.zmp_box_left=[-0.03, 0.12, -0.022, 0.035]"]
    assert load_scenario(SCENARIOS / "paper.toml", box).mpc.zmp_box_left[1] == 0.12
    with pytest.raises(ScenarioError, match="sole"):
        load_scenario(SCENARIOS / "paper.toml", [*box, "plant='mujoco'"])


def test_a_binary_file_and_a_body_the_model_lacks_under_plant_mujoco_cost_one_line(tmp_path, capsys):
    from walksim.app.cli import main

    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\x00\xff\xfe binary")
    lipm_file = tmp_path / "lipm.toml"
    lipm_file.write_text('plant = "lipm"\nduration = 1.0\n[[pushes]]\nbody = "nope"\ntime = 0.5\nforce = [0, 10, 0]\n')
    for argv in (["run", str(binary)], ["check", str(tmp_path)], ["run", str(lipm_file), "--plant", "mujoco"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err, err


# -- outputs -------------------------------------------------------------------------------------

def test_outputs_are_checked_before_the_work_and_only_a_regular_file_is_replaced(tmp_path, capsys):
    from walksim.app.cli import main

    (tmp_path / "dir").mkdir()
    os.mkfifo(tmp_path / "fifo")
    scenario = str(SCENARIOS / "walk_forward.toml")
    cases = [["run", scenario, "--json", str(tmp_path / "dir")],
             ["run", scenario, "--json", str(tmp_path / "fifo")],
             ["run", scenario, "--json", "/dev/null"],
             ["run", scenario, "--json", str(tmp_path / "missing" / "x.json")],
             ["run", scenario, "--rerun", str(tmp_path / "dir")],
             ["check", str(SCENARIOS / "paper.toml"), "--json", str(tmp_path / "missing" / "x.json")],
             ["check", str(SCENARIOS / "paper.toml"), "--rerun-dir", str(tmp_path / "missing")],
             ["sweep", str(SCENARIOS / "push_lateral.toml"), "--out", str(tmp_path / "missing" / "stem")]]
    for argv in cases:
        assert main(argv) == 2, argv  # refused before any simulation: these return at once
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dir", "fifo"]
    assert Path("/dev/null").is_char_device()


def test_an_atomic_write_follows_a_symlink_and_leaves_no_temporary_file(tmp_path):
    from walksim.outputs import atomic_write, write_text

    target = tmp_path / "target.json"
    target.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(target.name)
    write_text(link, "new")
    assert link.is_symlink() and target.read_text() == "new"
    with pytest.raises(RuntimeError):
        with atomic_write(tmp_path / "other.json") as tmp:
            Path(tmp).write_text("half")
            raise RuntimeError("the writer failed")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.json", "target.json"]


# -- one screen and the batch limit ----------------------------------------------------------------

def test_the_summary_keeps_to_one_screen_whatever_the_number_of_steps():
    from walksim.result import FootstepRecord, RunResult, TimingStats

    steps = [FootstepRecord(i, "left" if i % 2 else "right", [0.05 * i, 0.0, 0.0], [0.05 * i, 0.0, 0.0],
                            [0.05 * i, 0.0, 0.0], 0.5 * i, 0.5 * i) for i in range(400)]
    steps[200].planned = [10.0 + 0.02, 0.0, 0.0]  # moved by a push
    result = RunResult("long", "l1", "lipm", False, None, None, 200.0, steps, 0.02, 0.0, TimingStats(), 1.0)
    text = result.summary()
    assert len(text.splitlines()) <= 25 and "#200" in text and "#399" in text and "#0 " in text


def test_check_reports_a_run_past_its_wall_clock_limit_as_a_timeout_row():
    from walksim.app.check import run_check

    rows = run_check([str(SCENARIOS / "paper.toml")], ["formulations.l1.mu=1000.0"], jobs=1, timeout=1e-3)
    assert rows and all(r.got == "timeout" and not r.ok for r in rows)
    assert {r.formulation for r in rows} == {"fixed", "l2", "l1", "linf"}


def test_a_solver_asked_with_non_finite_data_reports_a_failure_at_once():
    import numpy as np

    from walksim.qp.problem import QP
    from walksim.qp.solve import Solver

    H = np.eye(2)
    problem = QP("x", H, np.array([np.nan, 0.0]), np.zeros((1, 2)), np.zeros(1), np.ones(1), np.full(2, -1.0),
                 np.ones(2), np.eye(2), np.zeros(2), np.zeros((0, 2)), 1.0)
    solution = Solver().solve(problem)
    assert not solution.found and solution.status == "NON_FINITE_DATA"


def test_a_sweep_cell_with_a_run_past_its_limit_reports_timeout(tmp_path):
    from walksim.app.sweep import run_sweep, write_outputs

    cells = run_sweep(str(SCENARIOS / "push_lateral.toml"), ["fixed"], 1, [0.5], 0.1, 0.5, jobs=1, progress=None,
                      timeout=1e-3)
    assert cells[0].status.startswith("timeout") and math.isnan(cells[0].impulse_max)
    csv_file, json_file, _ = write_outputs(cells, str(tmp_path / "frontier"))
    assert json.loads(Path(json_file).read_text())[0]["impulse_max"] is None
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frontier.csv", "frontier.json", "frontier.png"]


def test_the_sweeps_warm_up_accepts_a_push_timed_after_its_short_run():
    """``sweep --jobs 2 --steps 3,5`` compiles first in a 1 s unpushed run of the scenario: a push
    at step 3 (1.9 s on push_lateral) must not make the loader refuse it."""
    from walksim.app.warmup import warm_up

    warm_up([(str(SCENARIOS / "push_lateral.toml"), "fixed")], ["pushes.0.step=3"])
