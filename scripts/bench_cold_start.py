"""Cold start and warm run of a `walksim run`, each in a fresh subprocess, wall and CPU time.

    python scripts/bench_cold_start.py [--scenario push_lateral] [--formulation l1] [--repeat 3] [--jit]

Cold: ``NUMBA_CACHE_DIR`` and ``XDG_CACHE_HOME`` point at empty temporary folders (what a user
sees right after installing): with the ahead-of-time compiled kernels of the install
(``walksim._kernels``) nothing is compiled; ``--jit`` adds a cold run without them
(``WALKSIM_AOT=0``), which compiles every kernel it calls. Warm: the same command again on the
cache the cold run filled. They alternate ``--repeat`` times; medians are printed (CPU time is
user + system of the subprocess, which a loaded machine inflates less than the wall time). Runs
the walksim that ``python -c 'import walksim'`` finds from another folder (set PYTHONPATH for a checkout).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time


def timed_run(command: list[str], env: dict[str, str], cwd: str) -> tuple[float, float, str]:
    """(wall [s], CPU [s], stderr) of one subprocess, run in ``cwd``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    proc = subprocess.run(command, env=env, cwd=cwd, capture_output=True, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode not in (0, 1):  # 1: the outcome differs from the expectation, still a run
        sys.exit(f"{' '.join(command)} failed ({proc.returncode}): {proc.stderr.strip()}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, proc.stderr


def empty_caches(tmp: str, **extra: str) -> dict[str, str]:
    """This process's environment with numba's and walksim's kernel caches in the empty folder ``tmp``."""
    return dict(os.environ, NUMBA_CACHE_DIR=os.path.join(tmp, "numba"), XDG_CACHE_HOME=os.path.join(tmp, "xdg"), **extra)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default="push_lateral", help="scenario file or shipped name (default: push_lateral)")
    ap.add_argument("--formulation", default="l1")
    ap.add_argument("--repeat", type=int, default=3, help="cold / warm pairs (default: 3)")
    ap.add_argument("--jit", action="store_true", help="also a cold run without the extension (WALKSIM_AOT=0)")
    args = ap.parse_args()
    probe = subprocess.run([sys.executable, "-c", "import walksim._aot as a; print(a._extension() is not None)"],
                           capture_output=True, text=True, cwd=tempfile.gettempdir())
    print(f"ahead-of-time compiled kernels: {'used' if probe.stdout.strip() == 'True' else 'NOT used'}")
    scenario = os.path.abspath(args.scenario) if os.path.exists(args.scenario) else args.scenario
    command = [sys.executable, "-m", "walksim", "run", scenario, "--formulation", args.formulation]
    cold, warm, jit = [], [], []
    for _ in range(args.repeat):
        with tempfile.TemporaryDirectory() as tmp:
            env = empty_caches(tmp)
            # From the temporary folder: ``python -m`` puts the working directory first on sys.path,
            # so run from a checkout it would measure that checkout, not PYTHONPATH's walksim.
            wall, cpu, err = timed_run(command, env, tmp)
            cold.append((wall, cpu))
            said = [line for line in err.splitlines() if "compiling kernels" in line]
            warm.append(timed_run(command, env, tmp)[:2])
        line = (f"cold {wall:6.2f} s wall {cpu:6.2f} s CPU | warm {warm[-1][0]:5.2f} s wall {warm[-1][1]:5.2f} s CPU"
                f" | {said[0] if said else 'no compile notice'}")
        if args.jit:
            with tempfile.TemporaryDirectory() as tmp:
                env = empty_caches(tmp, WALKSIM_AOT="0")
                jit.append(timed_run(command, env, tmp)[:2])
            line += f" | cold without the extension {jit[-1][0]:6.2f} s wall {jit[-1][1]:6.2f} s CPU"
        print(line, flush=True)
    for name, runs in (("cold", cold), ("warm", warm), ("cold without the extension", jit)):
        if not runs:
            continue
        print(f"{name}: median {statistics.median(w for w, _ in runs):.2f} s wall, "
              f"{statistics.median(c for _, c in runs):.2f} s CPU over {len(runs)} runs ({' '.join(args.scenario.split())}, {args.formulation})")


if __name__ == "__main__":
    main()
