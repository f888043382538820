"""Trace one pushed run on the MuJoCo robot: where the legs could not follow the plan.

    python scripts/trace_push.py FORMULATION DIRECTION_DEG PHASE IMPULSE STEP [--scenario FILE] [--set KEY=VALUE ...]

The push: 0.1 s on the scenario's push body, ``IMPULSE`` [N s] in the world direction
``DIRECTION_DEG`` at ``PHASE`` of the single support of ``STEP``. Prints, from the push on, the
leg joints whose IK target sat at a joint bound (and when), the ticks where the IK missed its
targets by more than 1 mm, the ticks where neither sole carried 5 N (a hop), and each step
landed from the push on (reference, planned and actual x, y [mm], touch-down and scheduled
times [s], how far it slid while it supported the robot [mm]).
"""

from __future__ import annotations

import argparse

import numpy as np

from walksim.app.sweep import push_overrides
from walksim.scenario import load_scenario
from walksim.simulate import Observer, simulate


class _Trace(Observer):
    def __init__(self):
        self.rows = []

    def start(self, scenario, plant, controller):
        self.robot = plant.robot

    def tick(self, record):
        robot, targets = self.robot, record.command.joint_targets
        at_bound = np.flatnonzero((targets <= robot.joint_lower + 1e-4) | (targets >= robot.joint_upper - 1e-4))
        self.rows.append((record.time, [robot.joint_names[j] for j in at_bound], record.plan.ik_residual,
                          sum(record.contact.force_by_side.values())))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("formulation")
    parser.add_argument("direction", type=float)
    parser.add_argument("phase", type=float)
    parser.add_argument("impulse", type=float)
    parser.add_argument("step", type=int)
    parser.add_argument("--scenario", default="scenarios/push_lateral.toml")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario, push_overrides(args.direction, args.phase, 0.1, args.impulse)
                             + [f"pushes.0.step={args.step}"] + args.set)
    trace = _Trace()
    result = simulate(scenario, args.formulation, observers=[trace])
    start = scenario.pushes[0].start
    print(f"{args.formulation} {args.impulse} N s at {args.direction:g} deg, phase {args.phase} of step {args.step}: "
          + (f"fell at {result.fall_time:.2f} s ({result.fall_reason})" if result.fell else "no fall"))
    rows = [r for r in trace.rows if r[0] >= start]
    bounds: dict[str, list[float]] = {}
    for t, names, *_ in rows:
        for n in names:
            if "shoulder" not in n and "elbow" not in n:
                bounds.setdefault(n, []).append(t)
    for n, ts in bounds.items():
        print(f"  {n} at a bound: {len(ts)} ticks, {ts[0]:.2f}-{ts[-1]:.2f} s")
    missed = [(t, res) for t, _, res, *_ in rows if res > 1e-3]
    print(f"  IK residual > 1 mm: {len(missed)} ticks" + (f", largest {max(r for _, r in missed) * 1e3:.1f} mm at "
                                                          f"{max(missed, key=lambda x: x[1])[0]:.2f} s" if missed else ""))
    air = [t for t, _, _, force in rows if force < 5.0]
    print(f"  both soles under 5 N: {len(air)} ticks" + (f", {air[0]:.2f}-{air[-1]:.2f} s" if air else ""))
    for rec in result.footsteps:
        if rec.touchdown_time >= start - 0.1:
            print(f"  #{rec.index} {rec.side:5s} ref ({rec.reference[0] * 1e3:6.1f}, {rec.reference[1] * 1e3:6.1f}) "
                  f"planned ({rec.planned[0] * 1e3:6.1f}, {rec.planned[1] * 1e3:6.1f}) "
                  f"actual ({rec.actual[0] * 1e3:6.1f}, {rec.actual[1] * 1e3:6.1f}) "
                  f"touch-down {rec.touchdown_time:.2f} (scheduled {rec.scheduled_time:.2f}), slid {rec.slid * 1e3:.0f} mm")


if __name__ == "__main__":
    main()
