"""Where the runs of ``check``, ``sweep`` and ``envelope`` happen: local worker processes or Ray.

Both backends take one function call per simulation (``submit``), report calls as they finish
(``wait``) and stop at once on ``close(cancel=True)``: an interrupted batch leaves no worker
running. The local backend is a process pool whose workers ignore SIGINT (the parent decides what
an interrupt stops) and whose dead workers are replaced, their calls retried ``RETRIES`` times.
The Ray backend (``walksim[ray]``, imported only here and only when asked for) runs each call as
one Ray task, retried by Ray ``RETRIES`` times when its worker dies; a Ray worker process serves
many tasks, so the model and the compiled kernels load once per worker, as in a local worker.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from contextlib import contextmanager
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor
from concurrent.futures import wait as wait_futures
from concurrent.futures.process import BrokenProcessPool

from ..errors import ScenarioError

RETRIES = 2  # a call whose worker died is run again this many times, then reported as crashed
BACKENDS = ("local", "ray")


class WorkerDied(Exception):
    """A call's worker process died (killed, out of memory, a crash in compiled code) ``RETRIES``
    + 1 times."""


# The workers are forked: they inherit the parent's compiled kernels (and, in the tests, its
# monkeypatches); Python 3.14 no longer forks by default on Linux.
_FORK = multiprocessing.get_context("fork")


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class _Call:
    """A local call: the function, its argument, how often its worker died running it alone, and
    its future (None while it waits its turn)."""

    __slots__ = ("fn", "arg", "deaths", "future")

    def __init__(self, fn, arg):
        self.fn, self.arg, self.deaths, self.future = fn, arg, 0, None


class LocalBackend:
    """``jobs`` worker processes on this machine (forked: they inherit the parent's compiled
    kernels and imported modules).

    A worker that dies breaks the whole pool, and which call killed it is not known: a new pool
    runs the calls that were in flight again one at a time, so that a death then is that call's;
    a call whose worker died ``RETRIES`` + 1 times alone fails with ``WorkerDied``. Calls
    submitted meanwhile wait until those have finished.
    """

    name = "local"

    def __init__(self, jobs: int | None = None):
        self.workers = jobs or os.cpu_count() or 1
        self._pool = ProcessPoolExecutor(self.workers, mp_context=_FORK, initializer=_ignore_sigint)
        self._suspects: list[_Call] = []  # after a death: run one at a time, the first one running
        self._held: list[_Call] = []  # submitted while suspects run

    @property
    def capacity(self) -> int:
        """How many calls to keep in flight: one per worker and one queued, so that a worker
        finishing a call finds the next one waiting."""
        return self.workers + 1

    def submit(self, fn, arg) -> _Call:
        call = _Call(fn, arg)
        if self._suspects:
            self._held.append(call)
        else:
            self._start(call)
        return call

    def _start(self, call: _Call) -> None:
        try:
            call.future = self._pool.submit(call.fn, call.arg)
        except BrokenProcessPool as exc:  # a worker died since the last wait, which will see this
            call.future = Future()
            call.future.set_exception(exc)

    def wait(self, calls) -> list:
        """[(call, its result or the exception it raised)] of the given calls that finished (none
        when a worker died: the calls are then run again)."""
        running = {c.future: c for c in calls if c.future is not None}
        done, _ = wait_futures(list(running), return_when=FIRST_COMPLETED)
        if any(isinstance(f.exception(), BrokenProcessPool) for f in done):
            self._recover([c for c in calls if c.future is not None and
                           (not c.future.done() or isinstance(c.future.exception(), BrokenProcessPool))])
            return []
        out = []
        for future in done:
            call = running[future]
            exc = future.exception()
            out.append((call, exc if exc is not None else future.result()))
            if self._suspects and call is self._suspects[0]:
                self._next_suspect()
        return out

    def _next_suspect(self) -> None:
        self._suspects.pop(0)
        if self._suspects:
            self._start(self._suspects[0])
        else:
            for call in self._held:
                self._start(call)
            self._held = []

    def _recover(self, broken: list[_Call]) -> None:
        self._terminate()
        self._pool = ProcessPoolExecutor(self.workers, mp_context=_FORK, initializer=_ignore_sigint)
        if self._suspects:  # the one running alone killed its worker
            culprit = self._suspects[0]
            culprit.deaths += 1
            if culprit.deaths > RETRIES:
                culprit.future = Future()
                culprit.future.set_exception(WorkerDied(f"worker process died {culprit.deaths} times"))
                self._next_suspect()
                return
        else:
            self._suspects = broken
        for call in self._suspects:
            call.future = None
        self._start(self._suspects[0])

    def _terminate(self) -> None:
        # ProcessPoolExecutor has no public way to stop running calls before Python 3.14
        # (terminate_workers); its processes are terminated directly.
        for process in list((getattr(self._pool, "_processes", None) or {}).values()):
            if process.is_alive():
                process.terminate()
        self._pool.shutdown(wait=True, cancel_futures=True)

    def close(self, cancel: bool = False) -> None:
        """Wait for the workers to exit; ``cancel``: stop the running calls first."""
        if cancel:
            self._terminate()
        else:
            self._pool.shutdown(wait=True)


class RayBackend:
    """One Ray task per call, on the cluster at ``address`` (``auto``: ``RAY_ADDRESS`` or the
    cluster started on this machine by ``ray start``) or, with no address, on a Ray instance of
    ``jobs`` CPUs started here and stopped by ``close``."""

    name = "ray"

    def __init__(self, jobs: int | None = None, address: str | None = None):
        import ray  # (``opened`` has checked that it is installed: ``check_backend``)

        self._ray = ray
        self._started = not ray.is_initialized()
        address = address or os.environ.get("RAY_ADDRESS") or None  # Ray's own rule, made explicit
        if self._started:
            try:
                if address:
                    ray.init(address=address, include_dashboard=False, log_to_driver=False, logging_level="ERROR")
                else:  # workers at the driver's priority, as local workers (Ray's default is nice 15)
                    ray.init(num_cpus=jobs or os.cpu_count() or 1, include_dashboard=False, log_to_driver=False,
                             logging_level="ERROR", _system_config={"worker_niceness": os.nice(0)})
            except ConnectionError as exc:
                raise ScenarioError(f"--address {address}: no Ray cluster there ({str(exc).splitlines()[0]}); "
                                    "valid: auto, or the head's HOST:PORT") from None
        self._remote: dict = {}
        self._out: set = set()  # tasks sent and not yet reported
        self.workers = int(ray.cluster_resources().get("CPU", 1))

    @property
    def capacity(self) -> int:
        """How many tasks to keep in flight: one per CPU of the cluster, plus one each so that a
        worker finishing a task finds the next one already sent."""
        return 2 * self.workers

    def submit(self, fn, arg):
        remote = self._remote.get(fn)
        if remote is None:
            remote = self._remote[fn] = self._ray.remote(num_cpus=1, max_retries=RETRIES)(fn)
        ref = remote.remote(arg)
        self._out.add(ref)
        return ref

    def wait(self, handles) -> list:
        ray = self._ray
        done, _ = ray.wait(list(handles), num_returns=1)
        out = []
        for ref in done:
            self._out.discard(ref)
            try:
                out.append((ref, ray.get(ref)))
            except ray.exceptions.RayTaskError as exc:  # the call raised: its own exception, as locally
                out.append((ref, exc.cause if isinstance(exc.cause, BaseException) else exc.as_instanceof_cause()))
            except (ray.exceptions.WorkerCrashedError, ray.exceptions.NodeDiedError, ray.exceptions.OutOfMemoryError,
                    ray.exceptions.RayError) as exc:
                out.append((ref, WorkerDied(f"{type(exc).__name__} after {RETRIES} retries")))
        return out

    def close(self, cancel: bool = False) -> None:
        """Disconnect (and stop the Ray instance started here); ``cancel``: stop the tasks still
        out first, which on a cluster would otherwise run on."""
        if cancel:
            for ref in self._out:
                self._ray.cancel(ref, force=True)
        self._out.clear()
        if self._started:
            self._ray.shutdown()


def check_backend(name: str, address: str | None = None) -> None:
    """Refuse (``ScenarioError``) an unknown backend, an address without Ray, or Ray not installed:
    before any run, so that a sweep does not compile and warm up first."""
    if name not in BACKENDS:
        raise ScenarioError(f"--backend {name} (valid: {', '.join(BACKENDS)})")
    if address and name != "ray":
        raise ScenarioError(f"--address {address}: only with --backend ray")
    if name == "ray":
        import importlib.util

        if importlib.util.find_spec("ray") is None:
            raise ScenarioError("--backend ray: needs Ray: pip install 'walksim[ray]'")


@contextmanager
def opened(name: str = "local", jobs: int | None = None, address: str | None = None):
    """The backend ``name`` (``BACKENDS``; ``address`` only with Ray), closed on leaving: its
    running calls stopped first if the block raised (an interrupt included)."""
    check_backend(name, address)
    backend = LocalBackend(jobs) if name == "local" else RayBackend(jobs, address)
    cancel = True
    try:
        yield backend
        cancel = False
    finally:
        backend.close(cancel=cancel)


def run_all(backend, fn, jobs: list, progress=None) -> list:
    """``fn(job)`` for every job, in job order; results are exceptions when a call raised or its
    worker died. ``progress``: called with each finished count. An interrupt stops the backend's
    calls before it propagates."""
    pending = list(enumerate(jobs))
    pending.reverse()
    inflight: dict = {}
    results: list = [None] * len(jobs)
    finished = 0
    while pending or inflight:
        while pending and len(inflight) < backend.capacity:
            i, job = pending.pop()
            inflight[backend.submit(fn, job)] = i
        for handle, value in backend.wait(inflight):
            results[inflight.pop(handle)] = value
            finished += 1
            if progress is not None:
                progress(finished)
    return results
