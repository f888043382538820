"""``walksim sweep``: the push impulses a formulation survives, per (formulation, direction, phase).

Each cell varies the impulse of the scenario's first push (its body is kept; its direction, phase
and duration are the cell's). Near a limit survival is not monotone in the impulse (a fall can
sit between two survived impulses), so a cell is found by a coarse scan refined around its first
fall (``search.scan``) and reports two numbers: ``impulse_max``, the largest tried impulse below
which every tried impulse survived, and ``impulse_survived_max``, the largest tried impulse that
survived. A cell can also be searched at several steps of the gait, all with the same support
foot, and report the medians. Every simulation is one call on a backend (``backend``: local
processes or Ray); a cell's runs go out as soon as its search asks for them, the earliest cells
first, and each finished cell is appended to the sweep's journal (``journal``), from which
``resume`` goes on.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import sys
from dataclasses import asdict, dataclass, field
from statistics import median

from ..errors import ScenarioError
from ..outputs import check_directory, check_output, discard, write_text
from ..planning.footsteps import reference_footsteps
from ..result import json_safe
from ..scenario import load_scenario
from .timeout import RunTimeout, default_limit, limit

SCAN_STEP = 0.25  # [N s] the coarse scan's step (default of --scan)
MAX_IMPULSE = 10.0  # [N s] the scan's ceiling (default of --max-impulse)


@dataclass
class SweepCell:
    """One cell [N s]: ``impulse_max``, the largest tried impulse below which every tried impulse
    survived (0 if the smallest tried fell; with several steps, the median over them; NaN when a
    run timed out or crashed, ``status`` saying which), how many runs it took, the push's steps
    with that number at each, the largest tried impulse survived (median over the steps, and at
    each) and, per step, every tried impulse with its outcome ([impulse, survived], increasing)."""

    formulation: str
    direction_deg: float
    phase: float
    impulse_max: float
    runs: int
    steps: list[int] = field(default_factory=list)
    impulse_by_step: list[float] = field(default_factory=list)
    status: str = "ok"  # or "timeout: ..." (a run passed its wall-clock limit), "error: ..." (a run crashed)
    impulse_survived_max: float = math.nan
    survived_max_by_step: list[float] = field(default_factory=list)
    tried: list[list[list]] = field(default_factory=list)
    note: str = ""  # e.g. no fall up to the scan's ceiling

    @classmethod
    def from_dict(cls, row: dict) -> "SweepCell":
        """A cell from its JSON (``None`` where JSON has no NaN)."""
        row = dict(row)
        for key in ("impulse_max", "impulse_survived_max"):
            row[key] = math.nan if row.get(key) is None else row[key]
        return cls(**row)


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
    from .search import bisection, run_search

    return run_search(bisection(resolution, start, ceiling), ok)[0].safe


@dataclass(frozen=True)
class PushRun:
    """One simulation of a sweep: the scenario file, its overrides (the step included), the
    formulation, the push (direction [deg], phase, duration [s], impulse [N s]) and the run's
    wall-clock limit [s]."""

    path: str
    overrides: tuple[str, ...]
    formulation: str
    direction: float
    phase: float
    duration: float
    impulse: float
    seconds: float | None


def push_run(run: PushRun) -> bool:
    """Whether the run survives (a backend's call: ``RunTimeout`` or any error propagate)."""
    return survives(run.path, list(run.overrides), run.formulation, run.direction, run.phase, run.duration,
                    run.impulse, None, run.seconds)


def push_media(job: tuple[PushRun, str | None, str | None, str | None, str]) -> list[str]:
    """Run ``run`` again (deterministic: it falls again) keeping its rerun recording (at
    ``recording``), video (VIDEO_DIR/STEM.mp4) and figure (PLOT_DIR/STEM.png); one line per file
    that could not be written."""
    from . import media

    run, recording, video_dir, plot_dir, stem = job
    observers = media.observers(video_dir, plot_dir)
    probe = recording + ".probe" if recording else None
    try:
        survived = survives(run.path, list(run.overrides), run.formulation, run.direction, run.phase, run.duration,
                            run.impulse, probe, run.seconds, observers)
    except RunTimeout as exc:
        discard(probe)
        return [f"{stem}: the kept run: {exc}"]
    if probe:
        if not survived and os.path.exists(probe):
            os.replace(probe, recording)
        else:
            discard(probe)
    if survived:
        return [f"{stem}: the kept run survived when run again"]
    return media.write(observers, video_dir, plot_dir, stem)


class SweepInterrupted(KeyboardInterrupt):
    """An interrupt stopped the sweep; ``done`` of ``total`` cells are in the journal ``journal``."""

    def __init__(self, done: int, total: int, journal: str | None):
        super().__init__(f"{done} of {total} cells finished")
        self.done, self.total, self.journal = done, total, journal


def run_sweep(path: str, formulations: list[str], directions: int, phases: list[float], duration: float,
              resolution: float, overrides: list[str] = (), jobs: int | None = None, progress=sys.stderr,
              rerun_dir: str | None = None, steps: list[int] | None = None, timeout: float | None = None,
              video_dir: str | None = None, plot_dir: str | None = None, *, scan: float = SCAN_STEP,
              max_impulse: float = MAX_IMPULSE, search: str = "scan", grid_from: float | None = None,
              backend: str = "local", address: str | None = None, journal: str | None = None,
              resume: bool = False) -> list[SweepCell]:
    """Every cell of the grid, in grid order; validates the scenario first (it must have a push
    to vary).

    ``steps``: the support steps to push in, each cell searched at each of them and reporting the
    medians (None: the scenario's push step); they must all have the support foot of the
    scenario's push step, so that a direction means the same towards the swing foot. ``scan``,
    ``resolution``, ``max_impulse`` [N s]: the search's coarse step, refinement and ceiling
    (``search="bisection"``: the doubling and bisection of ``largest_survived`` instead;
    ``search="grid"``: ``grid_from``, ``grid_from`` + ``resolution``, ... up to ``max_impulse``,
    and the survival area of ``search.grid`` as ``impulse_max``). With
    ``rerun_dir``, each cell keeps the recording of the smallest impulse that fell there (with
    ``video_dir`` and ``plot_dir``, its video and figure), from one more run at that impulse.
    ``timeout``: the wall-clock limit of one run [s] (None: ``timeout.default_limit`` of the
    scenario's duration); a cell with a run past it reports status ``timeout``, one whose run
    crashed ``error``. ``journal``: the JSON-lines file each finished cell is appended to;
    ``resume``: skip the cells it already holds (except crashed ones). ``backend``, ``jobs``,
    ``address``: where the runs happen (``backend.opened``). An interrupt stops every run
    and raises ``SweepInterrupted``.
    """
    from .search import bisection
    from .search import grid as grid_search
    from .search import scan as scan_search

    if rerun_dir is not None:
        check_directory(rerun_dir, "--rerun-dir")
    if search not in ("scan", "bisection", "grid"):
        raise ValueError(f"unknown search {search!r}")
    if search == "grid" and not (grid_from is not None and 0 < grid_from <= max_impulse):
        raise ScenarioError(f"--grid-from {grid_from} (valid: > 0 and at most --max-impulse, {max_impulse:g})")
    if not (scan > 0 and resolution > 0 and max_impulse >= scan):
        raise ScenarioError(f"--scan {scan:g}, --resolution {resolution:g}, --max-impulse {max_impulse:g} "
                            "(valid: all > 0, --max-impulse >= --scan)")
    path = os.path.abspath(path)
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
    grid = [(f, 360.0 * i / directions, p) for f in formulations for i in range(directions) for p in phases]

    def new_search():
        if search == "bisection":
            return bisection(resolution)
        if search == "grid":
            return grid_search(grid_from, resolution, max_impulse)
        return scan_search(scan, resolution, max_impulse)

    from .journal import Journal, settings
    from .sweep_runs import Cell, Media, drive

    book = None
    if journal is not None:
        book = Journal(journal, settings(path, list(overrides), duration, resolution, scan, max_impulse, steps,
                                         seconds, search, grid_from if search == "grid" else None), resume)
    finished = {} if book is None else {k: SweepCell.from_dict(row) for k, row in book.finished.items()
                                        if not row["status"].startswith("error")}
    todo = [Cell(i, f, d, p, [PushRun(path, (*overrides, f"pushes.0.step={m}"), f, d, p, duration, 0.0, seconds)
                             for m in steps], [new_search() for _ in steps])
            for i, (f, d, p) in enumerate(grid) if (f, d, p) not in finished]
    keep = Media(rerun_dir, video_dir, plot_dir) if (rerun_dir or video_dir or plot_dir) else None
    cells = dict(finished)
    runs = drive(todo, len(grid), len(grid) - len(todo), backend, jobs, address, progress, keep,
                 [(path, f) for f in formulations], list(overrides))
    try:
        for cell in runs:
            c = SweepCell(cell.formulation, cell.direction, cell.phase, *cell.numbers(steps))
            cells[(c.formulation, c.direction_deg, c.phase)] = c
            if book is not None:
                book.append(asdict(c))
    except KeyboardInterrupt:
        raise SweepInterrupted(sum(k in cells for k in grid), len(grid), journal) from None
    finally:
        runs.close()  # stops the runs still out, if any
        if book is not None:
            book.close()
    return [cells[k] for k in grid]


def output_paths(stem: str) -> list[str]:
    """The files ``write_outputs`` writes for ``stem``: .csv, .json and .png."""
    return [f"{stem}.csv", f"{stem}.json", f"{stem}.png"]


def check_outputs(stem: str) -> None:
    """Refuse, before any run, an ``--out`` stem whose files could not be written (one line)."""
    from .journal import journal_path

    for path in [*output_paths(stem), journal_path(stem)]:
        check_output(path, "--out")


def write_outputs(cells: list[SweepCell], stem: str) -> list[str]:
    """``stem``.csv, .json and .png (the recovery frontier: ``figures.write_sweep_figure``; only with
    matplotlib, the extra ``figures``). Returns the paths written."""
    paths = output_paths(stem)
    rows = io.StringIO()
    w = csv.writer(rows)
    w.writerow(["formulation", "direction_deg", "phase", "impulse_max_Ns", "runs", "steps", "impulse_by_step_Ns", "status",
                "impulse_survived_max_Ns", "survived_max_by_step_Ns", "note"])
    for c in cells:
        w.writerow([c.formulation, c.direction_deg, c.phase, c.impulse_max, c.runs, " ".join(map(str, c.steps)),
                    " ".join(f"{x:g}" for x in c.impulse_by_step), c.status, c.impulse_survived_max,
                    " ".join(f"{x:g}" for x in c.survived_max_by_step), c.note])
    write_text(paths[0], rows.getvalue(), "--out")
    write_text(paths[1], json.dumps(json_safe(cells), indent=2), "--out")
    from .figures import can_draw, write_sweep_figure

    if not can_draw(paths[2]):
        return paths[:2]

    write_sweep_figure(cells, paths[2])
    return paths
