"""Why unpushed soles touch down early and inside: per step, where the swing sole is against its target.

    python scripts/touchdown_timing.py scenarios/walk_forward.toml --formulation fixed [--set KEY=VALUE ...]

(``--set sim.swing_trunk_correction=full --set sim.swing_correction_gate=10 --set sim.swing_leg_correction=0.5``: with the swing
target's corrections.)

For every swing, at the control tick where the swing sole first touches the floor (any contact
force) and where the controller detects the touch-down (``sim.touchdown_force`` of the weight),
it prints the time against the schedule and decomposes the swing sole's height above its target
(commanded z of the IK) into:

- ``base``: where the sole would be with the joints exactly at their targets and the measured
  floating base, minus where it is with the IK's own base (the IK's q): the trunk lower / rolled
  than the IK assumes (the stance leg giving under load);
- ``joints``: measured sole minus the sole with the joints at their targets on the measured base
  (the swing leg's own tracking error: position servos lagging or sagging);
- ``ik``: the IK's sole (its q) minus the commanded target (the IK residual).

It also prints, per step, the landing error in the step's frame (forward, outward [mm]) and the
stance leg's joint errors (target - measured) [mrad] at touch-down. Medians over the steps of one
run are printed last.
"""

from __future__ import annotations

import argparse
from statistics import median

import mujoco
import numpy as np
import pinocchio as pin

import walksim
from walksim.planning.footsteps import SS, rotation
from walksim.plants.robot import SOLE_FRAMES


class TouchdownProbe(walksim.Observer):
    """Per swing step: the swing sole against its target at first contact and at detection."""

    def __init__(self):
        self.rows = {}  # step -> dict

    def start(self, scenario, plant, controller):
        self.ctrl = controller
        self.data_pin = plant.robot.pin_model.createData()

    def tick(self, record):
        ctrl, plant = self.ctrl, record.plant
        robot, data = plant.robot, plant.data
        t = record.time
        kind, i, _ = ctrl.pg.timeline.phase(ctrl._sample(record.start))
        if kind != SS or i + 1 >= len(ctrl.footholds.steps):
            return
        swing = i + 1
        side = ctrl.footholds.side(swing)
        frame = robot.pin_model.getFrameId(SOLE_FRAMES[side])
        geom = robot.mj_model.geom(SOLE_FRAMES[side]).id
        force = 0.0
        f = np.zeros(6)
        for c_i in range(data.ncon):
            c = data.contact[c_i]
            if geom in (c.geom1, c.geom2):
                mujoco.mj_contactForce(robot.mj_model, data, c_i, f)
                force += abs(f[0])
        row = self.rows.setdefault(swing, {"scheduled": ctrl.pg.timeline.touchdown[swing] * ctrl.lipm.T, "side": side})
        if "first_contact" in row and "detected" in row:
            return

        def sole(q):
            pin.framesForwardKinematics(robot.pin_model, self.data_pin, q)
            return self.data_pin.oMf[frame].translation.copy()

        joint_targets = record.command.joint_targets
        q_meas, _ = robot.mujoco_to_pinocchio(data.qpos, data.qvel)
        q_targets_meas_base = q_meas.copy()
        q_targets_meas_base[robot.pin_q_index] = joint_targets
        measured = data.site(SOLE_FRAMES[side]).xpos.copy()
        at_targets = sole(q_targets_meas_base)
        ik = sole(ctrl.q_ik)
        commanded = ctrl.feet_commanded[side][:3]
        stance_side = "left" if side == "right" else "right"
        stance_err = {n: 1e3 * (joint_targets[j] - data.qpos[robot.mj_qpos_index[j]])
                      for j, n in enumerate(robot.joint_names)
                      if n.startswith(stance_side[0] + "_") and "shoulder" not in n and "elbow" not in n}
        snap = {"t": t, "force": force, "commanded_z": commanded[2], "measured_z": measured[2],
                "base": at_targets[2] - ik[2], "joints": measured[2] - at_targets[2], "ik": ik[2] - commanded[2],
                "stance_err": stance_err}
        if force == 0.0:
            row["airborne"] = True
        if force > 0 and row.get("airborne") and "first_contact" not in row:
            row["first_contact"] = snap
        if swing in ctrl.footholds.landed_pose and "detected" not in row:
            row["detected"] = snap
        if t >= row["scheduled"] - 1e-9 and "detected" not in row:
            row["detected"] = snap | {"late": True}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("scenario")
    p.add_argument("--formulation", default="fixed")
    p.add_argument("--set", action="append", default=[])
    args = p.parse_args()
    scenario = walksim.load_scenario(args.scenario, args.set)
    probe = TouchdownProbe()
    result = walksim.simulate(scenario, args.formulation, observers=[probe], push=False)
    records = {s.index: s for s in result.footsteps}
    print(f"{result.scenario} {args.formulation}: {result.outcome}"
          f"{f' at {result.fall_time:.2f} s ({result.fall_reason})' if result.fell else ''}; "
          f"min ZMP margin {result.zmp_margin_min * 1e3:.1f} mm")
    print(" step side  first-contact  detected  [ms vs schedule]  at first contact: cmd z  meas z  base  joints  ik [mm]"
          "   landing fwd/out [mm]")
    cols = {k: [] for k in ("first", "det", "cmd", "meas", "base", "joints", "ik", "fwd", "out", "dist")}
    stance = {}
    for m, row in sorted(probe.rows.items()):
        if "first_contact" not in row or "detected" not in row or m not in records:
            continue
        fc, det = row["first_contact"], row["detected"]
        rec = records[m]
        err = rotation(rec.planned[2]).T @ (np.array(rec.actual[:2]) - np.array(rec.planned[:2]))
        out = err[1] if row["side"] == "left" else -err[1]
        vals = dict(first=(fc["t"] - row["scheduled"]) * 1e3, det=(det["t"] - row["scheduled"]) * 1e3,
                    cmd=fc["commanded_z"] * 1e3, meas=fc["measured_z"] * 1e3, base=fc["base"] * 1e3,
                    joints=fc["joints"] * 1e3, ik=fc["ik"] * 1e3, fwd=err[0] * 1e3, out=out * 1e3,
                    dist=float(np.hypot(*err)) * 1e3)
        for k, v in vals.items():
            cols[k].append(v)
        for n, e in det["stance_err"].items():
            stance.setdefault(n[2:], []).append(e)
        print(f"  #{m:<3d} {row['side']:<5s} {vals['first']:8.0f} {vals['det']:10.0f}  {'':18s} {vals['cmd']:8.2f} {vals['meas']:7.2f}"
              f" {vals['base']:6.2f} {vals['joints']:6.2f} {vals['ik']:5.2f}   {vals['fwd']:7.2f} {vals['out']:7.2f}")
    print("median: " + ", ".join(f"{k} {median(v):.2f}" for k, v in cols.items() if v))
    if cols["dist"]:
        print(f"landing distance from the plan: max {max(cols['dist']):.2f} mm")
    print("stance leg joint error (target - measured) at detection, median [mrad]: "
          + ", ".join(f"{n} {median(v):.1f}" for n, v in stance.items()))


if __name__ == "__main__":
    main()
