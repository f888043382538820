"""Push limits of each formulation on the ideal LIPM plant, on the paper's gait.

    python scripts/lipm_push_limits.py [--phases 0.25,0.5] [--step 0.05] [--max 2.0] [--set KEY=VALUE ...]

``scenarios/paper.toml`` (the gait, gains and plant of the paper's Sec. VI): its push, +y for
0.1 s in the first right single support, at each phase of that single support, with every
impulse of a grid ``--step``, 2 ``--step``, ... ``--max`` [N s]. Prints, per formulation and phase,
the largest impulse survived below the first fall, the first fall, and any impulse survived
above it (survival need not be monotone in the impulse; the grid shows it if it is not). The
runs are the ordinary ``walksim run`` on the LIPM plant (fall: the capture point 0.10 m outside
every foot box of the horizon), one process.

The paper itself reports no push limit: it shows one push, survived by (18), (20) and (21).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from walksim.planning.mpc.params import FORMULATIONS
from walksim import simulate
from walksim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper.toml"


def survives(formulation: str, phase: float, impulse: float, duration: float, overrides: list[str]) -> bool:
    scenario = load_scenario(PAPER, [*overrides, f"pushes.0.force=[0.0, {impulse / duration!r}, 0.0]",
                                     f"pushes.0.duration={duration!r}", f"pushes.0.phase={phase!r}"])
    return not simulate(scenario, formulation).fell


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--phases", default="0.25,0.5", help="phases of the first right single support (default 0.25,0.5)")
    parser.add_argument("--step", type=float, default=0.05, help="impulse grid step [N s] (default 0.05)")
    parser.add_argument("--max", type=float, default=2.0, help="largest impulse of the grid [N s] (default 2.0)")
    parser.add_argument("--duration", type=float, default=0.1, help="push duration [s] (default 0.1, the paper's scenario)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scenario key (repeatable), e.g. mpc.double_support='hull'")
    args = parser.parse_args()
    phases = [float(p) for p in args.phases.split(",")]
    grid = np.round(np.arange(1, int(round(args.max / args.step)) + 1) * args.step, 10)
    print(f"{PAPER.name}: +y push of {args.duration:g} s in the first right single support; impulse grid "
          f"{args.step:g} to {args.max:g} N s" + (f"; {', '.join(args.set)}" if args.set else ""))
    print(f"{'formulation':12s} {'phase':>5s}  {'survives':>9s}  {'falls at':>9s}  survived above the first fall")
    for phase in phases:
        for formulation in FORMULATIONS:
            ok = [survives(formulation, phase, float(x), args.duration, args.set) for x in grid]
            first_fall = next((i for i, o in enumerate(ok) if not o), None)
            last_ok = grid[first_fall - 1] if first_fall else (0.0 if first_fall == 0 else grid[-1])
            falls = f"{grid[first_fall]:9.2f}" if first_fall is not None else f"{'> max':>9s}"
            above = [f"{x:.2f}" for x, o in zip(grid[(first_fall or len(grid)) :], ok[(first_fall or len(grid)) :]) if o]
            print(f"{formulation:12s} {phase:5.2f}  {last_ok:9.2f}  {falls}  {', '.join(above) or '-'}")


if __name__ == "__main__":
    main()
