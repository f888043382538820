"""Where sideways steps meet the ankles: per gait and formulation, unpushed, 20 steps.

    python scripts/ankle_roll_bound.py X:Y:YAW:SS [X:Y:YAW:SS ...] [--formulations fixed,l2,l1,linf]
                                       [--set KEY=VALUE ...]

    python scripts/ankle_roll_bound.py 0.08:0.04:0:5 0.08:0.03:0:5 0.08:0.02:0:5 0.08:0.04:0:4

Each gait is ``walksim envelope``'s (step_length [m], step_lateral [m], yaw_per_step [rad],
single support in samples of lipm.T) on the schema's defaults. Prints the outcome, the control
ticks at which either ankle roll's IK target is at its joint bound (within 0.1 mrad: the IK's box
holds it there), and the time airborne (neither sole touching the floor: the run's
``airborne_time``).
"""

from __future__ import annotations

import argparse

import walksim
from walksim.app.envelope import EnvelopeGait, cell_scenario

ANKLE_ROLLS = ("l_ankle_roll", "r_ankle_roll")


class AnkleRollProbe(walksim.Observer):
    def start(self, scenario, plant, controller):
        names = plant.robot.joint_names
        self.index = [names.index(n) for n in ANKLE_ROLLS]
        self.lower, self.upper = plant.robot.joint_lower, plant.robot.joint_upper
        self.at_bound = 0

    def tick(self, record):
        q = record.command.joint_targets
        if any(q[i] <= self.lower[i] + 1e-4 or q[i] >= self.upper[i] - 1e-4 for i in self.index):
            self.at_bound += 1


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("gaits", nargs="+", help="X:Y:YAW:SS")
    p.add_argument("--formulations", default="fixed,l2,l1,linf")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = p.parse_args()
    for text in args.gaits:
        x, y, yaw, ss = text.split(":")
        gait = EnvelopeGait(float(x), float(y), float(yaw), int(ss))
        for formulation in args.formulations.split(","):
            scenario = cell_scenario(gait, None, args.set, 20)
            probe = AnkleRollProbe()
            r = walksim.simulate(scenario, formulation, observers=[probe], push=False)
            ticks = round(r.sim_time * scenario.sim.control_rate)
            print(f"{gait.label:28} {formulation:5} {r.outcome:8} ankle roll target at its bound {probe.at_bound:4d} of "
                  f"{ticks} ticks; airborne {r.airborne_time:.2f} s")


if __name__ == "__main__":
    main()
