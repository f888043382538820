"""Issue 19's targets over a ``walksim envelope`` CSV: what walked, on time and on target.

    python scripts/envelope_summary.py docs/gait_envelope.csv [OTHER.csv ...]

Per CSV: the cells that walked, the range of their median touch-down errors, how many have every
touch-down within 15 ms of its schedule (the control period is 10 ms), every landing within 3 mm
of the plan, both, how many l1 / linf cells move a step by more than 1 mm, the cells that fell, and
the walked cells in which the robot was airborne (neither sole on the floor; CSVs from before
2026-12-24 have no such column).
"""

from __future__ import annotations

import argparse
import csv

TOUCHDOWN_MAX = 0.015  # [s]
LANDING_MAX = 0.003  # [m]
MOVED_MAX = 0.001  # [m]


def _f(x: str) -> float:
    return float(x) if x else float("nan")


def summary(path: str) -> str:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    walked = [r for r in rows if r["outcome"] == "no_fall"]
    on_time = [r for r in walked if abs(_f(r["touchdown_error_max"])) <= TOUCHDOWN_MAX + 1e-9]
    on_target = [r for r in walked if _f(r["landing_error_max"]) <= LANDING_MAX]
    both = [r for r in on_time if r in on_target]
    adaptive = [r for r in walked if r["formulation"] in ("l1", "linf")]
    moved = [r for r in adaptive if _f(r["step_moved_max"]) > MOVED_MAX]
    medians = [_f(r["touchdown_error_median"]) * 1e3 for r in walked]
    def label(r):
        return (f"{r['formulation']} {float(r['step_length']):g} m, {float(r['step_lateral']):g} m sideways, "
                f"{float(r['yaw_per_step']):g} rad, {float(r['single_support']):g} s")

    fell = [label(r) for r in rows if r["outcome"] != "no_fall"]
    airborne = [f"{label(r)} ({float(r['airborne_time']):.2f} s)" for r in walked if _f(r.get("airborne_time", "")) > 0.0]
    return (f"{path}: walked {len(walked)} of {len(rows)}; median touch-down {min(medians):.0f} to {max(medians):.0f} ms; "
            f"every touch-down within 15 ms: {len(on_time)}, every landing within 3 mm: {len(on_target)}, both: "
            f"{len(both)}; l1/linf moving a step > 1 mm: {len(moved)} of {len(adaptive)}; not walked: "
            + ("none" if not fell else "; ".join(fell))
            + ("" if "airborne_time" not in rows[0] else "; airborne: " + ("none" if not airborne else "; ".join(airborne))))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("csv", nargs="+")
    for path in p.parse_args().csv:
        print(summary(path))


if __name__ == "__main__":
    main()
