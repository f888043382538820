"""After a survived push, how many steps until l1's and linf's steps are back on their references.

    python scripts/back_on_plan.py docs/recovery_frontier.csv [--formulations l1,linf] [--tol 1e-6]
                                   [--jobs 2] [--set KEY=VALUE ...]
    python scripts/back_on_plan.py --run FORMULATION DIRECTION_DEG PHASE IMPULSE STEP [--set ...]

Issue 20's third target: after every survived push the later steps of l1 and linf are back on
their references (to 1e-6 m) within four steps, as on the ideal plant. For each cell of a ``walksim
sweep`` CSV and each step it was pushed in, this re-runs the cell's largest survived impulse at
that step (the ``survived_max_by_step_Ns`` column; the sweep's scenario, named by ``--scenario``,
default push_lateral) and reads the footsteps: a step is on its reference when its plan at
touch-down is within ``--tol`` [m] of it (x, y). It prints per cell the steps after the push (the
recovery step is 1) from which every later landed step is on its reference ("never" when the last
one is not), and a summary: how many survived runs are back within four steps. ``--run`` shows
one run step by step instead: for each step from the pushed one on, its plan at touch-down less
its reference, its reference relative to the sole before it as landed (in that sole's frame:
whether the safety zone, measured from there, holds the reference), where it landed less its plan
[mm], and its touch-down less its schedule [s].
"""

from __future__ import annotations

import argparse
import csv
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _pushed(path: str, base: list[str], formulation: str, direction: float, phase: float, impulse: float, step: int):
    """(scenario, result) of the scenario at ``path`` (with the overrides ``base``) pushed 0.1 s,
    ``impulse`` [N s] towards ``direction`` [deg], at ``phase`` of step ``step``."""
    from walksim.app.sweep import push_overrides
    from walksim.scenario import load_scenario
    from walksim.simulate import simulate

    scenario = load_scenario(path, [*base, f"pushes.0.step={step}", *push_overrides(direction, phase, 0.1, impulse)])
    return scenario, simulate(scenario, formulation)


def _run(job: tuple[str, list[str], str, float, float, float, int, float]) -> tuple[bool, int | None, int]:
    """(survived, steps after the push until back on the references or None, landed steps after
    the push) of one pushed run."""
    path, base, formulation, direction, phase, impulse, step, tol = job
    _, result = _pushed(path, base, formulation, direction, phase, impulse, step)
    after = [f for f in result.footsteps if f.index > step]
    off = [n for n, f in enumerate(after, start=1)
           if max(abs(f.planned[0] - f.reference[0]), abs(f.planned[1] - f.reference[1])) > tol]
    back = None if off and off[-1] == len(after) else (off[-1] + 1 if off else 1)
    return not result.fell, back, len(after)


def _show(path: str, base: list[str], formulation: str, direction: float, phase: float, impulse: float,
          step: int) -> None:
    """Print one pushed run step by step (``--run``)."""
    import numpy as np

    scenario, result = _pushed(path, base, formulation, direction, phase, impulse, step)
    zone = scenario.mpc.safety_zone
    print(f"{formulation} {impulse} N s at {direction:g} deg, phase {phase} of step {step}: "
          + (f"fell at {result.fall_time:.2f} s" if result.fell else "no fall") + f"; safety zone {zone}")
    print("  step  plan - ref [mm]    ref from the sole before [mm]  landed - plan [mm]  touch-down - schedule [s]")
    steps = {f.index: f for f in result.footsteps}
    for f in result.footsteps:
        before = steps.get(f.index - 1)
        if f.index < step or before is None:
            continue
        c, s_ = np.cos(before.actual[2]), np.sin(before.actual[2])
        d = np.subtract(f.reference[:2], before.actual[:2])
        print(f"  #{f.index:<3d} ({(f.planned[0] - f.reference[0]) * 1e3:7.2f}, {(f.planned[1] - f.reference[1]) * 1e3:7.2f})"
              f"   ({(c * d[0] + s_ * d[1]) * 1e3:6.1f}, {(-s_ * d[0] + c * d[1]) * 1e3:6.1f})"
              f"                ({(f.actual[0] - f.planned[0]) * 1e3:6.1f}, {(f.actual[1] - f.planned[1]) * 1e3:6.1f})"
              f"      {f.touchdown_time - f.scheduled_time:+.2f}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("csv", nargs="?")
    p.add_argument("--run", nargs=5, metavar=("FORMULATION", "DIRECTION_DEG", "PHASE", "IMPULSE", "STEP"))
    p.add_argument("--scenario", default=str(ROOT / "scenarios" / "push_lateral.toml"))
    p.add_argument("--formulations", default="l1,linf")
    p.add_argument("--tol", type=float, default=1e-6, help="[m]")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--set", action="append", default=[])
    a = p.parse_args()
    if a.run is not None:
        f, direction, phase, impulse, step = a.run
        _show(a.scenario, a.set, f, float(direction), float(phase), float(impulse), int(step))
        return
    if a.csv is None:
        p.error("give a sweep CSV, or --run")
    formulations = a.formulations.split(",")
    with open(a.csv, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["formulation"] in formulations]
    jobs, keys = [], []
    for r in rows:
        for step, impulse in zip(r["steps"].split(), r["survived_max_by_step_Ns"].split()):
            if float(impulse) > 0.0:
                jobs.append((a.scenario, a.set, r["formulation"], float(r["direction_deg"]), float(r["phase"]),
                             float(impulse), int(step), a.tol))
                keys.append((r["formulation"], float(r["direction_deg"]), float(r["phase"]), int(step), float(impulse)))
    with ProcessPoolExecutor(a.jobs) as pool:
        results = list(pool.map(_run, jobs))
    within, survived = 0, 0
    for (formulation, direction, phase, step, impulse), (ok, back, landed) in zip(keys, results):
        if ok:
            survived += 1
            within += back is not None and back <= 4
        shown = "fell" if not ok else ("never" if back is None else f"{back}")
        print(f"{formulation:5s} {direction:5.0f} deg phase {phase:4.2f} step {step} {impulse:5.2f} N s: "
              f"back on the references from step {shown} after the push ({landed} landed after it)")
    print(f"\n{within} of {survived} survived runs back on their references (to {a.tol:g} m) within four steps "
          f"({len(results) - survived} of the re-runs fell)")


if __name__ == "__main__":
    main()
