"""Throughput of the batch commands a user runs by the thousand: runs per second of ``walksim check
scenarios/`` and of a 64-cell ``walksim sweep``, on every core given, for one checkout or two.

    python scripts/bench_throughput.py [CHECKOUT ...] [--rounds 1] [--jobs 2] [--steps 3]
                                       [--directions 8] [--phases 0.25,0.5] [--only check|sweep]

Each checkout (default: this one) runs the commands with its own sources (``PYTHONPATH``, in a
fresh process each); with two or more, the rounds alternate between them so that the machine's load
falls on all alike, and the last column gives each one's median against the first's. A run is one
closed-loop simulation: ``check`` counts the rows of its table, ``sweep`` the ``runs`` column of its
CSV (each cell's bisection over ``--steps``). The sweep is push_lateral with the four formulations,
``--directions`` x ``--phases`` (8 x 2 x 4 = 64 cells by default). The commands' own exit status is
not the benchmark's: a check whose expectations do not hold still counts its runs.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from statistics import median

ROOT = Path(__file__).resolve().parents[1]


def _walksim(checkout: Path, args: list[str]) -> float:
    """Wall time [s] of ``python -m walksim ARGS`` with ``checkout``'s sources, run in it."""
    env = dict(os.environ, PYTHONPATH=str(checkout))
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "walksim", *args], cwd=checkout, env=env,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
    return time.perf_counter() - start


def check_runs(checkout: Path, jobs: int, tmp: Path) -> tuple[int, float]:
    """(runs, wall [s]) of ``walksim check scenarios/``."""
    out = tmp / "check.json"
    wall = _walksim(checkout, ["check", "scenarios", "--jobs", str(jobs), "--json", str(out)])
    return len(json.loads(out.read_text())), wall


def sweep_runs(checkout: Path, jobs: int, steps: str, directions: int, phases: str, tmp: Path) -> tuple[int, float]:
    """(runs, wall [s]) of push_lateral's sweep with the four formulations."""
    stem = tmp / "sweep"
    wall = _walksim(checkout, ["sweep", "scenarios/push_lateral.toml", "--formulations", "fixed,l2,l1,linf",
                               "--directions", str(directions), "--phases", phases, "--steps", steps,
                               "--jobs", str(jobs), "--out", str(stem)])
    with open(f"{stem}.csv", newline="") as f:
        return sum(int(row["runs"]) for row in csv.DictReader(f)), wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkouts", nargs="*", type=Path, default=[ROOT], help="walksim checkouts (default: this one)")
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--steps", default="3", help="the sweep's --steps (default: 3)")
    parser.add_argument("--directions", type=int, default=8, help="the sweep's --directions (default: 8)")
    parser.add_argument("--phases", default="0.25,0.5", help="the sweep's --phases (default: 0.25,0.5)")
    parser.add_argument("--only", choices=["check", "sweep"], help="time one command only")
    a = parser.parse_args()
    checkouts = [c.resolve() for c in a.checkouts]
    commands = [name for name in ("check", "sweep") if a.only in (None, name)]
    rates: dict[tuple[str, Path], list[float]] = {(name, c): [] for name in commands for c in checkouts}
    counts: dict[tuple[str, Path], int] = {}
    for r in range(a.rounds):
        for name in commands:
            for checkout in checkouts:
                with tempfile.TemporaryDirectory() as tmp:
                    if name == "check":
                        runs, wall = check_runs(checkout, a.jobs, Path(tmp))
                    else:
                        runs, wall = sweep_runs(checkout, a.jobs, a.steps, a.directions, a.phases, Path(tmp))
                rates[name, checkout].append(runs / wall)
                counts[name, checkout] = runs
                print(f"round {r + 1} {name:5s} {checkout}: {runs} runs in {wall:.1f} s ({runs / wall:.2f} runs/s)", flush=True)
    cells = a.directions * len(a.phases.split(",")) * 4
    sweep = f"sweep: push_lateral, {cells} cells, steps {a.steps}; " if "sweep" in commands else ""
    print(f"\nmedian of {a.rounds} round(s), --jobs {a.jobs}; {sweep}load average {os.getloadavg()[0]:.1f}")
    for name in commands:
        first = median(rates[name, checkouts[0]])
        for checkout in checkouts:
            rate = median(rates[name, checkout])
            print(f"{name:5s} {str(checkout):40s} {counts[name, checkout]:5d} runs  {rate:6.2f} runs/s  x{rate / first:.2f}")


if __name__ == "__main__":
    main()
