"""Largest lateral impulse that each formulation survives on the MuJoCo robot, by bisection.

    python scripts/push_limits.py [--scenario scenarios/push_lateral.toml] [--resolution 0.1]

The push: 0.1 s on the torso at mid single support (the scenario's push step, phase 0.5),
towards the swing foot's side (+y in a right single support). Prints, per formulation, the
largest survived impulse [N s], its ratio to `fixed`, and the LIPM bound of a fixed-footstep
controller (the capture point reaching the ZMP box edge: impulse = m * omega * margin, with the
margin of the capture point to the box edge at the push).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from walksim.robot import Robot
from walksim.scenario import load_scenario
from walksim.sweep import survives, largest_survived

ROOT = Path(__file__).resolve().parents[1]


def limit(path: str, formulation: str, resolution: float, duration: float) -> float:
    """Largest survived +y impulse [N s] at phase 0.5 of the scenario's push step."""
    return largest_survived(lambda impulse: survives(path, [], formulation, 90.0, 0.5, duration, impulse),
                            resolution, start=2.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "push_lateral.toml"))
    parser.add_argument("--resolution", type=float, default=0.1, help="[N s]")
    parser.add_argument("--duration", type=float, default=0.1, help="push duration [s]")
    parser.add_argument("--formulations", default="fixed,l2,l1,linf")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    # LIPM bound of fixed footsteps: with the CoM at rest above the right ankle, the capture point
    # may reach the sole's +y edge; impulse = m * omega * edge.
    robot = Robot.load(scenario.model)
    sole = robot.mj_model.geom("r_sole")
    edge = float(sole.pos[1] + sole.size[1])
    bound = robot.mass * scenario.lipm.omega * edge
    limits = {f: limit(args.scenario, f, args.resolution, args.duration) for f in args.formulations.split(",")}
    print(f"largest survived lateral impulse, {args.duration} s push at mid single support ({Path(args.scenario).name})")
    print(f"LIPM bound of fixed footsteps (CoM above the ankle, ZMP at the sole's edge {edge * 1e3:.0f} mm out): {bound:.2f} N s")
    for f, v in limits.items():
        ratio = v / limits["fixed"] if limits.get("fixed") else float("nan")
        print(f"{f:<6} {v:5.2f} N s   x{ratio:4.2f} of fixed   {v / bound * 100:5.0f} % of the LIPM bound")


if __name__ == "__main__":
    main()
