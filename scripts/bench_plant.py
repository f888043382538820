"""Time the MuJoCo plant's tick (``MujocoPlant.step``: the physics steps and the measurement) with
MuJoCo's sensors evaluated on the tick's last physics step only (walksim's way) and on every step.

    python scripts/bench_plant.py [--rounds 20] [--ticks 300]

The two variants take turns in one process, round by round, on the same ticks (the robot standing
on its home targets, the commands ramped), so that machine noise hits them alike; prints the
median microseconds per tick of each and their ratio. The state after the ticks is the same to
the bit either way (``tests/test_plant.py``).
"""

from __future__ import annotations

import argparse
import time
from statistics import median

import numpy as np

import walksim.plants.mujoco_plant as mujoco_plant
from walksim.plants.base import Command
from walksim.plants.mujoco_plant import MujocoPlant
from walksim.plants.robot import Robot


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=20)
    parser.add_argument("--ticks", type=int, default=300, help="control ticks of 0.01 s per round")
    args = parser.parse_args()
    robot = Robot.load("nao_scale")
    plant = MujocoPlant(robot, [], command_ramp=True)
    home = plant.reset().joint_positions
    command = Command(joint_targets=home.copy(), joint_velocities=np.zeros(robot.mj_model.nu))
    skipped = mujoco_plant._SENSORS_OFF
    variants = {"sensors on the last step": skipped, "sensors on every step": 0}
    times: dict[str, list[float]] = {name: [] for name in variants}
    for _ in range(args.rounds):
        for name, flag in variants.items():
            mujoco_plant._SENSORS_OFF = flag  # 0: the flags set are the model's own
            plant.reset()
            start = time.perf_counter()
            for tick in range(args.ticks):
                plant.step(command, (tick + 1) * 0.01)
            times[name].append((time.perf_counter() - start) / args.ticks * 1e6)
    mujoco_plant._SENSORS_OFF = skipped
    base = median(times["sensors on every step"])
    for name, values in times.items():
        print(f"{name:26s} {median(values):6.1f} us per tick (x{median(values) / base:.3f})")


if __name__ == "__main__":
    main()
