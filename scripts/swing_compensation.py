"""Experiment: correct the swing sole's target by its measured error, and see touch-down timing and landing.

    python scripts/swing_compensation.py scenarios/walk_forward.toml --formulation fixed --mode trunk [--gain 1]

Modes (``WalkingController.swing_correction`` is overridden here, the controller is not edited):

- ``shipped``: the controller as the scenario configures it (``sim.swing_trunk_correction``,
  ``sim.swing_leg_correction``; give them with ``--set``);
- ``trunk``: the swing target is moved by ``--gain`` times (sole with the IK's q) - (sole with
  the measured floating base and the joints at the IK's targets), on ``--axes``, and its
  orientation turned by the same rotation (unless ``--no-tilt``): what the trunk being lower and
  rolled than the IK assumes (the stance leg giving under load) does to the swing sole;
  ``--leg g`` adds g times the swing leg's own share in height (sole with the joints at their
  targets on the measured base - sole as measured);
- ``full``: moved by ``--gain`` times (sole with the IK's q) - (sole as measured): the trunk's
  share and the swing leg's own tracking error, position only.

The measurement is the state of the tick's estimate. Prints the per-run medians of
``touchdown_timing.py``'s probe.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from statistics import median

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))

import walksim  # noqa: E402
from walksim.control.controller import WalkingController  # noqa: E402
from walksim.planning.footsteps import rotation  # noqa: E402
from walksim.simulate import control_period, make_plant  # noqa: E402


def compensated(mode: str, gain: float, axes: str, leg: float, tilt: bool):
    use = ["xyz".index(a) for a in axes]

    class Compensated(WalkingController):
        name = f"{mode}"

        def swing_correction(self, swing, target, planned):
            if mode == "shipped" or self.q_measured is None:
                return super().swing_correction(swing, target, planned)
            model, data = self.robot.pin_model, self.data
            frame = self.sole_frame_ids[self.footholds.side(swing)]

            def sole(q):
                pin.framesForwardKinematics(model, data, q)
                return data.oMf[frame].copy()

            q_t = self.q_measured.copy()
            q_t[self.robot.pin_q_index] = self.q_ik[self.robot.pin_q_index]
            ik, at_targets, measured = sole(self.q_ik), sole(q_t), sole(self.q_measured)
            rotation_ = target.rotation
            if mode == "trunk":
                offset = ik.translation - at_targets.translation
                if tilt:
                    rotation_ = pin.exp3(gain * pin.log3(ik.rotation @ at_targets.rotation.T)) @ rotation_
            else:
                offset = ik.translation - measured.translation
            translation = target.translation.copy()
            translation[use] += gain * offset[use]
            if mode == "trunk" and leg:
                translation[2] += leg * (at_targets.translation[2] - measured.translation[2])
            return pin.SE3(rotation_, translation)

    return Compensated


def main() -> None:
    from touchdown_timing import TouchdownProbe

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("scenario")
    p.add_argument("--formulation", default="fixed")
    p.add_argument("--mode", choices=("shipped", "trunk", "full"), default="trunk")
    p.add_argument("--gain", type=float, default=1.0)
    p.add_argument("--axes", default="xyz")
    p.add_argument("--leg", type=float, default=0.0, help="trunk: add this fraction of the swing leg's height error")
    p.add_argument("--no-tilt", action="store_true", help="trunk: do not turn the swing sole's orientation target")
    p.add_argument("--set", action="append", default=[])
    args = p.parse_args()
    scenario = walksim.load_scenario(args.scenario, args.set)
    plant = make_plant(scenario, push=False)
    cls = compensated(args.mode, args.gain, args.axes, args.leg, not args.no_tilt)
    ctrl = cls(plant.robot, scenario, args.formulation, plant.reset(), control_period(scenario, plant.timestep))
    probe = TouchdownProbe()
    r = walksim.simulate(scenario, args.formulation, controller=ctrl, observers=[probe], push=False)
    timing = [(s.touchdown_time - s.scheduled_time) * 1e3 for s in r.footsteps]
    first = [(row["first_contact"]["t"] - row["scheduled"]) * 1e3 for row in probe.rows.values() if "first_contact" in row]
    fwd, out, dist = [], [], []
    for s in r.footsteps:
        e = rotation(s.planned[2]).T @ (np.array(s.actual[:2]) - np.array(s.planned[:2]))
        fwd.append(e[0] * 1e3)
        out.append((e[1] if s.side == "left" else -e[1]) * 1e3)
        dist.append(float(np.hypot(*e)) * 1e3)
    moved = [float(np.hypot(s.planned[0] - s.reference[0], s.planned[1] - s.reference[1])) * 1e3 for s in r.footsteps]
    print(f"{r.scenario} {args.formulation} mode={args.mode} gain={args.gain} axes={args.axes} leg={args.leg} "
          f"tilt={not args.no_tilt}: {'FELL' if r.fell else 'WALKED'}"
          f"{f' at {r.fall_time:.2f} s ({r.fall_reason})' if r.fell else ''}; "
          f"touch-down vs schedule median {median(timing):.0f} ms (first contact {median(first):.0f} ms, "
          f"earliest {min(first):.0f}, latest {max(first):.0f}); landing forward {median(fwd):.2f} mm, "
          f"outward {median(out):.2f} mm, distance median {median(dist):.2f} max {max(dist):.2f} mm; "
          f"steps moved from reference max {max(moved):.2f} mm; min ZMP margin {r.zmp_margin_min * 1e3:.1f} mm")


if __name__ == "__main__":
    main()
