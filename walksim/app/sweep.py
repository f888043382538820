"""``walksim sweep``: the largest survivable push impulse per (formulation, direction, phase).

Each cell is a bisection on the impulse of the scenario's first push (its body is kept; its
direction, phase and duration are the cell's): the largest impulse [N s] that the formulation
survives, to the given resolution. Near a limit survival is chaotic (a fall can sit between two
survived impulses), so a cell can also be bisected at several steps of the gait, all with the
same support foot, and report the median. Cells run in parallel across the cores.
"""

from __future__ import annotations

import csv
import json
import math
import os
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from statistics import median

from ..errors import ScenarioError
from ..planning.footsteps import reference_footsteps
from ..scenario import load_scenario


@dataclass
class SweepCell:
    """One cell: the largest survived impulse [N s] (0 if even the resolution falls; with several
    steps, the median over them), how many runs it took, and the push's steps with the largest
    impulse survived at each."""

    formulation: str
    direction_deg: float
    phase: float
    impulse_max: float
    runs: int
    steps: list[int] = field(default_factory=list)
    impulse_by_step: list[float] = field(default_factory=list)


def push_overrides(direction_deg: float, phase: float, duration: float, impulse: float) -> list[str]:
    """Scenario overrides of the first push: ``impulse`` [N s] over ``duration`` [s] in the world
    direction ``direction_deg`` [deg] (0: +x, 90: +y), at ``phase`` of its step's single support."""
    force = impulse / duration
    fx, fy = force * math.cos(math.radians(direction_deg)), force * math.sin(math.radians(direction_deg))
    return [f"pushes.0.force=[{fx:.9g}, {fy:.9g}, 0.0]", f"pushes.0.duration={duration}", f"pushes.0.phase={phase}"]


def survives(path, base, formulation, direction, phase, duration, impulse, recording=None, observers=()) -> bool:
    from ..simulate import simulate

    scenario = load_scenario(path, base + push_overrides(direction, phase, duration, impulse))
    recorder = None
    if recording is not None and scenario.plant == "mujoco":
        from pathlib import Path

        from .recording import Recorder

        recorder = Recorder(recording, scenario_text=Path(path).read_text())
    return not simulate(scenario, formulation, observers=([recorder] if recorder else []) + list(observers)).fell


def largest_survived(ok, resolution: float, start: float = 1.0, ceiling: float = 1e3) -> float:
    """The largest x, to ``resolution``, for which ``ok(x)`` holds: 0 if ``ok(resolution)``
    fails, else doubling from ``start`` (up to ``ceiling``) then bisection. It assumes survival
    is monotone in x; where it is not, it reports one crossing."""
    if not ok(resolution):
        return 0.0
    lo, hi = resolution, max(start, 2 * resolution)
    while hi <= ceiling and ok(hi):
        lo, hi = hi, 2 * hi
    while hi - lo > resolution:
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def _cell(job) -> SweepCell:
    from . import media

    path, base, formulation, direction, phase, duration, resolution, start, rerun_dir, steps, video_dir, plot_dir = job
    runs = 0
    kept = [math.inf, []]  # the media observers of the smallest impulse that fell
    keep = None
    if rerun_dir is not None:
        keep = os.path.join(rerun_dir, f"{formulation}_{direction:g}deg_phase{phase:g}_fall.rrd")
        probe = keep + ".probe"

    def ok(impulse, overrides):
        nonlocal runs
        runs += 1
        observers = media.observers(video_dir, plot_dir)
        survived = survives(path, overrides, formulation, direction, phase, duration, impulse, probe if keep else None,
                            observers)
        if observers and not survived and impulse <= kept[0]:
            kept[:] = [impulse, observers]
        if keep:
            # Keep the recording of the smallest impulse that fell: the failing side of the frontier.
            if survived:
                os.remove(probe)
            elif not os.path.exists(keep) or impulse <= smallest_fall[0]:
                os.replace(probe, keep)
                smallest_fall[0] = impulse
            else:
                os.remove(probe)
        return survived

    smallest_fall = [math.inf]
    by_step = []
    for step in steps:
        at_step = [*base, f"pushes.0.step={step}"]
        by_step.append(largest_survived(lambda impulse: ok(impulse, at_step), resolution, start))
    if kept[1]:
        for problem in media.write(kept[1], video_dir, plot_dir, f"{formulation}_{direction:g}deg_phase{phase:g}_fall"):
            print(f"walksim sweep: {problem}", file=sys.stderr)
    return SweepCell(formulation, direction, phase, median(by_step), runs, list(steps), by_step)


