"""Count the lift-offs after a push at which the sole that is to carry the robot carries nothing.

    python scripts/unloaded_liftoffs.py FRONTIER.csv [--formulations fixed,l2,l1,linf] [--set KEY=VALUE ...] [--jobs 2]
    python scripts/unloaded_liftoffs.py --run FORMULATION DIRECTION_DEG PHASE IMPULSE STEP [--set ...]

For each cell and step of a frontier (``walksim sweep``'s CSV on scenarios/push_lateral.toml) it
re-runs the step's largest survived impulse and 0.1 N s more, and at every scheduled lift-off from
the push on (a swing begins, by the timeline) reads the force on the sole that is to carry the
robot (MuJoCo's contact forces, as the controller measures them) and that sole's height [mm]; a
lift-off counts as unloaded under 5 N (until 50 ms before a fall). Prints the runs with such a
lift-off and, per formulation, how many of the falling and of the surviving runs have one.
``--run`` prints every lift-off of one run.
"""

from __future__ import annotations

import argparse
import csv
from concurrent.futures import ProcessPoolExecutor

from walksim.app.sweep import push_overrides
from walksim.scenario import load_scenario
from walksim.simulate import Observer, simulate

UNLOADED = 5.0  # [N]


class _LiftOffs(Observer):
    """(time [s], swing step, side, force on the other sole [N], its height [mm]) at each lift-off."""

    def __init__(self):
        self.rows, self._swing = [], None

    def start(self, scenario, plant, controller):
        self.plant, self.controller = plant, controller

    def tick(self, record):
        swing = self.controller.swing_step(record.time)
        if swing is not None and swing != self._swing:
            side = self.controller.footholds.side(swing)
            other = "right" if side == "left" else "left"
            height = self.plant.data.site(f"{other[0]}_sole").xpos[2]
            self.rows.append((record.time, swing, side, record.after.sole_force.get(other, 0.0), height * 1e3))
        self._swing = swing


def run(formulation: str, direction: float, phase: float, impulse: float, step: int, sets: list[str]):
    """The run's result, its lift-offs (``_LiftOffs.rows``) and the push's start [s]."""
    scenario = load_scenario("scenarios/push_lateral.toml",
                             push_overrides(direction, phase, 0.1, impulse) + [f"pushes.0.step={step}", *sets])
    observer = _LiftOffs()
    result = simulate(scenario, formulation, observers=[observer])
    return result, observer.rows, scenario.pushes[0].start


def _unloaded(job):
    result, rows, start = run(*job)
    end = result.fall_time - 0.05 if result.fell else float("inf")
    return job, result.fell, [(t, f, z) for t, _, _, f, z in rows if start <= t < end and f < UNLOADED]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("frontier", nargs="?")
    parser.add_argument("--run", nargs=5, metavar=("F", "DIR", "PHASE", "IMPULSE", "STEP"))
    parser.add_argument("--formulations", default="fixed,l2,l1,linf")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    if args.run:
        f, d, ph, imp, step = args.run
        result, rows, start = run(f, float(d), float(ph), float(imp), int(step), args.set)
        print("fell at %.2f s" % result.fall_time if result.fell else "no fall")
        for t, swing, side, force, z in rows:
            if t >= start:
                print(f"lift-off {t:.2f} s, step {swing} ({side}): the other sole {force:6.1f} N at {z:5.1f} mm")
        return
    formulations = args.formulations.split(",")
    jobs = []
    with open(args.frontier) as fh:
        for row in csv.DictReader(fh):
            if row["formulation"] in formulations:
                for step, limit in zip(row["steps"].split(), row["survived_max_by_step_Ns"].split()):
                    for impulse in (float(limit), round(float(limit) + 0.1, 2)):
                        jobs.append((row["formulation"], float(row["direction_deg"]), float(row["phase"]), impulse,
                                     int(step), args.set))
    with ProcessPoolExecutor(args.jobs) as pool:
        results = list(pool.map(_unloaded, jobs))
    counts: dict[tuple[str, bool], list[int]] = {}
    for (f, d, ph, imp, step, _), fell, unloaded in results:
        c = counts.setdefault((f, fell), [0, 0])
        c[0] += bool(unloaded)
        c[1] += 1
        if unloaded:
            lifts = " ".join(f"{t:.2f} s {force:.0f} N at {z:.1f} mm" for t, force, z in unloaded)
            print(f"{f:5s} {d:5.0f} deg {ph:.2f} {imp:.2f} N s step {step} {'fell' if fell else 'survived'}: {lifts}")
    for f in formulations:
        for fell in (True, False):
            unloaded, n = counts.get((f, fell), [0, 0])
            print(f"{f:5s} {'falling' if fell else 'surviving'} runs with an unloaded lift-off: {unloaded} of {n}")


if __name__ == "__main__":
    main()
