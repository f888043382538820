"""Your own controller in walksim's loop: stand still, holding the posture first measured.

    python scripts/custom_controller.py [SCENARIO] [--duration 4.0] [--no-push]

A controller has a ``period`` [s] (a whole number of the plant's steps) and turns each
``Measurement`` into a ``Command``; ``walksim.simulate`` runs it with the scenario's plant and
pushes and returns the same result as the shipped controllers.
"""

import argparse
from pathlib import Path

import numpy as np

import walksim


class StandStill:
    """Every joint held where it was at the first tick."""

    name = "stand_still"
    period = 0.01  # [s]

    def __init__(self):
        self.hold = None  # (nu,) joint targets [rad]

    def step(self, measurement: walksim.Measurement) -> walksim.Command:
        if self.hold is None:
            self.hold = measurement.joint_positions.copy()
        return walksim.Command(joint_targets=self.hold, joint_velocities=np.zeros_like(self.hold))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("scenario", nargs="?", default=Path(__file__).parents[1] / "scenarios" / "push_lateral.toml")
    parser.add_argument("--duration", type=float, default=4.0, help="[s]")
    parser.add_argument("--no-push", action="store_true", help="drop the scenario's pushes")
    args = parser.parse_args()
    scenario = walksim.load_scenario(args.scenario, [f"duration={args.duration}"], pushes=not args.no_push)
    print(walksim.simulate(scenario, controller=StandStill()).summary())
