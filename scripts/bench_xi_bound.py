"""What the xi bound of Sec. V-E costs per re-plan, beside the re-plan itself.

    python scripts/bench_xi_bound.py [--repeat R]

Over the ``scenarios/paper.toml`` walk of l1 and of linf (with its push, and without), every
re-plan times ``PatternGenerator.plan`` (window, QP build and solve of the formulation) and then
``mpc.xibound.xi_bound`` on the same window and state (the fixed-feet QP with the variable steps
at their reference, built with general constraints and solved by the dual active-set solver, and
the dual norm of its multipliers), alternately, over R passes. Prints the medians and p99 of wall
and CPU time [us] of each, and their ratio.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from walksim.plants.lipm_plant import LipmPlant
from walksim.planning.mpc.xibound import xi_bound
from walksim.planning.pattern_generator import PatternGenerator
from walksim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def one_pass(scenario, formulation: str, push: bool) -> dict[str, list[float]]:
    lipm = scenario.lipm
    pg = PatternGenerator(lipm, scenario.mpc, scenario.gains[formulation], scenario.gait)
    plant = LipmPlant(lipm, scenario.mass, scenario.pushes if push else [])
    out = {"plan_wall": [], "plan_cpu": [], "bound_wall": [], "bound_cpu": []}
    for k in range(int(round(scenario.duration / lipm.T))):
        wall, cpu = time.perf_counter(), time.process_time()
        plan = pg.plan(k, plant.state)
        out["plan_wall"].append(time.perf_counter() - wall)
        out["plan_cpu"].append(time.process_time() - cpu)
        wall, cpu = time.perf_counter(), time.process_time()
        xi_bound(plan.window, pg.objective, plant.state, pg.gains, pg.solver)
        out["bound_wall"].append(time.perf_counter() - wall)
        out["bound_cpu"].append(time.process_time() - cpu)
        plant.integrate(k * lipm.T, plan.jerks[0])
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    scenario = load_scenario(ROOT / "scenarios" / "paper.toml")
    for formulation in ("l1", "linf"):
        for push in (True, False):
            one_pass(scenario, formulation, push)  # compiled kernels loaded
            samples: dict[str, list[float]] = {}
            for _ in range(args.repeat):
                for key, values in one_pass(scenario, formulation, push).items():
                    samples.setdefault(key, []).extend(values)
            s = {k: np.asarray(v) * 1e6 for k, v in samples.items()}
            row = "  ".join(f"{k} median {np.median(v):6.0f} p99 {np.percentile(v, 99):6.0f}" for k, v in s.items())
            ratio = np.median(s["bound_wall"]) / np.median(s["plan_wall"])
            print(f"{formulation:4s} {'push   ' if push else 'no push'}  {row}  [us]  bound / plan {ratio:.2f}")


if __name__ == "__main__":
    main()
