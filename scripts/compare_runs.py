"""Record every shipped scenario with every formulation, and compare two such records.

    python scripts/compare_runs.py record OUT.json [--jobs N] [--set KEY=VALUE ...]
    python scripts/compare_runs.py compare BEFORE.json AFTER.json [--tol 1e-9]

A refactor or a speed-up must not change behaviour: record on the code before the change, record
again after it, and compare. A record holds, per (scenario, formulation), the outcome, fall time
and reason, simulated time, the minimum ZMP margin and every footstep (reference, planned,
actual, touch-down time). ``compare`` prints one line per run that differs and a summary, and
exits 1 when an outcome or fall time differs, or a footstep or the ZMP margin moves by more than
``--tol`` metres, or a touch-down time (or, where both records have it, a contact time) by more than ``--tol`` seconds (an early touch-down's time
is a sum of control periods, whose last bit depends on how it is summed).

``--set KEY=VALUE`` (repeatable, as ``walksim run``'s) overrides every scenario's option (a
key that a scenario rejects stops the record before any run, status 2), to check a change
beyond the defaults. The record holds the sets (``{"sets": [...], "runs": [...]}``; a record
from before the option is the bare list of runs, with no sets), and ``compare`` refuses two
records made with different sets, in order (one line, status 2).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _run(job: tuple[str, str, list[str]]) -> dict:
    import walksim

    path, formulation, sets = job
    scenario = walksim.load_scenario(path, sets)
    result = walksim.simulate(scenario, formulation)
    d = result.to_dict()
    return {
        "scenario": Path(path).stem, "formulation": formulation, "fell": d["fell"], "fall_time": d["fall_time"],
        "fall_reason": d["fall_reason"], "sim_time": d["sim_time"], "zmp_margin_min": d["zmp_margin_min"],
        "footsteps": [{k: s[k] for k in ("index", "side", "reference", "planned", "actual", "touchdown_time",
                                         "contact_time") if k in s}
                      for s in d["footsteps"]],
    }


def record(out: str, jobs: int | None, sets: list[str]) -> int:
    from walksim import WalksimError, load_scenario

    files = sorted((ROOT / "scenarios").glob("*.toml"))
    try:
        for f in files:  # (a set that a scenario rejects, before any run)
            load_scenario(f, sets)
    except WalksimError as exc:
        print(f"compare_runs: error: {exc}", file=sys.stderr)
        return 2
    work = [(str(f), form, sets) for f in files for form in ("fixed", "l2", "l1", "linf")]
    with ProcessPoolExecutor(max_workers=jobs or os.cpu_count() or 1) as pool:
        runs = list(pool.map(_run, work))
    Path(out).write_text(json.dumps({"sets": sets, "runs": runs}, indent=1))
    with_sets = f" with --set {' '.join(sets)}" if sets else ""
    print(f"recorded {len(runs)} runs of {len(files)} scenarios{with_sets} to {out}")
    return 0


def _load(path: str) -> tuple[list[str], list[dict]]:
    """A record's sets and runs (a record from before ``--set``: a list of runs, no sets)."""
    doc = json.loads(Path(path).read_text())
    return ([], doc) if isinstance(doc, list) else (doc["sets"], doc["runs"])


def _differences(a: dict, b: dict, tol: float) -> tuple[list[str], float]:
    """What differs between two runs, and the largest footstep difference [m]."""
    diffs = []
    for key in ("fell", "fall_time", "fall_reason", "sim_time"):
        if a[key] != b[key]:
            diffs.append(f"{key} {a[key]!r} -> {b[key]!r}")
    ma, mb = a["zmp_margin_min"], b["zmp_margin_min"]
    if (ma is None) != (mb is None) or (ma is not None and abs(ma - mb) > tol):
        diffs.append(f"zmp_margin_min {ma} -> {mb}")
    worst = 0.0
    if [s["index"] for s in a["footsteps"]] != [s["index"] for s in b["footsteps"]]:
        diffs.append("different landed steps")
        return diffs, np.inf
    for s, t in zip(a["footsteps"], b["footsteps"]):
        if abs(s["touchdown_time"] - t["touchdown_time"]) > tol:
            diffs.append(f"step {s['index']} touch-down {s['touchdown_time']} -> {t['touchdown_time']}")
        if "contact_time" in s and "contact_time" in t:  # (records from before 2026-12-23 have none)
            cs, ct = s["contact_time"], t["contact_time"]
            if (cs is None) != (ct is None) or (cs is not None and abs(cs - ct) > tol):
                diffs.append(f"step {s['index']} contact {cs} -> {ct}")
        for key in ("reference", "planned", "actual"):
            worst = max(worst, float(np.max(np.abs(np.subtract(s[key], t[key])))))
    if worst > tol:
        diffs.append(f"footsteps differ by up to {worst:.3g} m")
    return diffs, worst


def compare(before: str, after: str, tol: float) -> int:
    (sets_a, runs_a), (sets_b, runs_b) = _load(before), _load(after)
    if sets_a != sets_b:
        print(f"compare_runs: error: records made with different --set: {before} {sets_a or 'none'}, "
              f"{after} {sets_b or 'none'}", file=sys.stderr)
        return 2
    a = {(r["scenario"], r["formulation"]): r for r in runs_a}
    b = {(r["scenario"], r["formulation"]): r for r in runs_b}
    bad, worst = 0, 0.0
    for key in sorted(a.keys() | b.keys()):
        if key not in a or key not in b:
            print(f"{key[0]:<22}{key[1]:<6} only in {'after' if key not in a else 'before'}")
            bad += 1
            continue
        diffs, w = _differences(a[key], b[key], tol)
        worst = max(worst, w)
        if diffs:
            bad += 1
            print(f"{key[0]:<22}{key[1]:<6} " + "; ".join(diffs))
    same_outcome = sum(key in b and a[key]["fell"] == b[key]["fell"] for key in a)
    print(f"{len(a)} runs before, {len(b)} after: {same_outcome} with the same outcome, {bad} differing; "
          f"largest footstep difference {worst:.3g} m (tolerance {tol:g} m)")
    return 1 if bad else 0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("record")
    r.add_argument("out")
    r.add_argument("--jobs", type=int)
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="scenario override of every run (repeatable), kept in the record")
    c = sub.add_parser("compare")
    c.add_argument("before")
    c.add_argument("after")
    c.add_argument("--tol", type=float, default=1e-9)
    args = p.parse_args()
    if args.command == "record":
        return record(args.out, args.jobs, args.set)
    return compare(args.before, args.after, args.tol)


if __name__ == "__main__":
    sys.exit(main())
