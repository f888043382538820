"""Largest lateral impulse that each formulation survives on the MuJoCo robot, by bisection.

    python scripts/push_limits.py [--scenario scenarios/push_lateral.toml] [--resolution 0.1]
                                  [--replan-rates 10,50] [--steps 3,4,5,6,7] [--scan 0.05]

The push: 0.1 s on the torso at mid single support of a support step (the scenario's push step,
or each of ``--steps``), towards the swing foot's side (+y in a right single support, -y in a left
one, when walking along +x). Prints, per formulation, re-planning rate (``sim.replan_rate``; 10 Hz
is once per sample T) and step, the largest survived impulse [N s], its ratio to `fixed` at the
same rate and step, the median of those ratios over the steps, and two LIPM yardsticks: the
bound of a fixed-footstep controller on its stance sole alone (the capture point reaching the
sole's edge: impulse = m * omega * edge, with the CoM at rest above the ankle), and, per step,
the bound with the next step (``walksim.planning.capture``: the CoM state measured at the push's start
on the robot walking without it, the ZMP at the stance sole's edge until the scheduled
touch-down, the capture point then inside the next sole), with that sole at its reference and
placed the safety zone's outward reach (0.06 m) further out, beside the measured gain of each
formulation over `fixed`. The bisection assumes that survival is monotone in
the impulse; near the limit it is not always (a failure can sit between two survived impulses),
so one limit is good to a few tenths of N s; several steps show the spread. ``--scan STEP`` also
runs every impulse of a grid and prints where each formulation first falls, and the pattern of
outcomes around its limit.
"""

from __future__ import annotations

import argparse
import math
from multiprocessing import Pool
from pathlib import Path
from statistics import median

import numpy as np

from pendulum_gain import StateAtPush, yardstick
from walksim.app.sweep import largest_survived, survives
from walksim.planning.capture import sole_extent
from walksim.planning.footsteps import reference_footsteps
from walksim.plants.robot import Robot
from walksim.scenario import load_scenario
from walksim.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]


def limit(args) -> float:
    """Largest survived lateral impulse [N s] at phase 0.5 of the step's single support."""
    path, formulation, rate, step, direction, resolution, duration = args
    return largest_survived(lambda impulse: _survives((path, formulation, rate, step, direction, duration, impulse)),
                            resolution, start=2.0)


def lateral_direction(scenario, step: int) -> float:
    """[deg] in the world: towards the swing foot's side during the single support of ``step``
    (the support sole's lateral axis, + for a right support)."""
    support = reference_footsteps(scenario.gait)[step]
    return math.degrees(support.yaw) + (90.0 if support.side == "right" else -90.0)


