"""Real-time factor of two checkouts of walksim, measured alternately in one run.

    python scripts/bench_ab.py BEFORE_DIR AFTER_DIR [--rounds 5] [--scenario walk_forward] [--formulation l1]

A refactor or a speed-up is judged against the code before it on the same machine at the same
time: each round runs the scenario (10 s, no push, after a warm-up that loads the kernels) once
with each checkout's sources (``PYTHONPATH``), in turn, in fresh processes, and prints the median
real-time factor of the loop of each and their ratio, by wall time and by the process's CPU time
(on a shared machine the other processes' load stretches wall times more than CPU times), and
the load average. Works with checkouts from before
``walksim.simulate`` existed (they have ``walksim.run.run_scenario``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from statistics import median

PROBE = """
import json, sys, time
import walksim
from walksim.scenario import load_scenario
run = getattr(walksim, "simulate", None) or __import__("walksim.run", fromlist=["run_scenario"]).run_scenario
import inspect
path, formulation, seconds = sys.argv[1], sys.argv[2], float(sys.argv[3])
# The runs drop the pushes; a loader that checks them against the duration is told so.
kw = {"pushes": False} if "pushes" in inspect.signature(load_scenario).parameters else {}
run(load_scenario(path, ["duration=0.5"], **kw), formulation, push=False)
scenario = load_scenario(path, [f"duration={seconds}"], **kw)
cpu = time.process_time()
r = run(scenario, formulation, push=False)
cpu = time.process_time() - cpu
print(json.dumps({"rtf": r.sim_time / r.wall_time, "rtf_cpu": r.sim_time / cpu}))
"""


def measure(checkout: str, scenario: str, formulation: str, seconds: float) -> tuple[float, float]:
    env = dict(os.environ, PYTHONPATH=checkout)
    path = os.path.join(checkout, "scenarios", f"{scenario}.toml")
    # cwd: ``python -c`` puts the working directory ahead of PYTHONPATH, so run from another
    # checkout it would time that one
    out = subprocess.run([sys.executable, "-c", PROBE, path, formulation, str(seconds)], env=env, check=True,
                         capture_output=True, text=True, cwd=checkout).stdout
    result = json.loads(out.strip().splitlines()[-1])
    return result["rtf"], result["rtf_cpu"]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("before")
    p.add_argument("after")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--scenario", default="walk_forward")
    p.add_argument("--formulation", default="l1")
    p.add_argument("--seconds", type=float, default=10.0)
    args = p.parse_args()
    a, b, a_cpu, b_cpu = [], [], [], []
    for i in range(args.rounds):
        for checkout, wall, cpu in ((args.before, a, a_cpu), (args.after, b, b_cpu)):
            w, c = measure(checkout, args.scenario, args.formulation, args.seconds)
            wall.append(w)
            cpu.append(c)
        print(f"round {i + 1}: before {a[-1]:.1f} (CPU {a_cpu[-1]:.1f}), after {b[-1]:.1f} (CPU {b_cpu[-1]:.1f})", flush=True)
    print(f"real-time factor, median of {args.rounds}: before {median(a):.1f}, after {median(b):.1f} "
          f"(after / before x{median(b) / median(a):.2f})")
    print(f"simulated over CPU seconds (the load of a shared machine counts less), median: before {median(a_cpu):.1f}, "
          f"after {median(b_cpu):.1f} (x{median(b_cpu) / median(a_cpu):.2f})")
    if hasattr(os, "getloadavg"):
        print("load average at the end: " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))


if __name__ == "__main__":
    main()
