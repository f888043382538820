"""The bound of Sec. V-E on xi over the walk envelope: the least xi that keeps l1 and linf on the reference.

    python scripts/xi_envelope.py [--set KEY=VALUE ...] [--steps 20]

For every gait of ``walksim envelope``'s default grid, unpushed, on the ideal plant (the schema's
defaults otherwise): the largest xi bound over the run (``RunResult.xi_bound['max']``, the dual norm
of the fixed-feet QP's multipliers: l-infinity for l1's S = {x, y, -x, -y}, l1 for linf's S = I;
docs/numerics.md) of l1 and linf, each run with xi far above it (1e9) so that the steps stay on
their references and the bound is theirs. Below the bound the formulation moves steps unpushed.
"""

from __future__ import annotations

import argparse
from walksim.app.envelope import cell_scenario, default_grid
from walksim.simulate import simulate


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--set", action="append", default=[], help="KEY=VALUE, over the schema's defaults")
    p.add_argument("--steps", type=int, default=20)
    args = p.parse_args()
    print(f"{'gait':28s} {'l1':>8s} {'linf':>8s}   (largest xi bound over the run)")
    largest = {"l1": 0.0, "linf": 0.0}
    for g in default_grid():
        row = {}
        for f in largest:
            sc = cell_scenario(g, None, ["plant='lipm'", *args.set, f"formulations.{f}.xi=1e9"], args.steps)
            row[f] = simulate(sc, f, push=False).xi_bound["max"]
            largest[f] = max(largest[f], row[f])
        print(f"{g.label:28s} {row['l1']:8.0f} {row['linf']:8.0f}")
    print(f"{'largest':28s} {largest['l1']:8.0f} {largest['linf']:8.0f}")


if __name__ == "__main__":
    main()
