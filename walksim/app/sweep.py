"""``walksim sweep``: the largest survivable push impulse per (formulation, direction, phase).

Each cell is a bisection on the impulse of the scenario's first push (its body is kept; its
direction, phase and duration are the cell's): the largest impulse [N s] that the formulation
survives, to the given resolution. Near a limit survival is chaotic (a fall can sit between two
survived impulses), so a cell can also be bisected at several steps of the gait, all with the
same support foot, and report the median. Cells run in parallel across the cores.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from statistics import median

from ..errors import ScenarioError
from ..outputs import atomic_write, check_directory, check_output, discard, write_text
from ..planning.footsteps import reference_footsteps
from ..result import json_safe
from ..scenario import load_scenario
from .timeout import RunTimeout, default_limit, limit
from .warmup import warm_up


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
    status: str = "ok"  # or "timeout: ..." when a run passed its wall-clock limit (impulse_max is then NaN)


def push_overrides(direction_deg: float, phase: float, duration: float, impulse: float) -> list[str]:
    """Scenario overrides of the first push: ``impulse`` [N s] over ``duration`` [s] in the world
    direction ``direction_deg`` [deg] (0: +x, 90: +y), at ``phase`` of its step's single support."""
    force = impulse / duration
    fx, fy = force * math.cos(math.radians(direction_deg)), force * math.sin(math.radians(direction_deg))
    return [f"pushes.0.force=[{fx:.9g}, {fy:.9g}, 0.0]", f"pushes.0.duration={duration}", f"pushes.0.phase={phase}"]


def survives(path, base, formulation, direction, phase, duration, impulse, recording=None, seconds=None,
             observers=()) -> bool:
    """Whether the formulation survives the push; ``seconds``: the run's wall-clock limit
    (``RunTimeout`` past it); ``observers``: more observers of the run (videos, figures)."""
    from ..simulate import simulate

    scenario = load_scenario(path, base + push_overrides(direction, phase, duration, impulse))
    recorder = None
    try:
        with limit(seconds):
            if recording is not None and scenario.plant == "mujoco":
                from pathlib import Path

                from .recording import Recorder

                recorder = Recorder(recording, scenario_text=Path(path).read_text(errors="replace"))
            return not simulate(scenario, formulation, observers=([recorder] if recorder else []) + list(observers)).fell
    finally:
        if recorder is not None:
            recorder.discard()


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

    path, base, formulation, direction, phase, duration, resolution, start, rerun_dir, steps, seconds, video_dir, plot_dir = job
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
        try:
            survived = survives(path, overrides, formulation, direction, phase, duration, impulse, probe if keep else None,
                                seconds, observers)
        except RunTimeout:
            if keep:
                discard(probe)
            raise
        if observers and not survived and impulse <= kept[0]:
            kept[:] = [impulse, observers]
        if keep:
            # Keep the recording of the smallest impulse that fell: the failing side of the frontier.
            if survived or not os.path.exists(probe):
                discard(probe)
            elif not os.path.exists(keep) or impulse <= smallest_fall[0]:
                os.replace(probe, keep)
                smallest_fall[0] = impulse
            else:
                os.remove(probe)
        return survived

    smallest_fall = [math.inf]
    by_step = []
    try:
        for step in steps:
            at_step = [*base, f"pushes.0.step={step}"]
            by_step.append(largest_survived(lambda impulse: ok(impulse, at_step), resolution, start))
    except RunTimeout as exc:  # the cell has no answer; the other cells go on
        return SweepCell(formulation, direction, phase, math.nan, runs, list(steps), by_step, f"timeout: {exc}")
    if kept[1]:
        for problem in media.write(kept[1], video_dir, plot_dir, f"{formulation}_{direction:g}deg_phase{phase:g}_fall"):
            print(f"walksim sweep: {problem}", file=sys.stderr)
    return SweepCell(formulation, direction, phase, median(by_step), runs, list(steps), by_step)


def run_sweep(path: str, formulations: list[str], directions: int, phases: list[float], duration: float,
              resolution: float, overrides: list[str] = (), jobs: int | None = None, progress=sys.stderr,
              rerun_dir: str | None = None, steps: list[int] | None = None, timeout: float | None = None,
              video_dir: str | None = None, plot_dir: str | None = None) -> list[SweepCell]:
    """Every cell of the grid; validates the scenario first (it must have a push to vary).

    ``steps``: the support steps to push in, each cell bisected at each of them and reporting
    the median (None: the scenario's push step); they must all have the support foot of the
    scenario's push step, so that a direction means the same towards the swing foot. With
    ``rerun_dir``, each cell keeps the recording of the smallest impulse that fell there (with
    ``video_dir`` and ``plot_dir``, its video and figure). ``timeout``: the wall-clock limit of one
    run [s] (None: ``timeout.default_limit`` of the scenario's duration); a cell with a run past it
    reports status ``timeout``.
    """
    if rerun_dir is not None:
        check_directory(rerun_dir, "--rerun-dir")
    scenario = load_scenario(path, list(overrides))
    seconds = default_limit(scenario.duration) if timeout is None else timeout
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
        (path, list(overrides), f, 360.0 * i / directions, p, duration, resolution, 1.0, rerun_dir, steps, seconds,
         video_dir, plot_dir)
        for f in formulations for i in range(directions) for p in phases
    ]
    cells = []
    jobs = jobs or os.cpu_count() or 1
    if jobs > 1 and len(jobs_list) > 1:
        warm_up([(path, f) for f in formulations], list(overrides))  # compile here once, not in every worker
    with ProcessPoolExecutor(max_workers=jobs) as pool:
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


def output_paths(stem: str) -> list[str]:
    """The files ``write_outputs`` writes for ``stem``: .csv, .json and .png."""
    return [f"{stem}.csv", f"{stem}.json", f"{stem}.png"]


def check_outputs(stem: str) -> None:
    """Refuse, before any run, an ``--out`` stem whose files could not be written (one line)."""
    for path in output_paths(stem):
        check_output(path, "--out")


def write_outputs(cells: list[SweepCell], stem: str) -> list[str]:
    """``stem``.csv, .json and .png (the recovery frontier: ``figures.write_sweep_figure``; only with
    matplotlib, the extra ``figures``). Returns the paths written."""
    paths = output_paths(stem)
    rows = io.StringIO()
    w = csv.writer(rows)
    w.writerow(["formulation", "direction_deg", "phase", "impulse_max_Ns", "runs", "steps", "impulse_by_step_Ns", "status"])
    for c in cells:
        w.writerow([c.formulation, c.direction_deg, c.phase, c.impulse_max, c.runs, " ".join(map(str, c.steps)),
                    " ".join(f"{x:g}" for x in c.impulse_by_step), c.status])
    write_text(paths[0], rows.getvalue(), "--out")
    write_text(paths[1], json.dumps([json_safe(asdict(c)) for c in cells], indent=2), "--out")
    from .figures import can_draw, write_sweep_figure

    if not can_draw(paths[2]):
        return paths[:2]

    write_sweep_figure(cells, paths[2])
    return paths
