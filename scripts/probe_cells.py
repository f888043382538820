"""Push limits of a few chosen cells of the frontier, as ``walksim sweep`` searches them.

    python scripts/probe_cells.py FORMULATIONS DIR:PHASE[,DIR:PHASE...] STEPS [--scenario S]
                                  [--set KEY=VALUE ...] [--jobs 2]

    python scripts/probe_cells.py fixed,l1 45:0.25,90:0.25,135:0.25,90:0.5 3,5,7 --set sim.phase_reset=true

A probe of a variant on the cells it is meant for, before the whole frontier: each cell (push
direction [deg, world], phase of the single support) at each step is searched with the sweep's
own scan (0.25 N s, refined to 0.1 N s, up to 10 N s) on the scenario's 0.1 s push, and the line
gives the limit at each step and their median [N s]. Not a substitute for the frontier: a
variant is kept or rejected on the frontier's sums (docs/push_recovery.md).

    python scripts/probe_cells.py fixed,l1 45:0.25,90:0.5 3,5,7 --grid 2.0:4.5:0.05

``--grid LO:HI:STEP`` runs every impulse of that grid instead of the search, since near the limit
survival is not monotone in the impulse (holes: a run falls at 3.3 N s and survives 3.25 and
3.35-3.45), so the searched limit depends on which impulses the scan happens to try. Per cell
and step it prints the survived share of the grid and the survival area (``walksim.app.search.grid``,
as ``walksim sweep --grid-from``): LO + STEP times (the survived grid points - 1), the largest
impulse that a survival monotone in the impulse, with the same count, would reach, which is what
the search's limit means. Each line ends with the median over the steps, and says where LO fell
or HI survived.
"""

from __future__ import annotations

import argparse
import os
import statistics
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from walksim.app.search import grid, run_search, scan
from walksim.app.sweep import MAX_IMPULSE, SCAN_STEP, survives

ROOT = Path(__file__).resolve().parents[1]


def limit(job: tuple) -> float:
    """The largest survived impulse [N s] of one (scenario, overrides, formulation, direction,
    phase, step, duration)."""
    path, overrides, formulation, direction, phase, step, duration = job
    base = [*overrides, f"pushes.0.step={step}"]
    found, _ = run_search(scan(SCAN_STEP, 0.1, MAX_IMPULSE),
                          lambda x: survives(path, base, formulation, direction, phase, duration, x))
    return found.safe


def survived(job: tuple) -> bool:
    """Whether one (scenario, overrides, formulation, direction, phase, step, duration, impulse)
    survives."""
    path, overrides, formulation, direction, phase, step, duration, impulse = job
    return survives(path, [*overrides, f"pushes.0.step={step}"], formulation, direction, phase, duration, impulse)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("formulations", help="comma separated")
    parser.add_argument("cells", help="DIR:PHASE, comma separated")
    parser.add_argument("steps", help="support steps, comma separated")
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "push_lateral.toml"))
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--duration", type=float, default=0.1, help="push duration [s]")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--grid", metavar="LO:HI:STEP", help="run every impulse of this grid [N s] instead of the search")
    args = parser.parse_args()
    forms = args.formulations.split(",")
    cells = [tuple(float(v) for v in c.split(":")) for c in args.cells.split(",")]
    steps = [int(s) for s in args.steps.split(",")]
    path = os.path.abspath(args.scenario)
    jobs = [(path, tuple(args.set), f, d, p, s, args.duration) for f in forms for d, p in cells for s in steps]
    if args.grid:
        lo, hi, step = (float(v) for v in args.grid.split(":"))
        impulses = next(grid(lo, step, hi))  # the search asks for every impulse at once
        runs = [(*job, x) for job in jobs for x in impulses]
        with ProcessPoolExecutor(args.jobs) as pool:
            outcome = dict(zip(runs, pool.map(survived, runs, chunksize=4)))
        print(f"{Path(path).name} {' '.join(args.set)}: survived share of {args.grid} [N s] and survival area "
              f"at steps {args.steps}, median")
        for f in forms:
            for d, p in cells:
                shares, found = [], []
                for s in steps:
                    ok = {x: outcome[(path, tuple(args.set), f, d, p, s, args.duration, x)] for x in impulses}
                    shares.append(sum(ok.values()) / len(ok))
                    found.append(run_search(grid(lo, step, hi), ok.__getitem__)[0])
                notes = "; ".join(f"step {s}: {n.note}" for s, n in zip(steps, found) if n.note)
                print(f"{f:6s} {d:5g} deg {p:4g}  share " + " ".join(f"{v:.2f}" for v in shares)
                      + "  area " + " ".join(f"{n.safe:.2f}" for n in found)
                      + f"   {statistics.median(n.safe for n in found):.2f}" + (f"  ({notes})" if notes else ""))
        return
    with ProcessPoolExecutor(args.jobs) as pool:
        limits = dict(zip(jobs, pool.map(limit, jobs)))
    print(f"{Path(path).name} {' '.join(args.set)}: largest survived impulse [N s] at steps {args.steps}, median")
    for f in forms:
        for d, p in cells:
            values = [limits[(path, tuple(args.set), f, d, p, s, args.duration)] for s in steps]
            print(f"{f:6s} {d:5g} deg {p:4g}  " + " ".join(f"{v:.2f}" for v in values)
                  + f"   {statistics.median(values):.2f}")


if __name__ == "__main__":
    main()
