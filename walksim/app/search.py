"""How a sweep cell finds its impulses: a search that asks for batches of runs.

A search is a generator: it yields a list of impulses [N s] to try, is sent back a dict
{impulse: survived} for that list, and returns a ``Found``. Which impulses it asks for depends
only on the outcomes it was sent, never on how many workers there are or which run finished
first, so every backend visits the same impulses and reports the same numbers; a batch's runs may
all run at once.
"""

from __future__ import annotations

from dataclasses import dataclass

SCAN_BATCH = 4  # coarse impulses asked for at once (at most SCAN_BATCH - 1 runs past the stop)
STOP_FALLS = 2  # the coarse scan stops after this many consecutive falls
GRID_NOTE = "survival area of the grid"  # how a cell's note says that its number is the grid's area


@dataclass(frozen=True)
class Found:
    """A search's answer [N s]: ``safe``, the largest tried impulse below which every tried
    impulse survived (0: the smallest tried fell); ``survived_max``, the largest tried impulse that
    survived (0: none did); ``note``: empty, or why the search stopped early."""

    safe: float
    survived_max: float
    note: str = ""


def _grid(x: float) -> float:
    return round(x, 9)  # multiples of the scan step and the resolution, without float dust


def _found(tried: dict[float, bool], note: str = "") -> Found:
    falls = [x for x, ok in tried.items() if not ok]
    first_fall = min(falls, default=float("inf"))
    below = [x for x in tried if x < first_fall]
    survived = [x for x, ok in tried.items() if ok]
    return Found(max(below, default=0.0), max(survived, default=0.0), note)


def scan(step: float, resolution: float, ceiling: float):
    """Coarse scan, refined around its first fall.

    The scan tries ``step``, 2 ``step``, ... (``SCAN_BATCH`` at a time) until ``STOP_FALLS``
    consecutive ones fell or it passed ``ceiling``; once its first fall F is known, it also tries
    every multiple of ``resolution`` above the last coarse impulse below F (0 if none) and below F.
    So ``safe`` is resolved to ``resolution`` (to the scan step where a fall sits between two
    coarse impulses that survived, which no finite search can exclude), and ``survived_max`` to
    ``step``.
    """
    tried: dict[float, bool] = {}
    k = 0  # coarse impulses asked for so far
    refined = False
    while True:
        falls = sorted(x for x, ok in tried.items() if not ok)
        coarse = [_grid(i * step) for i in range(1, k + 1)]
        run = 0
        stop = False
        for x in coarse:  # consecutive coarse falls
            run = run + 1 if not tried[x] else 0
            stop |= run >= STOP_FALLS
        batch = []
        if falls and not refined:
            first = min(x for x in coarse if not tried[x])
            below = max((x for x in coarse if x < first), default=0.0)
            n = 1
            while _grid(below + n * resolution) < first - 1e-9:
                batch.append(_grid(below + n * resolution))
                n += 1
            batch = [x for x in batch if x not in tried]
            refined = True
        ceiling_reached = _grid((k + 1) * step) > ceiling + 1e-9
        if not stop and not ceiling_reached:
            new = [_grid(i * step) for i in range(k + 1, k + 1 + SCAN_BATCH) if _grid(i * step) <= ceiling + 1e-9]
            batch += [x for x in new if x not in tried]
            k += len(new)
        if not batch:
            return _found(tried, "" if falls else f"no fall up to {ceiling:g} N s")
        tried.update((yield batch))


def grid(lo: float, step: float, hi: float):
    """Every impulse of the grid ``lo``, ``lo`` + ``step``, ..., ``hi``, asked for at once.

    Near a limit survival is not monotone in the impulse (a fall sits between survived ones), so
    which impulses a scan happens to try moves its answer; this counts the survivors instead.
    ``safe`` is the survival area ``lo`` + ``step`` (survivors - 1): the largest impulse that a
    survival monotone in the impulse, with the same count, would reach (0 at the least). It takes
    every impulse below ``lo`` as survived and none above ``hi``. The note names the grid (so that
    a cell's record says what its number is) and says where ``lo`` fell or ``hi`` survived.
    ``survived_max`` is the largest that survived.
    """
    points = [_grid(lo + n * step) for n in range(int(round((hi - lo) / step)) + 1)]
    tried = yield points
    count = sum(bool(tried[x]) for x in points)
    notes = [f"{GRID_NOTE} {points[0]:g}-{points[-1]:g} N s by {step:g}"]
    notes += [f"fell at the grid's lowest {points[0]:g} N s"] if not tried[points[0]] else []
    notes += [f"survived the grid's highest {points[-1]:g} N s"] if tried[points[-1]] else []
    return Found(max(_grid(lo + step * (count - 1)), 0.0), max((x for x in points if tried[x]), default=0.0),
                 "; ".join(notes))


def bisection(resolution: float, start: float = 1.0, ceiling: float = 1e3):
    """``sweep.largest_survived`` as a search (one impulse at a time): doubling from ``start``,
    then bisection; it assumes survival is monotone and reports one crossing."""
    tried: dict[float, bool] = {}

    def ok(x):
        return tried[x]

    tried.update((yield [resolution]))
    if not tried[resolution]:
        return Found(0.0, 0.0)
    lo, hi = resolution, max(start, 2 * resolution)
    while hi <= ceiling:
        tried.update((yield [hi]))
        if not ok(hi):
            break
        lo, hi = hi, 2 * hi
    while hi - lo > resolution:
        mid = (lo + hi) / 2
        tried.update((yield [mid]))
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return Found(lo, max(x for x, s in tried.items() if s))


def run_search(search, ok) -> tuple[Found, dict[float, bool]]:
    """Drive ``search`` with ``ok(impulse) -> bool``, one run at a time, in this process: its
    ``Found`` and every tried impulse's outcome."""
    tried: dict[float, bool] = {}
    try:
        batch = next(search)
        while True:
            outcomes = {x: ok(x) for x in batch}
            tried.update(outcomes)
            batch = search.send(outcomes)
    except StopIteration as stop:
        return stop.value, tried
