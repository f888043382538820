"""Each entry point's call: the ahead-of-time compiled extension against numba's JIT, on real arguments.

    python scripts/bench_aot.py [--scenario walk_forward] [--formulation l1] [--number 2000]

A short run (2 s simulated) records the first arguments every entry point of ``walksim._aot``
is called with; then each entry point is timed on them, the extension's function and the numba
dispatcher alternated (best of 5 repeats of ``--number`` calls each), and the results compared on copies of the
arguments (the same bits expected). The dispatchers compile on a cold kernel cache first (about a minute).
Needs the extension built from these sources (``pip install`` of this checkout).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import timeit

import numpy as np

import walksim
import walksim.control.controller  # noqa: F401 (the modules with call sites, imported before they are patched)
import walksim.plants.mujoco_plant  # noqa: F401
from walksim import _aot
from walksim.resources import scenario_path


def _copies(args: tuple) -> tuple:
    return tuple(x.copy() if isinstance(x, np.ndarray) else x for x in args)


def _same(a, b) -> bool:
    if a is None or b is None:  # (a kernel that fills its outputs returns nothing)
        return a is b
    if isinstance(a, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default="walk_forward")
    ap.add_argument("--formulation", default="l1")
    ap.add_argument("--number", type=int, default=2000, help="calls per repeat (default: 2000)")
    args = ap.parse_args()
    module = _aot._extension()
    if module is None:
        sys.exit("walksim._kernels is not built from these sources (pip install this checkout first)")
    by_function = {getattr(module, _aot.exported_name(e)): e for e in _aot.ENTRY_POINTS}
    recorded: dict[str, tuple] = {}

    def recorder(function, entry):
        def call(*a):
            recorded.setdefault(entry, _copies(a))
            return function(*a)
        return call

    for name, mod in list(sys.modules.items()):
        if name.startswith("walksim"):
            for attribute, value in list(vars(mod).items()):
                if attribute.startswith("_call_") and value in by_function:
                    setattr(mod, attribute, recorder(value, by_function[value]))
    scenario = walksim.load_scenario(scenario_path(args.scenario), ["duration=2.0"])
    walksim.simulate(scenario, args.formulation)
    print(f"{'entry point':44s} {'extension':>10s} {'JIT':>8s}  [us a call; best of 5 x {args.number}]")
    for entry in _aot.ENTRY_POINTS:
        if entry not in recorded:
            print(f"{entry:44s} not called in this run")
            continue
        module_name, function = entry.split(":")
        dispatcher = getattr(importlib.import_module(module_name), function)
        jit = _aot._FirstCall(dispatcher, _aot.ENTRY_POINTS[entry])
        ext = getattr(module, _aot.exported_name(entry))
        a = recorded[entry]
        same = _same(ext(*_copies(a)), jit(*_copies(a)))  # on copies: some kernels write into their inputs
        times = {}
        for label, f in (("ext", ext), ("jit", jit._dispatcher)):  # the dispatcher itself, no wrapper
            times[label] = min(timeit.repeat(lambda: f(*a), number=args.number, repeat=5)) / args.number * 1e6
        print(f"{entry:44s} {times['ext']:10.2f} {times['jit']:8.2f}  {'same result' if same else 'RESULTS DIFFER'}")


if __name__ == "__main__":
    main()
