"""Time one MPC iteration (window + QP build + solve) of every formulation, side by side.

    python scripts/bench_mpc.py [--json OUT] [--repeat R]

Over a whole ``scenarios/paper.toml`` walk (with its push for l2, l1, linf; without for the
fixed-feet problems, which cannot absorb it): every variant solves the same states, one pass over
the walk at a time, the variants taking turns pass by pass, R times, so that machine noise hits
them alike. Prints the median and
p99 in microseconds and the ratio of each median to ``fixed``, once with walksim's own solvers
(what the pattern generator uses: the box solver for the bound-only ``fixed``, the dual
active-set solver for the others) and once with proxsuite for every variant (its box-constrained
dense QP for ``fixed``), so that each column compares the formulations with one solver.

``fixed`` with the own solvers is timed as the pattern generator runs it: ``PatternGenerator.plan``,
one compiled call for window, QP, box solve and the plan's ZMP and jerks (``walksim.planning.mpc.fused``);
every other variant as window + QP build + solve (without the maps to the plan's ZMP and jerks),
among them ``fixed_3calls``: (16) built by ``build_fixed`` and solved by the generic box solver,
the way ``fixed`` ran before the fused iteration.

Variants: ``fixed`` (16), ``fixed_general`` (15) with general constraints in Z, ``jerk`` (Herdt
et al. 2010 in U), ``l2`` (18), ``l1`` (20), ``linf`` (21). With ``--json`` it writes each name to its
``median_us`` and ``p99_us`` with the own solvers, and the proxsuite ones under ``NAME_proxsuite``.
A second table splits the own solvers' medians into window, QP build and solve.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from walksim.plants.lipm_plant import LipmPlant
from walksim.planning.mpc.params import Gains
from walksim.planning.mpc.qp import build_fixed, build_general, build_qp
from walksim.qp.solve import Solver
from walksim.planning.pattern_generator import PatternGenerator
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
        plant.integrate(k * scenario.lipm.T, plan.jerks[0])
    return pg, samples


def _time_one(pg: PatternGenerator, solver: Solver, build, k, state, planned, last_x):
    """Time window + build + solve [us] (total and each part); the box solver is warm-started as
    the pattern generator does. Returns (total, (window, QP, solve), x)."""
    pg.footholds.planned = planned
    pg._last_x, pg._last_k = last_x, k - 1
    start = time.perf_counter()
    window = pg.window(k)
    t_window = time.perf_counter()
    qp = build(window, pg.objective, state)
    t_qp = time.perf_counter()
    solution = solver.solve(qp, pg._warm_start(qp, k))
    end = time.perf_counter()
    if not solution.found:
        raise RuntimeError(f"{qp.name} failed at k={k}: {solution.status}")
    parts = ((t_window - start) * 1e6, (t_qp - t_window) * 1e6, (end - t_qp) * 1e6)
    return (end - start) * 1e6, parts, solution.x


def _time_fused(pg: PatternGenerator, k, state, planned, last_x):
    """Time ``pg.plan`` of ``fixed`` [us]: window, QP, box solve and the plan's ZMP and jerks in one
    compiled call (``walksim.planning.mpc.fused``). Returns (total, None, x)."""
    pg.footholds.planned = planned
    pg._last_x, pg._last_k = last_x, k - 1
    start = time.perf_counter()
    plan = pg.plan(k, state)
    end = time.perf_counter()
    if not plan.found:
        raise RuntimeError(f"fixed failed at k={k}: {plan.solution.status}")
    return (end - start) * 1e6, None, plan.solution.x


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", metavar="OUT")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "paper.toml"))
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    own, prox = Solver(), Solver(box_solver=False, backend="proxsuite")
    fixed_gains = Gains("fixed")
    builders = {
        "fixed": lambda w, o, s: build_fixed(w, o, s),
        "fixed_general": lambda w, o, s: build_general(w, o, s, fixed_gains),
        "jerk": lambda w, o, s: build_general(w, o, s, fixed_gains, jerk=True),
    }
    groups = {"fixed": ("fixed", False, {})}
    for name, build in builders.items():
        groups["fixed"][2][name] = (own, build)
        groups["fixed"][2][name + "_proxsuite"] = (prox, build)
    groups["fixed"][2]["fixed_3calls"] = (own, builders["fixed"])  # window, (16), generic box solver
    for name in ("l2", "l1", "linf"):
        gains = scenario.gains[name]
        build = lambda w, o, s, g=gains: build_qp(w, o, s, g)
        groups[name] = (name, True, {name: (own, build), name + "_proxsuite": (prox, build)})
    times: dict[str, list[float]] = {}
    parts: dict[str, list[tuple[float, float, float]]] = {}
    for formulation, push, variants in groups.values():
        pg, samples = _walk_states(scenario, formulation, push)
        # One pass over the walk per variant, as in a receding-horizon loop, the variants taking
        # turns pass by pass (interleaving them sample by sample let the larger problems' memory
        # traffic slow the smaller ones down: fixed 10.8 us alone, 17 us between fixed_general
        # and jerk).
        for _ in range(args.repeat):
            for name, (solver, build) in variants.items():
                last = None
                for k, state, planned in samples:
                    if name == "fixed":
                        elapsed, split, last = _time_fused(pg, k, state, planned, last)
                    else:
                        elapsed, split, last = _time_one(pg, solver, build, k, state, planned, last)
                    times.setdefault(name, []).append(elapsed)
                    if split is not None:
                        parts.setdefault(name, []).append(split)
    out = {name: {"median_us": float(np.median(t)), "p99_us": float(np.percentile(t, 99))} for name, t in times.items()}
    print(f"one MPC iteration (window + QP + solve), N = {scenario.lipm.N}, {args.repeat} passes over {Path(args.scenario).name}")
    print(f"{'':<14}{'own solvers':^28}{'proxsuite':^28}")
    print(f"{'variant':<14}" + f"{'median us':>10}{'p99 us':>9}{'/ fixed':>9}" * 2 + f"{'samples':>9}")
    base, base_prox = out["fixed"]["median_us"], out["fixed_proxsuite"]["median_us"]
    for name in ("fixed", "fixed_general", "jerk", "l2", "l1", "linf"):
        a, b = out[name], out[name + "_proxsuite"]
        print(f"{name:<14}{a['median_us']:>10.1f}{a['p99_us']:>9.1f}{a['median_us'] / base:>9.2f}"
              f"{b['median_us']:>10.1f}{b['p99_us']:>9.1f}{b['median_us'] / base_prox:>9.2f}{len(times[name]):>9d}")
    a = out["fixed_3calls"]
    print(f"{'fixed_3calls':<14}{a['median_us']:>10.1f}{a['p99_us']:>9.1f}{a['median_us'] / base:>9.2f}"
          f"{'':>28}{len(times['fixed_3calls']):>9d}   (16) as three calls, generic box solver")
    print("\nwhere the time goes with the own solvers (median us): the window is the same for every variant")
    print(f"{'variant':<14}{'window':>9}{'QP build':>10}{'solve':>9}")
    print(f"{'fixed':<14}   (one compiled call, walksim.planning.mpc.fused, with the plan's ZMP and jerks)")
    for name in ("fixed_3calls", "fixed_general", "jerk", "l2", "l1", "linf"):
        w, b, sv = np.median(np.array(parts[name]), axis=0)
        print(f"{name:<14}{w:>9.1f}{b:>10.1f}{sv:>9.1f}")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
