"""What one coordinate of one planned step is worth to the footstep QP, through a pushed run.

    python scripts/pin_step.py FORMULATION DIRECTION_DEG PHASE IMPULSE STEP PINNED_STEP [--axis y]
                               [--scenario FILE] [--set KEY=VALUE ...] [--from T]

The push as ``trace_push.py``'s (0.1 s, ``IMPULSE`` [N s] towards ``DIRECTION_DEG`` at ``PHASE``
of the single support of ``STEP``). At every footstep plan (the formulation's QP, l2, l1 or linf)
from the push on in which ``PINNED_STEP`` is variable, prints the displacement dF of each
variable step from its reference [mm] and, with linf, its w [mm]; where the pinned step's
coordinate ``--axis`` (plan frame) is displaced by more than 3 mm, the same QP is solved again
(proxsuite) with that coordinate held at its reference: the rise of the QP's objective (its
scaled units; the objective lacks its constant terms, so only rises compare, not ratios to it),
the part of it that the mu term accounts for, and the pinned plan's dF. A rise near zero means
the QP was all but indifferent to where it put that coordinate. The coordinate must be its own
footstep variables (S = I for linf, axis directions for l1): otherwise the step is skipped.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np

from walksim.app.sweep import push_overrides
from walksim.qp.solve import Solver
from walksim.scenario import load_scenario
from walksim.simulate import Observer, simulate

ROOT = Path(__file__).resolve().parents[1]


class _Plans(Observer):
    """Keeps (time [s], the footstep QP's Plan) of every re-plan's variable-feet solve."""

    def __init__(self):
        self.plans, self.time = [], 0.0

    def start(self, scenario, plant, controller):
        pg, plan = controller.pg, controller.pg.plan

        def kept(k, state, first_period=None, swing_interval=None, feet_fixed=False, swing_reach=None):
            result = plan(k, state, first_period, swing_interval, feet_fixed, swing_reach)
            if not feet_fixed:
                self.plans.append((self.time, result))
            return result

        pg.plan = kept

    def tick(self, record):
        self.time = record.time  # the re-plans of the next tick come after this record


def _steps(steps, dF) -> str:
    return " ".join(f"{s}:({d[0] * 1e3:6.1f},{d[1] * 1e3:6.1f})" for s, d in zip(steps, dF))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for name, kind in (("formulation", str), ("direction", float), ("phase", float), ("impulse", float),
                       ("step", int), ("pinned_step", int)):
        parser.add_argument(name, type=kind)
    parser.add_argument("--axis", choices=("x", "y"), default="y")
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "push_lateral.toml"))
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--from", dest="start", type=float, default=None, help="first time printed [s] (default: the push)")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario, push_overrides(args.direction, args.phase, 0.1, args.impulse)
                             + [f"pushes.0.step={args.step}"] + args.set)
    plans = _Plans()
    result = simulate(scenario, args.formulation, observers=[plans])
    print(f"{args.formulation} {args.impulse} N s at {args.direction:g} deg, phase {args.phase} of step {args.step}: "
          + (f"fell at {result.fall_time:.2f} s ({result.fall_reason})" if result.fell else "no fall"))
    start = scenario.pushes[0].start if args.start is None else args.start
    axis, solver = "xy".index(args.axis), Solver(backend="proxsuite")
    for t, plan in plans.plans:
        if t < start - 1e-9:
            continue
        window, qp = plan.problem()
        steps = [int(s) for s in window.variable_steps]
        if args.pinned_step not in steps:
            continue
        x = plan.solution.x
        dF = (qp.dF_map @ x).reshape(-1, 2)
        dV = np.flatnonzero(np.any(qp.dF_map != 0.0, axis=0))  # the footstep variables (dF = dF_map x)
        w = f" w {', '.join(f'{v * 1e3:.1f}' for v in x[dV.max() + 1:])} mm" if qp.name == "linf" and len(dV) else ""
        print(f"{t:5.2f} s{w}  dF [mm] {_steps(steps, dF)}")
        row = 2 * steps.index(args.pinned_step) + axis
        if abs(dF[row // 2, axis]) <= 3e-3:
            continue
        pin = np.flatnonzero(np.abs(qp.dF_map[row]) > 0.0)  # the dV that make up this coordinate
        if np.any(qp.dF_map[row ^ 1, pin] != 0.0):
            print("        (not pinned: its footstep variables also move the other axis)")
            continue
        lb, ub = qp.lb.copy(), qp.ub.copy()
        lb[pin], ub[pin] = 0.0, 0.0
        free, pinned = solver.solve(qp), solver.solve(replace(qp, lb=lb, ub=ub))
        if not (free.found and pinned.found):
            print(f"        pinned: solved {free.found} (free) {pinned.found} (pinned)")
            continue
        cost = lambda v: 0.5 * v @ qp.H @ v + qp.g @ v  # noqa: E731
        rise = cost(pinned.x) - cost(free.x)
        dF_pinned = (qp.dF_map @ pinned.x).reshape(-1, 2)
        mu = qp.H[pin[0], pin[0]]  # the scaled mu of every footstep variable
        mu_part = 0.5 * mu * (pinned.x[dV] @ pinned.x[dV] - free.x[dV] @ free.x[dV])
        print(f"        pinned {args.axis} of step {args.pinned_step}: objective {rise:+.2e} (the mu term's part"
              f" {mu_part:+.2e}), dF [mm] {_steps(steps, dF_pinned)}")


if __name__ == "__main__":
    main()
