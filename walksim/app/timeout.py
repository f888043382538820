"""A wall-clock limit on one run, for the batch commands (``check``, ``sweep``).

Each run of a batch happens in a worker process; ``limit(seconds)`` arms a real-time timer there
and raises ``RunTimeout`` in the run when it expires, so the worker goes on with its next job.
Every solver call in walksim has an iteration bound (``walksim.qp``), so the run reaches Python
code again, where the exception is raised, within one solve.
"""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator

BASE_S = 60.0  # model loading, kernel compilation or cache loading
PER_SIM_S = 30.0  # wall seconds per simulated second; a loaded machine runs the MuJoCo loop at ~1x


class RunTimeout(Exception):
    """A run took longer than its wall-clock limit."""


def default_limit(duration: float) -> float:
    """The default wall-clock limit [s] of a run of ``duration`` simulated seconds."""
    return BASE_S + PER_SIM_S * duration


@contextlib.contextmanager
def limit(seconds: float | None) -> Iterator[None]:
    """Raise ``RunTimeout`` in the body once ``seconds`` of wall time have passed (None or <= 0:
    no limit). Main thread only (a worker process's)."""
    if seconds is None or seconds <= 0:
        yield
        return

    message = f"no result after {seconds:g} s of wall time"
    expired = []

    def expire(signum, frame):
        expired.append(True)
        raise RunTimeout(message)

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    except RunTimeout:
        raise
    except Exception as exc:
        if expired:  # raised inside a compiled kernel, the timeout surfaces as numba's SystemError
            raise RunTimeout(message) from exc
        raise
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
