"""Time one whole-body IK solve at the control rate along a walking trajectory.

    python scripts/bench_ik.py [--rate HZ] [--seconds S] [--passes N] [--variants compiled,pinocchio,proxsuite]

The trajectory: CoM sway of +-3 cm at 1 Hz, forward drift, alternating feet lifting 2 cm and
landing 4 cm ahead; the IK is warm-started from the previous tick, as in the controller.
Prints the median and p99 of one solve [us] (wall; the median also in the thread's CPU time),
iterations, and the worst residuals (position: CoM and feet [mm]; orientation: feet and torso
[mrad]), per variant of the IK, the variants alternated pass by pass: ``compiled`` (the whole
solve in one compiled call), ``pinocchio`` (Pinocchio's kinematics from Python, box QP),
``proxsuite`` (Pinocchio's kinematics, proxsuite's QP).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

from walksim.control.ik import IkTargets, WholeBodyIK
from walksim.plants.robot import Robot


VARIANTS = {"compiled": {"kinematics": "compiled"}, "pinocchio": {"kinematics": "pinocchio"},
            "proxsuite": {"qp_solver": "proxsuite"}}


def walk(robot: Robot, variant: str, rate: float, seconds: float):
    """Solve times [us] (wall and the thread's CPU), iterations, the worst position residual [m]
    (CoM, feet) and the worst orientation residual [rad] (feet, torso) along the walking trajectory."""
    model = robot.pin_model
    q, _ = robot.mujoco_to_pinocchio(robot.home_qpos, np.zeros(robot.mj_model.nv))
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    com0 = pin.centerOfMass(model, data, q)
    feet0 = {f: data.oMf[model.getFrameId(f)].copy() for f in ("l_sole", "r_sole")}
    ik = WholeBodyIK(model, list(feet0), "torso", q, **VARIANTS[variant])
    dt = 1.0 / rate
    times, cpu, iters, worst, worst_rotation = [], [], [], 0.0, 0.0
    for k in range(int(seconds * rate)):
        t = k * dt
        step, phase = divmod(t / 0.5, 1.0)
        swing = "l_sole" if int(step) % 2 == 0 else "r_sole"
        feet = {f: p.copy() for f, p in feet0.items()}
        for f in feet:
            feet[f].translation = feet[f].translation + np.array([0.02 * step, 0.0, 0.0])
        feet[swing].translation = feet[swing].translation + np.array([0.04 * phase, 0.0, 0.02 * np.sin(np.pi * phase)])
        com = com0 + np.array([0.02 * step + 0.02 * phase, 0.03 * np.sin(np.pi * t / 0.5), 0.0])
        start, start_cpu = time.perf_counter(), time.thread_time()
        result = ik.solve(q, IkTargets(com, feet))
        times.append((time.perf_counter() - start) * 1e6)
        cpu.append((time.thread_time() - start_cpu) * 1e6)
        iters.append(result.iterations)
        worst = max(worst, result.residual)
        worst_rotation = max(worst_rotation, result.foot_orientation_error, result.torso_error)
        q = result.q
    return times, cpu, iters, worst, worst_rotation


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rate", type=float, default=100.0, help="control rate [Hz]")
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--passes", type=int, default=3, help="alternating passes of each variant")
    parser.add_argument("--variants", default=",".join(VARIANTS), help="comma-separated, the first is the x1.00 base")
    args = parser.parse_args()
    robot = Robot.load()
    solvers = args.variants.split(",")
    stats = {s: ([], [], [], 0.0, 0.0) for s in solvers}
    for _ in range(args.passes):
        for s in solvers:
            t, c, it, worst, worst_rotation = walk(robot, s, args.rate, args.seconds)
            old = stats[s]
            stats[s] = (old[0] + t, old[1] + c, old[2] + it, max(old[3], worst), max(old[4], worst_rotation))
    print(f"IK solve at {args.rate:.0f} Hz along {args.seconds:.0f} s of walking, {args.passes} alternating passes")
    base = float(np.median(stats[solvers[0]][0]))
    for s, (t, c, it, worst, worst_rotation) in stats.items():
        med = float(np.median(t))
        print(f"{s:<10} median {med:6.0f} us (CPU {np.median(c):6.0f} us)  p99 {np.percentile(t, 99):6.0f} us  "
              f"x{med / base:4.2f}  iterations median {np.median(it):.0f} max {max(it)}  "
              f"worst residual {worst * 1e3:.3f} mm, {worst_rotation * 1e3:.3f} mrad")


if __name__ == "__main__":
    main()
