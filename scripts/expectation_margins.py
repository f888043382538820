"""How far each scenario's pushes are from each formulation's survival limit.

    python scripts/expectation_margins.py [scenarios/*.toml] [--resolution 0.05]

For every scenario with pushes and every formulation, bisects the factor by which all the
scenario's push forces can be scaled before the outcome flips (from the scenario as written,
factor 1). A `no_fall` expectation is robust when the limit factor is >= 1.25 (the push is at
least 20 % below the limit); a `fall` one when it is <= 0.8. Survival is not always monotone in
the impulse, so the bisection reports one crossing, not a guarantee.
"""

from __future__ import annotations

import argparse
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from walksim import simulate
from walksim.scenario import load_scenario
from walksim.app.sweep import largest_survived

ROOT = Path(__file__).resolve().parents[1]


def _survives(path: str, formulation: str, factor: float) -> bool:
    sc = load_scenario(path)
    overrides = [f"pushes.{i}.force=[{', '.join(f'{v * factor:.9g}' for v in p.force_in_world)}]" for i, p in enumerate(sc.pushes)]
    return not simulate(load_scenario(path, overrides), formulation).fell


def limit_factor(job) -> tuple[str, str, float, str]:
    path, formulation, resolution = job
    factor = largest_survived(lambda f: _survives(path, formulation, f), resolution, start=1.0, ceiling=16.0)
    return Path(path).stem, formulation, factor, load_scenario(path).expect.get(formulation, "-")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("files", nargs="*")
    parser.add_argument("--resolution", type=float, default=0.05)
    args = parser.parse_args()
    files = args.files or [str(p) for p in sorted((ROOT / "scenarios").glob("*.toml"))]
    jobs = [(f, form, args.resolution) for f in files if load_scenario(f).pushes
            for form in ("fixed", "l2", "l1", "linf")]
    with ProcessPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        rows = list(pool.map(limit_factor, jobs))
    print(f"{'scenario':<22}{'formulation':<12}{'expected':<10}{'limit factor':>13}  robust")
    for name, form, factor, expected in rows:
        robust = factor >= 1.25 if expected == "no_fall" else factor <= 0.8 if expected == "fall" else None
        print(f"{name:<22}{form:<12}{expected:<10}{factor:>13.2f}  {'yes' if robust else 'NO'}")


if __name__ == "__main__":
    main()
