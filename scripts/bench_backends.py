"""End-to-end wall time of one sweep on the local backend and on Ray, alternated, medians.

    python scripts/bench_backends.py [--rounds 3] [--jobs 2] [SWEEP OPTIONS ...]
    python scripts/bench_backends.py --calls 400     # the fixed costs only: start-up and one empty call
    python scripts/bench_backends.py --sims 40       # one simulation's cost inside a worker of each backend

Each round runs ``walksim sweep`` once per backend (in a fresh subprocess, in alternating order
so that a change in the machine's load hits both), Ray on an instance of ``--jobs`` CPUs started
by the sweep itself, so its start-up is counted. Prints each run, the medians, Ray's overhead over
local, and the cost per simulation (wall time x workers / runs, from the sweep's journal). The
cells of every run must be the same (the script checks it). Default sweep: the README frontier's
options on fewer cells (``--formulations fixed,l1 --directions 4 --phases 0.5``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(backend: str, jobs: int, sweep: list[str], out: Path) -> tuple[float, int, list]:
    argv = [sys.executable, "-m", "walksim", "sweep", *sweep, "--jobs", str(jobs), "--backend", backend, "--out", str(out)]
    start = time.perf_counter()
    proc = subprocess.run(argv, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        sys.exit(f"{' '.join(argv)} failed:\n{proc.stderr[-2000:]}")
    rows = [json.loads(line) for line in Path(f"{out}.cells.jsonl").read_text().splitlines()[1:]]
    cells = sorted(json.dumps({k: r[k] for k in ("formulation", "direction_deg", "phase", "tried")}, sort_keys=True)
                   for r in rows)
    return wall, sum(r["runs"] for r in rows), cells


def empty(x: int) -> tuple[int, int]:
    import os

    return x, os.getpid()


def simulation(_: int) -> tuple[float, float, float, int]:
    """One run of push_lateral with l1: (wall [s], CPU of the worker process [s], CPU of its
    calling thread [s], the worker's niceness)."""
    import os

    from walksim.resources import scenario_path
    from walksim.scenario import load_scenario
    from walksim.simulate import simulate

    wall, cpu, thread = time.perf_counter(), time.process_time(), time.thread_time()
    simulate(load_scenario(scenario_path("push_lateral")), "l1")
    return time.perf_counter() - wall, time.process_time() - cpu, time.thread_time() - thread, os.nice(0)


def simulation_costs(sims: int, jobs: int, rounds: int) -> None:
    """Per backend: medians of ``simulation``'s numbers over ``sims`` runs (after one run per
    worker, not counted, that loads the model and the kernels), ``rounds`` rounds alternated."""
    from walksim.app.backend import opened, run_all

    costs: dict[str, list[tuple]] = {"local": [], "ray": []}
    for r in range(rounds):
        for name in (("local", "ray") if r % 2 == 0 else ("ray", "local")):
            with opened(name, jobs) as backend:
                run_all(backend, simulation, list(range(jobs)))
                out = run_all(backend, simulation, list(range(sims)))
            costs[name].extend(out)
            print(f"round {r} {name:<5} per simulation: wall {statistics.median(o[0] for o in out):.3f} s, "
                  f"process CPU {statistics.median(o[1] for o in out):.3f} s, thread CPU "
                  f"{statistics.median(o[2] for o in out):.3f} s, nice {sorted({o[3] for o in out})}", flush=True)
    local, ray = (statistics.median(o[0] for o in costs[n]) for n in ("local", "ray"))
    print(f"median wall per simulation: local {local:.3f} s, ray {ray:.3f} s, ray / local - 1 = "
          f"{(ray / local - 1) * 100:+.1f} % ({sims} simulations x {rounds} rounds each, {jobs} workers)")


def fixed_costs(calls: int, jobs: int, rounds: int) -> None:
    """Per backend: the start-up (``opened`` to its first call's result) and the cost of one
    empty call through ``run_all`` (``calls`` of them), medians over ``rounds``, alternated."""
    from walksim.app.backend import opened, run_all

    costs: dict[str, list[tuple[float, float]]] = {"local": [], "ray": []}
    for r in range(rounds):
        for name in (("local", "ray") if r % 2 == 0 else ("ray", "local")):
            start = time.perf_counter()
            with opened(name, jobs) as backend:
                run_all(backend, empty, [0])
                up = time.perf_counter() - start
                start = time.perf_counter()
                out = run_all(backend, empty, list(range(calls)))
                per_call = (time.perf_counter() - start) / calls
            assert [x for x, _ in out] == list(range(calls))
            costs[name].append((up, per_call))
            print(f"round {r} {name:<5} start-up {up:6.2f} s, {per_call * 1e3:6.2f} ms per empty call, "
                  f"{len({pid for _, pid in out})} worker processes served them", flush=True)
    for name, c in costs.items():
        print(f"median {name:<5} start-up {statistics.median(u for u, _ in c):.2f} s, "
              f"{statistics.median(x for _, x in c) * 1e3:.2f} ms per empty call ({calls} calls, {jobs} workers)")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--calls", type=int, help="measure the fixed costs with this many empty calls instead of a sweep")
    p.add_argument("--sims", type=int, help="measure one simulation's cost in a worker with this many runs instead of a sweep")
    args, sweep = p.parse_known_args()
    if args.calls:
        fixed_costs(args.calls, args.jobs, args.rounds)
        return
    if args.sims:
        simulation_costs(args.sims, args.jobs, args.rounds)
        return
    sweep = sweep or [str(ROOT / "scenarios" / "push_lateral.toml"), "--formulations", "fixed,l1", "--directions", "4",
                      "--phases", "0.5"]
    walls: dict[str, list[float]] = {"local": [], "ray": []}
    reference = None
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for backend in (("local", "ray") if r % 2 == 0 else ("ray", "local")):
                wall, runs, cells = run(backend, args.jobs, sweep, Path(tmp) / f"{backend}{r}")
                reference = reference or cells
                if cells != reference:
                    sys.exit(f"round {r}, {backend}: other cells than the first run's")
                walls[backend].append(wall)
                print(f"round {r} {backend:<5} {wall:7.1f} s  {runs} runs  {wall * args.jobs / runs:.2f} s per run per worker",
                      flush=True)
    local, ray = statistics.median(walls["local"]), statistics.median(walls["ray"])
    print(f"median: local {local:.1f} s, ray {ray:.1f} s, ray / local - 1 = {(ray / local - 1) * 100:+.1f} %  "
          f"({runs} runs a sweep; {args.rounds} rounds, alternated; {len(reference)} cells, the same in every run)")


if __name__ == "__main__":
    main()
