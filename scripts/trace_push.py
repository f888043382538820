"""Trace one pushed run on the MuJoCo robot: where the legs could not follow the plan.

    python scripts/trace_push.py FORMULATION DIRECTION_DEG PHASE IMPULSE STEP [--scenario FILE] [--set KEY=VALUE ...]
                                 [--ticks T0 T1]

The push: 0.1 s on the scenario's push body, ``IMPULSE`` [N s] in the world direction
``DIRECTION_DEG`` at ``PHASE`` of the single support of ``STEP``. Prints, from the push on, the
leg joints whose IK target sat at a joint bound (and when), the ticks where the IK missed its
targets by more than 1 mm, the ticks where neither sole carried 5 N (a hop), and each step
landed from the push on (reference, planned and actual x, y [mm], touch-down and scheduled
times [s], how far it slid while it supported the robot [mm]). ``--ticks T0 T1`` also prints
every control tick between T0 and T1 [s]: each sole's position in the world [mm] and roll [deg]
(as MuJoCo has it), the force each sole carries [N], where the plan has the step in swing (or
the one that landed last) [mm], MuJoCo's CoM [mm], the IK's residual [mm] and the torso's tilt [deg].
"""

from __future__ import annotations

import argparse

import numpy as np

from walksim.app.sweep import push_overrides
from walksim.scenario import load_scenario
from walksim.simulate import Observer, simulate


class _Trace(Observer):
    def __init__(self, ticks: tuple[float, float] | None = None):
        self.rows = []
        self.ticks = ticks

    def start(self, scenario, plant, controller):
        self.robot, self.plant, self.controller = plant.robot, plant, controller

    def tick(self, record):
        # half a microsecond either side: tick times are sums of periods, not the decimals typed
        if self.ticks is not None and self.ticks[0] - 5e-7 <= record.time <= self.ticks[1] + 5e-7:
            print(self._tick_line(record))
        robot, targets = self.robot, record.command.joint_targets
        at_bound = np.flatnonzero((targets <= robot.joint_lower + 1e-4) | (targets >= robot.joint_upper - 1e-4))
        self.rows.append((record.time, [robot.joint_names[j] for j in at_bound], record.plan.ik_residual,
                          sum(record.contact.force_by_side.values())))

    def _tick_line(self, record) -> str:
        data, footholds = self.plant.data, record.plan.footholds
        soles = []
        for side, site in (("L", "l_sole"), ("R", "r_sole")):
            s = data.site(site)
            R = s.xmat.reshape(3, 3)
            soles.append(f"{side} ({s.xpos[0] * 1e3:6.1f}, {s.xpos[1] * 1e3:6.1f}, {s.xpos[2] * 1e3:5.1f}) "
                         f"roll {np.degrees(np.arctan2(R[2, 1], R[2, 2])):5.1f}")
        force = record.after.sole_force
        step = self.controller.swing_step(record.time)
        step = max(footholds.landed_pose) if step is None else step
        plan = footholds.pose_in_world(step)
        com = self.plant.com_in_world()
        return (f"  {record.time:5.2f} {'  '.join(soles)}  force L {force.get('left', 0.0):5.1f} R {force.get('right', 0.0):5.1f}"
                f"  step {step} at ({plan[0] * 1e3:6.1f}, {plan[1] * 1e3:6.1f})  CoM ({com[0] * 1e3:6.1f}, {com[1] * 1e3:6.1f})"
                f"  IK {record.plan.ik_residual * 1e3:5.1f}  tilt {self.plant.torso_tilt():4.1f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("formulation")
    parser.add_argument("direction", type=float)
    parser.add_argument("phase", type=float)
    parser.add_argument("impulse", type=float)
    parser.add_argument("step", type=int)
    parser.add_argument("--scenario", default="scenarios/push_lateral.toml")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--ticks", type=float, nargs=2, metavar=("T0", "T1"), help="print every tick in [T0, T1] [s]")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario, push_overrides(args.direction, args.phase, 0.1, args.impulse)
                             + [f"pushes.0.step={args.step}"] + args.set)
    trace = _Trace(None if args.ticks is None else tuple(args.ticks))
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
