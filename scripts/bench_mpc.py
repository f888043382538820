"""Time one MPC iteration (window + QP build + solve) of every formulation, side by side.

    python scripts/bench_mpc.py [--json OUT] [--repeat R]

Over a whole ``scenarios/paper.toml`` walk (with its push for l2, l1, linf; without for the
fixed-feet problems, which cannot absorb it): for each sample of the walk every variant is timed
in turn on the same state, R times, so that machine noise hits them alike. Prints the median and
p99 in microseconds and the ratio of each median to ``fixed``.

Variants: ``fixed`` (16) with the dedicated box solver (what the pattern generator uses),
``fixed_proxsuite`` (16) with proxsuite's box-constrained dense QP, ``fixed_general`` (15) with
general constraints in Z, ``jerk`` (Herdt et al. 2010 in U), ``l2`` (18), ``l1`` (20), ``linf`` (21);
all but ``fixed`` are solved by proxsuite.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from walksim.lipm_plant import LipmPlant
from walksim.mpc.params import Gains
from walksim.mpc.qp import build_fixed, build_general, build_qp
from walksim.mpc.solve import Solver
from walksim.pattern_generator import PatternGenerator
from walksim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def _walk_states(scenario, formulation: str, push: bool):
    """(pattern generator, [(k, state, planned)]) along a receding-horizon walk."""
    pg = PatternGenerator(scenario.lipm, scenario.mpc, scenario.gains[formulation], scenario.gait)
    plant = LipmPlant(scenario.lipm, scenario.mass, scenario.pushes if push else [])
    samples = []
    for k in range(int(round(scenario.duration / scenario.lipm.T))):
        samples.append((k, plant.state.copy(), pg.planned.copy()))
        plan = pg.plan(k, plant.state)
        if not plan.found:
            break
        plant.step(k * scenario.lipm.T, plan.jerks[0])
    return pg, samples


def _time_one(pg: PatternGenerator, solver: Solver, build, k, state, planned, last_x) -> tuple[float, np.ndarray]:
    """Time window + build + solve; the box solver is warm-started as the pattern generator does."""
    pg.planned[:] = planned
    pg._last_x = last_x
    start = time.perf_counter()
    window = pg.window(k)
    qp = build(window, pg.objective, state)
    solution = solver.solve(qp, pg._warm_start(qp))
    elapsed = (time.perf_counter() - start) * 1e6
    if not solution.found:
        raise RuntimeError(f"{qp.name} failed at k={k}: {solution.status}")
    return elapsed, solution.x


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", metavar="OUT")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "paper.toml"))
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    box, prox = Solver(), Solver(box_solver=False)
    fixed_gains = Gains("fixed")
    groups = {
        "fixed": ("fixed", False, {
            "fixed": (box, lambda w, o, s: build_fixed(w, o, s)),
            "fixed_proxsuite": (prox, lambda w, o, s: build_fixed(w, o, s)),
            "fixed_general": (prox, lambda w, o, s: build_general(w, o, s, fixed_gains)),
            "jerk": (prox, lambda w, o, s: build_general(w, o, s, fixed_gains, jerk=True)),
        }),
    }
    for name in ("l2", "l1", "linf"):
        gains = scenario.gains[name]
        groups[name] = (name, True, {name: (prox, lambda w, o, s, g=gains: build_qp(w, o, s, g))})
    times: dict[str, list[float]] = {}
    for formulation, push, variants in groups.values():
        pg, samples = _walk_states(scenario, formulation, push)
        for _ in range(args.repeat):
            last = {name: None for name in variants}
            for k, state, planned in samples:
                for name, (solver, build) in variants.items():
                    elapsed, last[name] = _time_one(pg, solver, build, k, state, planned, last[name])
                    times.setdefault(name, []).append(elapsed)
    base = float(np.median(times["fixed"]))
    print(f"one MPC iteration (window + QP + solve), N = {scenario.lipm.N}, {args.repeat} passes over {Path(args.scenario).name}")
    print(f"{'variant':<16}{'median us':>10}{'p99 us':>10}{'/ fixed':>9}{'samples':>9}")
    out = {}
    for name, t in times.items():
        med, p99 = float(np.median(t)), float(np.percentile(t, 99))
        out[name] = {"median_us": med, "p99_us": p99}
        print(f"{name:<16}{med:>10.1f}{p99:>10.1f}{med / base:>9.2f}{len(t):>9d}")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
