"""``walksim check``: every (scenario, formulation) with an expectation, in parallel, as a table."""

from __future__ import annotations

import json
import os
import time
import traceback
from dataclasses import asdict, dataclass
from pathlib import Path

from ..errors import ScenarioError
from ..outputs import check_directory, write_text
from ..scenario import load_scenario
from .backend import opened, run_all
from .timeout import RunTimeout, default_limit, limit
from .warmup import warm_up


@dataclass
class CheckRow:
    """One checked run: what was expected and what happened."""

    scenario: str
    file: str
    formulation: str
    expected: str
    got: str  # "fall", "no_fall", "error" or "timeout"
    fall_time: float | None
    detail: str  # the fall reason, the minimum ZMP margin, or the error
    wall_time: float

    @property
    def ok(self) -> bool:
        return self.got == self.expected


def scenario_files(paths: list[str]) -> list[Path]:
    """The .toml files named, or found in the directories named (sorted)."""
    files: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            files += sorted(p.glob("*.toml"))
        elif p.is_file():
            files.append(p)
        else:
            raise ScenarioError(f"{p}: no such file or directory")
    return files


def _run_one(job: tuple[str, str, str, list[str], str | None, float | None, str | None, str | None]) -> CheckRow:
    from ..simulate import simulate
    from . import media

    file, name, formulation, overrides, rerun_dir, seconds, video_dir, plot_dir = job
    start = time.perf_counter()
    scenario = load_scenario(file, overrides)
    expected = scenario.expect[formulation]
    recorder = recording = None
    kept = media.observers(video_dir if scenario.plant == "mujoco" else None, plot_dir)
    try:
        with limit(seconds):
            if rerun_dir and scenario.plant == "mujoco":
                from .recording import Recorder

                recording = Path(rerun_dir) / f"{name}_{formulation}.rrd"
                recorder = Recorder(str(recording), scenario_text=Path(file).read_text(errors="replace"))
            r = simulate(scenario, formulation, observers=([recorder] if recorder else []) + kept)
        if recording is not None and r.outcome == expected:
            recording.unlink(missing_ok=True)  # keep the recordings of failed checks only
        problems = media.write(kept, video_dir, plot_dir, f"{name}_{formulation}") if r.outcome != expected else []
        if r.fell:
            detail = r.fall_reason or ""
        elif r.zmp_margin_min is not None:
            detail = f"min ZMP margin {round(r.zmp_margin_min * 1e3, 1) + 0.0:.1f} mm"
        else:
            detail = f"max foot deviation {r.max_foot_deviation * 1e3:.1f} mm"
        detail += "".join(f" ({problem})" for problem in problems)
        return CheckRow(name, file, formulation, expected, r.outcome, r.fall_time, detail, time.perf_counter() - start)
    except RunTimeout as exc:  # a stuck run is a reported mismatch; the others go on
        return CheckRow(name, file, formulation, expected, "timeout", None, str(exc), time.perf_counter() - start)
    except Exception as exc:  # a crashing run is a reported mismatch, not a crash of check
        last = traceback.format_exception_only(type(exc), exc)[-1].strip()
        return CheckRow(name, file, formulation, expected, "error", None, last, time.perf_counter() - start)
    finally:
        if recorder is not None:
            recorder.discard()


def run_check(paths: list[str], overrides: list[str] = (), jobs: int | None = None,
              rerun_dir: str | None = None, timeout: float | None = None, video_dir: str | None = None,
              plot_dir: str | None = None, backend: str = "local", address: str | None = None) -> list[CheckRow]:
    """Validate every scenario first (bad input raises ScenarioError), then run them all.

    With ``rerun_dir``, the recording of every run whose outcome differs from its expectation is
    kept there as SCENARIO_FORMULATION.rrd; with ``video_dir`` and ``plot_dir``, its video
    (SCENARIO_FORMULATION.mp4, MuJoCo plant) and figure (.png). ``timeout``: the wall-clock limit
    of one run [s] (None: ``timeout.default_limit`` of the scenario's duration); a run past it is
    a row ``timeout``. ``backend``, ``jobs``, ``address``: where the runs happen
    (``backend.opened``); a run whose worker died (after its retries) is a row ``error``.
    An interrupt stops every run and propagates.
    """
    if rerun_dir is not None:
        check_directory(rerun_dir, "--rerun-dir")
    work = []
    for f in scenario_files(paths):
        sc = load_scenario(f, overrides)
        seconds = default_limit(sc.duration) if timeout is None else timeout
        for formulation in sc.expect:
            work.append((str(f), sc.name, formulation, list(overrides), rerun_dir, seconds, video_dir, plot_dir))
    if (backend != "local" or (jobs or os.cpu_count() or 1) > 1) and len(work) > 1:
        warm_up([(w[0], w[2]) for w in work], list(overrides))  # compile here once, not in every worker
    with opened(backend, jobs, address) as pool:
        results = run_all(pool, _run_one, work)
    return [r if isinstance(r, CheckRow) else
            CheckRow(w[1], w[0], w[2], load_scenario(w[0], w[3]).expect[w[2]], "error", None, str(r), 0.0)
            for w, r in zip(work, results)]


def format_table(rows: list[CheckRow]) -> str:
    head = f"{'scenario':<22}{'formulation':<12}{'expected':<10}{'got':<9}{'fall t [s]':>10}  {'wall [s]':>8}  detail"
    lines = [head, "-" * len(head)]
    for r in rows:
        mark = "" if r.ok else "  <-- MISMATCH"
        ft = f"{r.fall_time:.2f}" if r.fall_time is not None else "-"
        lines.append(f"{r.scenario:<22}{r.formulation:<12}{r.expected:<10}{r.got:<9}{ft:>10}  {r.wall_time:>8.1f}  {r.detail}{mark}")
    bad = sum(not r.ok for r in rows)
    lines.append(f"{len(rows) - bad} passed, {bad} failed")
    return "\n".join(lines)


def write_json(rows: list[CheckRow], path: str) -> None:
    """The table as JSON, written atomically (``walksim.outputs``)."""
    write_text(path, json.dumps([asdict(r) | {"ok": r.ok} for r in rows], indent=2), "--json")