def lipm_with_next_step(args) -> tuple[float, float]:
    """The LIPM yardstick [N s] at this step (``pendulum_gain.yardstick``): the largest impulse of
    the push, with the CoM state measured at its start time on the robot walking without it
    (``fixed``), the ZMP at the stance sole's edge until the swing sole's scheduled touch-down and
    the capture point then inside the soles' hull (sideways towards the swing foot: inside the
    swing sole) with that sole at its reference; and the same with it ``displacement`` [m] further
    out along the push."""
    path, step, direction, duration, displacement = args
    scenario = load_scenario(path, [f"pushes.0.step={step}", "pushes.0.phase=0.5"])
    probe = StateAtPush(scenario.pushes[0].start)
    simulate(scenario, "fixed", observers=[probe], push=False)
    u = np.array([np.cos(np.radians(direction)), np.sin(np.radians(direction))])
    return tuple(yardstick(probe, step, direction, duration, [np.zeros(2), displacement * u]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "push_lateral.toml"))
    parser.add_argument("--resolution", type=float, default=0.1, help="[N s]")
    parser.add_argument("--duration", type=float, default=0.1, help="push duration [s]")
    parser.add_argument("--formulations", default="fixed,l2,l1,linf")
    parser.add_argument("--replan-rates", default="10,50", help="[Hz], comma separated")
    parser.add_argument("--steps", default="", help="support steps to push in, comma separated (default: the "
                        "scenario's push step)")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--scan", type=float, default=0.0, metavar="STEP",
                        help="[N s] also run every impulse from --scan-from to 1.1 x the largest limit in these steps, "
                             "and print where each formulation first falls (survival is not monotone near a limit)")
    parser.add_argument("--scan-from", type=float, default=2.0, help="[N s]")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    pushes = scenario.raw["pushes"]
    if not pushes or pushes[0]["step"] is None:
        parser.error(f"{args.scenario}: pushes.0.step: the scenario's first push must be timed by a step and phase")
    steps = [int(s) for s in args.steps.split(",")] if args.steps else [pushes[0]["step"]]
    directions = {s: lateral_direction(scenario, s) for s in steps}
    # LIPM bound of fixed footsteps: with the CoM at rest above the ankle, the capture point
    # may reach the sole's swing-side edge; impulse = m * omega * edge (the model is symmetric).
    robot = Robot.load(scenario.model)
    sole = robot.mj_model.geom("r_sole")  # its pos is in the foot body frame, whose origin is the ankle
    edge = sole_extent(np.zeros(3), sole.pos[:2], sole.size[:2], np.array([0.0, 1.0]))
    bound = robot.mass * scenario.lipm.omega * edge
    forms = args.formulations.split(",")
    rates = [float(r) for r in args.replan_rates.split(",")]
    cases = [(args.scenario, f, r, s, directions[s], args.resolution, args.duration)
             for r in rates for f in forms for s in steps]
    with Pool(args.jobs) as pool:
        values = pool.map(limit, cases)
    limits = {(c[2], c[1], c[3]): v for c, v in zip(cases, values)}
    print(f"largest survived lateral impulse, {args.duration} s push at mid single support ({Path(args.scenario).name})")
    print(f"LIPM bound of fixed footsteps (CoM above the ankle, ZMP at the sole's edge {edge * 1e3:.0f} mm out): {bound:.2f} N s")
    for r in rates:
        print(f"\nreplan {r:g} Hz" + "".join(f"{f'step {s} ({directions[s]:g} deg)':>26}" for s in steps)
              + ("   median x" if len(steps) > 1 else ""))
        for f in forms:
            cells, ratios = [], []
            for s in steps:
                v, base = limits[(r, f, s)], limits.get((r, "fixed", s))
                ratios.append(v / base if base else float("nan"))
                cells.append(f"{v:6.3f} N s x{ratios[-1]:5.3f} {v / bound * 100:4.0f} %")
            print(f"{f:<13}" + "".join(f"{c:>26}" for c in cells) + (f"   x{median(ratios):5.3f}" if len(steps) > 1 else ""))
    print("(x: ratio to fixed at the same rate and step; %: of the LIPM bound)")
    displacement = scenario.mpc.safety_zone[3] if scenario.mpc.safety_zone is not None else 0.06
    with Pool(args.jobs) as pool:
        yardsticks = pool.map(lipm_with_next_step, [(args.scenario, s, directions[s], args.duration, displacement)
                                                    for s in steps])
    print(f"\nLIPM with the next step (the CoM state measured at the push's start on the robot walking without it; "
          f"ZMP at the stance sole's edge until the scheduled touch-down, the capture point then inside the next sole):")
    r = rates[-1]
    for s, (fixed_feet, stepped_out) in zip(steps, yardsticks):
        gains = ", ".join(f"{f} {limits[(r, f, s)] - limits[(r, 'fixed', s)]:+.2f}" for f in forms
                          if f != "fixed" and (r, "fixed", s) in limits)
        print(f"  step {s}: next sole at its reference {fixed_feet:.2f} N s, {displacement:g} m further out "
              f"{stepped_out:.2f} N s (x{stepped_out / fixed_feet:4.2f}, {stepped_out - fixed_feet:+.2f} N s)"
              + (f"; measured at {r:g} Hz over fixed: {gains}" if gains else ""))
    if args.scan > 0:
        scan(args, forms, rates, steps, directions, max(limits.values()))


def _survives(args) -> bool:
    """Whether the formulation survives the impulse [N s] in this direction [deg] at phase 0.5 of
    the step's single support at this re-planning rate."""
    path, formulation, rate, step, direction, duration, impulse = args
    return survives(path, [f"sim.replan_rate={rate}", f"pushes.0.step={step}"], formulation, direction, 0.5, duration,
                    impulse)


def scan(args, forms: list[str], rates: list[float], steps: list[int], directions: dict, top: float) -> None:
    """Run every impulse of the grid and print, per rate, step and formulation, the first fall, the
    last survived impulse and the pattern ('o' survived, '.' fell), with the ratio of the impulses
    survived without a fall below them to `fixed`'s."""
    grid = [round(args.scan_from + i * args.scan, 9) for i in range(int((1.1 * top - args.scan_from) / args.scan) + 1)]
    jobs = [(args.scenario, f, r, s, directions[s], args.duration, x) for r in rates for s in steps for f in forms
            for x in grid]
    with Pool(args.jobs) as pool:
        outcomes = dict(zip(jobs, pool.map(_survives, jobs)))
    print(f"\nscan {grid[0]:g}..{grid[-1]:g} N s in steps of {args.scan:g} ('o' survived, '.' fell)")
    for r in rates:
        ratios = {f: [] for f in forms}
        for s in steps:
            below = {}
            for f in forms:
                ok = [outcomes[(args.scenario, f, r, s, directions[s], args.duration, x)] for x in grid]
                first_fall = next((x for x, o in zip(grid, ok) if not o), None)
                below[f] = (first_fall - args.scan) if first_fall is not None else grid[-1]
                last = max((x for x, o in zip(grid, ok) if o), default=None)
                ratio = below[f] / below["fixed"] if below.get("fixed") else float("nan")
                ratios[f].append(ratio)
                print(f"{r:g} Hz step {s} {f:<6} no fall up to {below[f]:5.2f} N s (x{ratio:5.3f}), last survived "
                      f"{last if last is not None else float('nan'):5.2f}  {''.join('o' if o else '.' for o in ok)}")
        if len(steps) > 1:
            print(f"{r:g} Hz median over steps {', '.join(str(s) for s in steps)}: "
                  + ", ".join(f"{f} x{median(v):5.3f}" for f, v in ratios.items()))


if __name__ == "__main__":
    main()
