"""The recorder's own time, an older recorder against the present one, in one process.

    git show REV:walksim/app/recording.py > /tmp/recording_REV.py
    python scripts/bench_recorder.py /tmp/recording_REV.py [--seconds 10] [--rounds 15]

Loads the older ``walksim/app/recording.py`` beside the present one (as
``walksim.app.recording_old``, so its relative imports are the present package's: an older
recorder that imports what the package no longer has cannot be loaded), runs walk_forward with
l1 ``--rounds`` times with each recorder, alternated, and a plain run each round, and prints the
medians of each recorder's calls (construction, start, ticks, finish) and their sum as a share of
the plain run. Both recorders are timed the same way, so their difference is the change's; what
a recorder costs the loop indirectly (the caches it takes from the controller) is not in it:
``scripts/bench_loop.py --log-seconds`` gives the whole cost.
"""

from __future__ import annotations

import argparse
import collections
import importlib.util
import tempfile
import time
from pathlib import Path
from statistics import median

from walksim import simulate
from walksim.app import recording as present
from walksim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
CALLS = ("__init__", "start", "tick", "finish")


def timed(cls, spent: dict) -> None:
    """Wrap ``cls``' calls so that their wall time adds up in ``spent[call]`` [s]."""
    for name in CALLS:
        call = getattr(cls, name)

        def wrapper(*args, _call=call, _name=name, **kwargs):
            start = time.perf_counter()
            try:
                return _call(*args, **kwargs)
            finally:
                spent[_name] += time.perf_counter() - start

        setattr(cls, name, wrapper)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("old", help="an older walksim/app/recording.py")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--rounds", type=int, default=15)
    args = parser.parse_args()
    spec = importlib.util.spec_from_file_location("walksim.app.recording_old", args.old)
    old = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(old)
    spent = collections.defaultdict(float)
    recorders = {"old": old.Recorder, "present": present.Recorder}
    for cls in recorders.values():
        timed(cls, spent)
    scenario = load_scenario(ROOT / "scenarios" / "walk_forward.toml", [f"duration={args.seconds}"], pushes=False)
    simulate(scenario, "l1", push=False)  # loads the kernels
    per = collections.defaultdict(list)
    plain = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.rounds):
            order = list(recorders) if i % 2 else list(reversed(recorders))
            for tag in order:
                spent.clear()
                simulate(scenario, "l1", observers=[recorders[tag](f"{tmp}/{tag}{i}.rrd")], push=False)
                for name in CALLS:
                    per[tag, name].append(spent[name])
                per[tag, "sum"].append(sum(spent[name] for name in CALLS))
            start = time.perf_counter()
            simulate(scenario, "l1", push=False)
            plain.append(time.perf_counter() - start)
    p = median(plain)
    print(f"walk_forward l1, {args.seconds:g} s, {args.rounds} rounds; plain run {p * 1e3:.0f} ms (median); recorder calls [ms]:")
    for tag in recorders:
        parts = "  ".join(f"{name.strip('_')} {median(per[tag, name]) * 1e3:.2f}" for name in CALLS)
        print(f"  {tag:<8} {parts}  sum {median(per[tag, 'sum']) * 1e3:.2f} = {median(per[tag, 'sum']) / p * 100:.1f} % of the plain run")


if __name__ == "__main__":
    main()
