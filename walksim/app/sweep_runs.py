"""The sweep's scheduler: every cell's searches, their runs on a backend, the cells as they finish.

Runs go out in cell order (then step, then impulse) whenever the backend has room, so the
earliest unfinished cells finish first (what an interrupt keeps) and a cell's batch runs at once
when the workers would otherwise be idle. The outcomes a search is sent do not depend on that
order (``search``), so neither do the cells.
"""

from __future__ import annotations

import heapq
import math
import os
import sys
from dataclasses import dataclass, field, replace
from statistics import median

from .backend import WorkerDied, opened
from .timeout import RunTimeout


@dataclass
class Cell:
    """A cell being searched: one run template and one search per step."""

    index: int
    formulation: str
    direction: float
    phase: float
    runs_by_step: list  # sweep.PushRun, impulse 0
    searches: list
    tried: list[dict] = field(default_factory=list)  # per step {impulse: survived}
    found: list = field(default_factory=list)  # per step search.Found, None while searching
    waiting: list[set] = field(default_factory=list)  # per step, the impulses of its batch still running
    batch: list[dict] = field(default_factory=list)  # per step, the outcomes of its batch so far
    runs: int = 0
    status: str = "ok"

    def __post_init__(self):
        n = len(self.searches)
        self.tried, self.found = [{} for _ in range(n)], [None] * n
        self.waiting, self.batch = [set() for _ in range(n)], [{} for _ in range(n)]

    @property
    def done(self) -> bool:
        return self.status != "ok" or all(f is not None for f in self.found)

    def numbers(self, steps: list[int]) -> tuple:
        """The fields of a ``sweep.SweepCell`` after (formulation, direction, phase)."""
        tried = [[[x, ok] for x, ok in sorted(t.items())] for t in self.tried]
        if self.status != "ok":
            return math.nan, self.runs, list(steps), [], self.status, math.nan, [], tried, ""
        safe = [f.safe for f in self.found]
        best = [f.survived_max for f in self.found]
        note = "; ".join(dict.fromkeys(part for f in self.found for part in f.note.split("; ") if part))
        return median(safe), self.runs, list(steps), safe, "ok", median(best), best, tried, note

    def smallest_fall(self):
        """The run of the smallest impulse that fell (over the steps), or None."""
        falls = [(x, s) for s, t in enumerate(self.tried) for x, ok in t.items() if not ok]
        if not falls:
            return None
        x, s = min(falls)
        return replace(self.runs_by_step[s], impulse=x)


@dataclass(frozen=True)
class Media:
    """Where a cell's smallest fall is kept: rerun recording, video, figure directories."""

    rerun_dir: str | None
    video_dir: str | None
    plot_dir: str | None


def _failure(exc: BaseException) -> str:
    if isinstance(exc, RunTimeout):
        return f"timeout: {exc}"
    if isinstance(exc, WorkerDied):
        return f"error: {exc}"
    return f"error: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}".rstrip(": ")


def drive(cells: list[Cell], total: int, already: int, backend: str, jobs: int | None, address: str | None,
          progress, media: Media | None, warm: list[tuple[str, str]], overrides: list[str]):
    """Search ``cells`` on ``backend``; yields each cell as it finishes. ``total``, ``already``:
    the grid's cells and those finished before (the progress bar); ``warm``: the (scenario,
    formulation) whose kernels are compiled here first. An interrupt stops every run before it
    propagates."""
    from .sweep import push_media, push_run

    if not cells:
        return
    if (backend != "local" or (jobs or os.cpu_count() or 1) > 1) and sum(len(c.searches) for c in cells) > 1:
        from .warmup import warm_up

        warm_up(warm, overrides)  # compile here once, not in every worker
    with opened(backend, jobs, address) as pool:
        bar = _bar(total, already, progress)
        ready: list[tuple[int, int, float]] = []
        inflight: dict = {}

        def ask(cell: Cell, s: int, outcomes: dict | None) -> None:
            try:
                batch = next(cell.searches[s]) if outcomes is None else cell.searches[s].send(outcomes)
            except StopIteration as stop:
                cell.found[s] = stop.value
                return
            cell.waiting[s], cell.batch[s] = set(batch), {}
            for x in batch:
                heapq.heappush(ready, (cell.index, s, x))

        by_index = {c.index: c for c in cells}
        for cell in cells:
            for s in range(len(cell.searches)):
                ask(cell, s, None)
        try:
            pending = len(cells)
            while pending or inflight:
                while ready and len(inflight) < pool.capacity:
                    i, s, x = heapq.heappop(ready)
                    cell = by_index[i]
                    if cell.status == "ok":
                        inflight[pool.submit(push_run, replace(cell.runs_by_step[s], impulse=x))] = (cell, s, x)
                for handle, value in pool.wait(inflight):
                    item = inflight.pop(handle)
                    if item[0] == "media":
                        for problem in value if isinstance(value, list) else [_failure(value)]:
                            bar.write(f"walksim sweep: {problem}", file=sys.stderr)
                        continue
                    cell, s, x = item
                    if cell.done:  # a run of a cell that already failed
                        continue
                    cell.runs += 1
                    if isinstance(value, BaseException):
                        cell.status = _failure(value)
                    else:
                        cell.tried[s][x] = cell.batch[s][x] = bool(value)
                        cell.waiting[s].discard(x)
                        if not cell.waiting[s]:
                            ask(cell, s, cell.batch[s])
                    if cell.done:
                        pending -= 1
                        bar.set_postfix_str(f"{sum(c.runs for c in cells)} runs", refresh=False)
                        bar.update(1)
                        yield cell
                        fall = cell.smallest_fall() if media is not None and cell.status == "ok" else None
                        if fall is not None:
                            stem = f"{cell.formulation}_{cell.direction:g}deg_phase{cell.phase:g}_fall"
                            rrd = os.path.join(media.rerun_dir, f"{stem}.rrd") if media.rerun_dir else None
                            job = (fall, rrd, media.video_dir, media.plot_dir, stem)
                            inflight[pool.submit(push_media, job)] = ("media", cell, 0)
        finally:
            bar.close()


def _bar(total: int, already: int, out):
    """A tqdm bar of cells (rate and time left) on ``out``; none when ``out`` is None."""
    from tqdm import tqdm

    return tqdm(total=total, initial=already, desc="sweep", unit="cell", file=out, disable=out is None,
                dynamic_ncols=True, smoothing=0.1)
