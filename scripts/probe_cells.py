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
or HI survived. ``--outcomes`` also prints, per step, the outcome at every impulse of the grid
from LO up (``.`` survived, ``X`` fell), which shows where the holes are.
"""

from __future__ import annotations

import argparse
import os
import statistics
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from walksim.app.search import GRID_NOTE, Found, grid, run_search, scan
from walksim.app.sweep import MAX_IMPULSE, SCAN_STEP, survives

ROOT = Path(__file__).resolve().parents[1]


def limit(job: tuple) -> tuple[Found, dict[float, bool]]:
    """The search's answer [N s] and every tried impulse's outcome for one (scenario, overrides,
    formulation, direction, phase, step, duration, grid): the sweep's scan, or with a grid (lo,
    step, hi) every impulse of it."""
    path, overrides, formulation, direction, phase, step, duration, impulses = job
    base = [*overrides, f"pushes.0.step={step}"]
    search = scan(SCAN_STEP, 0.1, MAX_IMPULSE) if impulses is None else grid(*impulses)
    return run_search(search, lambda x: survives(path, base, formulation, direction, phase, duration, x))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("formulations", help="comma separated")
    parser.add_argument("cells", help="DIR:PHASE, comma separated")
    parser.add_argument("steps", help="support steps, comma separated")
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "push_lateral.toml"))
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--duration", type=float, default=0.1, help="push duration [s]")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--grid", metavar="LO:HI:STEP",
                        help="run every impulse of this grid [N s] instead of the search")
    parser.add_argument("--outcomes", action="store_true",
                        help="with --grid, also print each step's outcome at every impulse (. survived, X fell)")
    args = parser.parse_args()
    if args.outcomes and not args.grid:
        parser.error("--outcomes needs --grid (the search tries only some impulses)")
    forms = args.formulations.split(",")
    cells = [tuple(float(v) for v in c.split(":")) for c in args.cells.split(",")]
    steps = [int(s) for s in args.steps.split(",")]
    path = os.path.abspath(args.scenario)
    impulses = None
    if args.grid:
        lo, hi, step = (float(v) for v in args.grid.split(":"))
        impulses = (lo, step, hi)
    jobs = [(path, tuple(args.set), f, d, p, s, args.duration, impulses)
            for f in forms for d, p in cells for s in steps]
    with ProcessPoolExecutor(args.jobs) as pool:
        results = dict(zip(jobs, pool.map(limit, jobs)))
    if impulses is None:
        print(f"{Path(path).name} {' '.join(args.set)}: largest survived impulse [N s] at steps {args.steps}, median")
    else:
        print(f"{Path(path).name} {' '.join(args.set)}: survived share of {args.grid} [N s] and survival area "
              f"at steps {args.steps}, median")
    for f in forms:
        for d, p in cells:
            found = [results[(path, tuple(args.set), f, d, p, s, args.duration, impulses)] for s in steps]
            median = f"   {statistics.median(n.safe for n, _ in found):.2f}"
            if impulses is None:
                print(f"{f:6s} {d:5g} deg {p:4g}  " + " ".join(f"{n.safe:.2f}" for n, _ in found) + median)
                continue
            notes = "; ".join(f"step {s}: {part}" for s, (n, _) in zip(steps, found)  # (the grid is in the header)
                              for part in n.note.split("; ") if not part.startswith(GRID_NOTE))
            print(f"{f:6s} {d:5g} deg {p:4g}  share " + " ".join(f"{sum(t.values()) / len(t):.2f}" for _, t in found)
                  + "  area " + " ".join(f"{n.safe:.2f}" for n, _ in found) + median
                  + (f"  ({notes})" if notes else ""))
            if args.outcomes:
                for s, (_, tried) in zip(steps, found):
                    print(f"    step {s:2d}  " + "".join("." if tried[x] else "X" for x in sorted(tried)))


if __name__ == "__main__":
    main()
