"""Where a gait meets the robot's limits: per leg joint, actuator force saturation and joint range.

    python scripts/actuator_limits.py SCENARIO --formulation l1 [--set KEY=VALUE ...] [--window 1.0]

Runs the scenario unpushed and prints, per actuated leg joint: the fraction of physics states
(one per control tick) whose actuator force is at its ``forcerange`` (within 1 %), the largest
|force| [N m] against that range, the closest approach of the measured joint and of its IK target
to the joint's ``range`` [mrad] (negative: the target is beyond it), and the largest joint speed
[rad/s]; over the whole run and over the last ``--window`` seconds (before the fall, if any).
"""

from __future__ import annotations

import argparse

import numpy as np

import walksim


class LimitsProbe(walksim.Observer):
    def start(self, scenario, plant, controller):
        m = plant.model
        self.robot = plant.robot
        self.names = self.robot.joint_names
        self.ids = [m.actuator(n).id for n in self.names]
        self.force_limit = np.array([m.actuator_forcerange[i, 1] for i in self.ids])
        self.lower, self.upper = self.robot.joint_lower, self.robot.joint_upper
        self.t, self.force, self.q, self.target, self.qdot = [], [], [], [], []

    def tick(self, record):
        data = record.plant.data
        self.t.append(record.time)
        self.force.append(data.actuator_force[self.ids].copy())
        self.q.append(data.qpos[self.robot.mj_qpos_index].copy())
        self.qdot.append(data.qvel[self.robot.mj_qvel_index].copy())
        self.target.append(np.asarray(record.command.joint_targets).copy())


def report(probe, since, label):
    t = np.array(probe.t)
    sel = t >= since
    force, q, target, qdot = (np.array(a)[sel] for a in (probe.force, probe.q, probe.target, probe.qdot))
    print(f"{label} ({sel.sum()} ticks)")
    print("  joint            at force limit  max |force| / limit [N m]  range margin measured / target [mrad]  max |qdot| [rad/s]"
          "  first at force limit / target at bound [s]")
    ts = t[sel]
    for j, n in enumerate(probe.names):
        if "shoulder" in n or "elbow" in n:
            continue
        lim = probe.force_limit[j]
        sat = float(np.mean(np.abs(force[:, j]) >= 0.99 * lim))
        margin_q = 1e3 * float(np.min(np.minimum(q[:, j] - probe.lower[j], probe.upper[j] - q[:, j])))
        margin_t = 1e3 * float(np.min(np.minimum(target[:, j] - probe.lower[j], probe.upper[j] - target[:, j])))
        at_force = np.flatnonzero(np.abs(force[:, j]) >= 0.99 * lim)
        at_bound = np.flatnonzero(np.minimum(target[:, j] - probe.lower[j], probe.upper[j] - target[:, j]) < 1e-3)
        first = [f"{ts[a[0]]:.2f}" if len(a) else "-" for a in (at_force, at_bound)]
        print(f"  {n:<16s} {100 * sat:12.1f} %   {np.max(np.abs(force[:, j])):8.2f} / {lim:5.1f}"
              f"             {margin_q:9.1f} / {margin_t:9.1f}                {np.max(np.abs(qdot[:, j])):6.2f}"
              f"     {first[0]:>6s} / {first[1]:>6s}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("scenario")
    p.add_argument("--formulation", default="l1")
    p.add_argument("--set", action="append", default=[])
    p.add_argument("--window", type=float, default=1.0)
    args = p.parse_args()
    scenario = walksim.load_scenario(args.scenario, args.set)
    probe = LimitsProbe()
    r = walksim.simulate(scenario, args.formulation, observers=[probe], push=False)
    print(f"{r.scenario} {args.formulation}: {'FELL at %.2f s (%s)' % (r.fall_time, r.fall_reason) if r.fell else 'WALKED'}")
    report(probe, 0.0, "whole run")
    end = probe.t[-1] - args.window
    report(probe, end, f"last {args.window} s")


if __name__ == "__main__":
    main()