def run_sweep(path: str, formulations: list[str], directions: int, phases: list[float], duration: float,
              resolution: float, overrides: list[str] = (), jobs: int | None = None, progress=sys.stderr,
              rerun_dir: str | None = None, steps: list[int] | None = None, video_dir: str | None = None,
              plot_dir: str | None = None) -> list[SweepCell]:
    """Every cell of the grid; validates the scenario first (it must have a push to vary).

    ``steps``: the support steps to push in, each cell bisected at each of them and reporting
    the median (None: the scenario's push step); they must all have the support foot of the
    scenario's push step, so that a direction means the same towards the swing foot. With
    ``rerun_dir``, each cell keeps the recording of the smallest impulse that fell there (with
    ``video_dir`` and ``plot_dir``, its video and figure).
    """
    if rerun_dir is not None and not os.path.isdir(rerun_dir):
        raise ScenarioError(f"--rerun-dir {rerun_dir}: no such directory")
    scenario = load_scenario(path, list(overrides))
    if not scenario.pushes:
        raise ScenarioError(f"{path}: pushes: the sweep varies the scenario's first push; add one [[pushes]] with a step")
    push_step = scenario.raw["pushes"][0]["step"]
    if push_step is None:
        raise ScenarioError(f"{path}: pushes.0.step: the sweep times the push by step and phase; give the step (valid: 1 to {scenario.gait.n_steps + 1})")
    steps = list(steps) if steps else [push_step]
    sides = [footstep.side for footstep in reference_footsteps(scenario.gait)]
    for step in steps:
        load_scenario(path, [*overrides, f"pushes.0.step={step}"])  # the loader checks the range
        if sides[step] != sides[push_step]:
            same_side = [m for m in range(1, scenario.gait.n_steps + 2) if sides[m] == sides[push_step]]
            raise ScenarioError(f"--steps: step {step} is a {sides[step]} support, the scenario's push step "
                                f"{push_step} a {sides[push_step]} one (valid: {', '.join(map(str, same_side))})")
    jobs_list = [
        (path, list(overrides), f, 360.0 * i / directions, p, duration, resolution, 1.0, rerun_dir, steps, video_dir, plot_dir)
        for f in formulations for i in range(directions) for p in phases
    ]
    cells = []
    with ProcessPoolExecutor(max_workers=jobs or os.cpu_count() or 1) as pool:
        futures = [pool.submit(_cell, j) for j in jobs_list]
        for n, fut in enumerate(as_completed(futures), 1):
            cells.append(fut.result())
            if progress is not None:
                bar = "#" * int(30 * n / len(futures))
                progress.write(f"\rsweep [{bar:<30}] {n}/{len(futures)} cells")
                progress.flush()
    if progress is not None:
        progress.write("\n")
    order = {(j[2], j[3], j[4]): i for i, j in enumerate(jobs_list)}
    return sorted(cells, key=lambda c: order[(c.formulation, c.direction_deg, c.phase)])


def write_outputs(cells: list[SweepCell], stem: str) -> list[str]:
    """``stem``.csv, .json and .png (the recovery frontier: ``figures.write_sweep_figure``)."""
    paths = [f"{stem}.csv", f"{stem}.json", f"{stem}.png"]
    with open(paths[0] + ".tmp", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["formulation", "direction_deg", "phase", "impulse_max_Ns", "runs", "steps", "impulse_by_step_Ns"])
        for c in cells:
            w.writerow([c.formulation, c.direction_deg, c.phase, c.impulse_max, c.runs, " ".join(map(str, c.steps)),
                        " ".join(f"{x:g}" for x in c.impulse_by_step)])
    os.replace(paths[0] + ".tmp", paths[0])
    with open(paths[1] + ".tmp", "w") as f:
        json.dump([asdict(c) for c in cells], f, indent=2)
    os.replace(paths[1] + ".tmp", paths[1])

    from .figures import write_sweep_figure

    write_sweep_figure(cells, paths[2])
    return paths
