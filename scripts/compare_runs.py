"""Record every shipped scenario with every formulation, and compare two such records.

    python scripts/compare_runs.py record OUT.json [--jobs N]
    python scripts/compare_runs.py compare BEFORE.json AFTER.json [--tol 1e-9]

A refactor or a speed-up must not change behaviour: record on the code before the change, record
again after it, and compare. A record holds, per (scenario, formulation), the outcome, fall time
and reason, simulated time, the minimum ZMP margin and every footstep (reference, planned,
actual, touch-down time). ``compare`` prints one line per run that differs and a summary, and
exits 1 when an outcome or fall time differs, or a footstep or the ZMP margin moves by more than
``--tol`` metres, or a touch-down time (or, where both records have it, a contact time) by more than ``--tol`` seconds (an early touch-down's time
is a sum of control periods, whose last bit depends on how it is summed).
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


def _run(job: tuple[str, str]) -> dict:
    import walksim

    path, formulation = job
    scenario = walksim.load_scenario(path)
    result = walksim.simulate(scenario, formulation)
    d = result.to_dict()
    return {
        "scenario": Path(path).stem, "formulation": formulation, "fell": d["fell"], "fall_time": d["fall_time"],
        "fall_reason": d["fall_reason"], "sim_time": d["sim_time"], "zmp_margin_min": d["zmp_margin_min"],
        "footsteps": [{k: s[k] for k in ("index", "side", "reference", "planned", "actual", "touchdown_time",
                                         "contact_time") if k in s}
                      for s in d["footsteps"]],
    }


def record(out: str, jobs: int | None) -> None:
    files = sorted((ROOT / "scenarios").glob("*.toml"))
    work = [(str(f), form) for f in files for form in ("fixed", "l2", "l1", "linf")]
    with ProcessPoolExecutor(max_workers=jobs or os.cpu_count() or 1) as pool:
        runs = list(pool.map(_run, work))
    Path(out).write_text(json.dumps(runs, indent=1))
    print(f"recorded {len(runs)} runs of {len(files)} scenarios to {out}")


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
    a = {(r["scenario"], r["formulation"]): r for r in json.loads(Path(before).read_text())}
    b = {(r["scenario"], r["formulation"]): r for r in json.loads(Path(after).read_text())}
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
    c = sub.add_parser("compare")
    c.add_argument("before")
    c.add_argument("after")
    c.add_argument("--tol", type=float, default=1e-9)
    args = p.parse_args()
    if args.command == "record":
        record(args.out, args.jobs)
        return 0
    return compare(args.before, args.after, args.tol)


if __name__ == "__main__":
    sys.exit(main())
