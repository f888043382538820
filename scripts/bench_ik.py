"""Time one whole-body IK solve at the control rate along a walking trajectory.

    python scripts/bench_ik.py [--rate HZ] [--seconds S]

The trajectory: CoM sway of +-3 cm at 1 Hz, forward drift, alternating feet lifting 2 cm and
landing 4 cm ahead; the IK is warm-started from the previous tick, as in the controller.
Prints the median and p99 of one solve [us], iterations, and the worst residuals.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

from walksim.ik import IkTargets, WholeBodyIK
from walksim.robot import Robot


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rate", type=float, default=100.0, help="control rate [Hz]")
    parser.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args()
    robot = Robot.load()
    model = robot.pin_model
    q, _ = robot.mujoco_to_pinocchio(robot.home_qpos, np.zeros(robot.mj_model.nv))
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    com0 = pin.centerOfMass(model, data, q)
    feet0 = {f: data.oMf[model.getFrameId(f)].copy() for f in ("l_sole", "r_sole")}
    ik = WholeBodyIK(model, list(feet0), "torso", q)
    dt = 1.0 / args.rate
    times, iters, worst = [], [], 0.0
    for k in range(int(args.seconds * args.rate)):
        t = k * dt
        step, phase = divmod(t / 0.5, 1.0)
        swing = "l_sole" if int(step) % 2 == 0 else "r_sole"
        feet = {f: p.copy() for f, p in feet0.items()}
        for f in feet:
            feet[f].translation = feet[f].translation + np.array([0.02 * step, 0.0, 0.0])
        feet[swing].translation = feet[swing].translation + np.array([0.04 * phase, 0.0, 0.02 * np.sin(np.pi * phase)])
        com = com0 + np.array([0.02 * step + 0.02 * phase, 0.03 * np.sin(np.pi * t / 0.5), 0.0])
        start = time.perf_counter()
        result = ik.solve(q, IkTargets(com, feet))
        times.append((time.perf_counter() - start) * 1e6)
        iters.append(result.iterations)
        worst = max(worst, result.residual)
        q = result.q
    t = np.array(times)
    print(f"IK solve at {args.rate:.0f} Hz over {args.seconds:.0f} s of walking ({len(t)} solves)")
    print(f"median {np.median(t):.0f} us, p99 {np.percentile(t, 99):.0f} us, iterations median {np.median(iters):.0f} max {max(iters)}, worst residual {worst * 1e3:.3f} mm")


if __name__ == "__main__":
    main()
