"""Experiment: correct the swing sole's target by its measured error, and see touch-down timing and landing.

    python scripts/swing_compensation.py scenarios/walk_forward.toml --formulation fixed --mode base [--gain 1]

Modes (the controller is subclassed here, not edited):

- ``none``: the shipped controller;
- ``base``: the swing target (x, y, z) is moved by (sole with the IK's q) - (sole with the
  measured floating base and the joints at the IK's targets): what the trunk being lower and
  rolled than the IK assumes (the stance leg giving under load) does to the swing sole;
- ``full``: moved by (sole with the IK's q) - (sole as measured): the base's share and the swing
  leg's own tracking error; ``--joint-gain g`` with ``base`` adds g times the swing leg's own
  share in height (sole with the joints at their targets on the measured base - sole as
  measured).

The measurement is the robot state of the last re-plan (``measure_com``'s qpos), so the correction
is at most one re-plan period old. Prints the per-run medians of ``touchdown_timing.py``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from statistics import median

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))

import walksim.closed_loop as closed_loop  # noqa: E402
from walksim.controller import SOLE_FRAMES, WalkingController  # noqa: E402
from walksim.footsteps import SS  # noqa: E402


def compensated(mode: str, gain: float, axes: str, joint_gain: float = 0.0, tilt: bool = False):
    index = {"x": 0, "y": 1, "z": 2}
    use = [index[a] for a in axes]

    class Compensated(WalkingController):
        _qpos = None
        _tilt = None  # (side, (3, 3) rotation applied to the swing sole's target)

        def control(self, t, com_measured=None):
            """The shipped control(), with the swing sole's target orientation turned by ``_tilt``."""
            import time

            from walksim.ik import IkTargets

            com = self.com_target(t)
            com_ik = com.copy()
            if com_measured is not None:
                com_ik[:2] += self.com_feedback * (com[:2] - com_measured[:2])
            feet = self.feet_targets(t)
            self.feet_commanded = feet
            yaw = sum(float(f[3]) for f in feet.values()) / len(feet)
            poses = {}
            for side, f in feet.items():
                R = pin.rpy.rpyToMatrix(0.0, 0.0, f[3])
                if self._tilt is not None and self._tilt[0] == side:
                    R = self._tilt[1] @ R
                poses[SOLE_FRAMES[side]] = pin.SE3(R, f[:3])
            targets = IkTargets(com_ik, poses, pin.rpy.rpyToMatrix(0.0, 0.0, yaw))
            start = time.perf_counter()
            result = self.ik.solve(self.q_ik, targets)
            ik_us = (time.perf_counter() - start) * 1e6
            q_targets = result.q[self.robot.pin_q_index]
            velocities = (q_targets - self.q_history[0]) / (len(self.q_history) * self.control_period)
            self.q_history.append(q_targets)
            self.q_ik = result.q
            from walksim.controller import ControlOutput

            return ControlOutput(q_targets, velocities, q_targets + self.damping_lead * velocities, com, feet,
                                 result.residual, ik_us)

        def measure_com(self, qpos, qvel):
            self._qpos, self._qvel = qpos.copy(), qvel.copy()
            return super().measure_com(qpos, qvel)

        def feet_targets(self, t):
            self._tilt = None
            targets = super().feet_targets(t)
            if mode == "none" or self._qpos is None:
                return targets
            kind, i, _ = self.pg.timeline.phase(self._sample(t))
            swing = i + 1
            if kind != SS or swing in self.landed_pose or swing >= len(self.pg.steps):
                return targets
            side = self.pg.steps[swing].side
            model, data = self.robot.pin_model, self.data
            frame = model.getFrameId(SOLE_FRAMES[side])
            q_meas, _ = self.robot.mujoco_to_pinocchio(self._qpos, self._qvel)

            def sole(q):
                pin.framesForwardKinematics(model, data, q)
                return data.oMf[frame].translation.copy()

            if mode == "base":
                q_t = q_meas.copy()
                q_t[self.robot.pin_q_index] = self.q_ik[self.robot.pin_q_index]
                at_targets = sole(q_t)
                if tilt:  # the rotation of the base error, applied to the sole's orientation too
                    pin.framesForwardKinematics(model, data, self.q_ik)
                    R_ik = data.oMf[frame].rotation.copy()
                    pin.framesForwardKinematics(model, data, q_t)
                    self._tilt = (side, R_ik @ data.oMf[frame].rotation.T)
                offset = sole(self.q_ik) - at_targets
                if joint_gain:  # the swing leg's own share, in height only
                    offset[2] += joint_gain * (at_targets - sole(q_meas))[2]
            else:
                offset = sole(self.q_ik) - sole(q_meas)
            target = targets[side].copy()
            target[use] += gain * offset[use]
            targets[side] = target
            return targets

    return Compensated


def main() -> None:
    from touchdown_timing import TouchdownProbe

    from walksim.footsteps import rotation
    from walksim.scenario import load_scenario

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("scenario")
    p.add_argument("--formulation", default="fixed")
    p.add_argument("--mode", choices=("none", "base", "full"), default="base")
    p.add_argument("--gain", type=float, default=1.0)
    p.add_argument("--axes", default="xyz")
    p.add_argument("--joint-gain", type=float, default=0.0)
    p.add_argument("--tilt", action="store_true", help="with base: turn the swing sole's orientation target by the base error too")
    p.add_argument("--set", action="append", default=[])
    args = p.parse_args()
    closed_loop.WalkingController = compensated(args.mode, args.gain, args.axes, args.joint_gain, args.tilt)
    scenario = load_scenario(args.scenario, args.set)
    probe = TouchdownProbe()
    r = closed_loop.run_mujoco(scenario, args.formulation, push=False, recorder=probe)
    timing = [(s.touchdown_time - s.scheduled_time) * 1e3 for s in r.footsteps]
    first = [(row["first_contact"]["t"] - row["scheduled"]) * 1e3 for row in probe.rows.values() if "first_contact" in row]
    fwd, out, dist = [], [], []
    for s in r.footsteps:
        e = rotation(s.planned[2]).T @ (np.array(s.actual[:2]) - np.array(s.planned[:2]))
        fwd.append(e[0] * 1e3)
        out.append((e[1] if s.side == "left" else -e[1]) * 1e3)
        dist.append(float(np.hypot(*e)) * 1e3)
    moved = [float(np.hypot(s.planned[0] - s.reference[0], s.planned[1] - s.reference[1])) * 1e3 for s in r.footsteps]
    print(f"{r.scenario} {args.formulation} mode={args.mode} gain={args.gain} axes={args.axes} joint_gain={args.joint_gain} tilt={args.tilt}: {r.outcome}"
          f"{'' if not r.fell else f' at {r.fall_time:.2f} s ({r.fall_reason})'}; "
          f"touch-down vs schedule median {median(timing):.0f} ms (first contact {median(first):.0f} ms, "
          f"earliest {min(first):.0f}, latest {max(first):.0f}); landing forward {median(fwd):.2f} mm, "
          f"outward {median(out):.2f} mm, distance median {median(dist):.2f} max {max(dist):.2f} mm; "
          f"steps moved from reference max {max(moved):.2f} mm; min ZMP margin {r.zmp_margin_min * 1e3:.1f} mm")


if __name__ == "__main__":
    main()
