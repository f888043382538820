"""Sums of a push-recovery frontier against ``fixed``, and the cells where a formulation is worse.

    python scripts/frontier_sums.py docs/recovery_frontier.csv [AFTER.csv] [--resolution 0.1] [--markdown]

Reads the CSV of ``walksim sweep`` (its ``impulse_max`` column: the median over ``--steps`` of
"every tried impulse survived below it" [N s]). Prints, per formulation, the sum over the cells
and its gain over ``fixed``'s sum, and every cell where the formulation survives less than
``fixed`` minus the sweep's resolution (issue 20, target 1). With a second CSV (the same grid
measured on other code), each formulation's cells side by side, before and after; a formulation
missing from the second CSV (``fixed``, when only the variable feet changed) is taken from the first.
"""

from __future__ import annotations

import argparse
import csv
from collections import defaultdict


def read(path: str) -> dict[tuple[str, float, float], float]:
    with open(path, newline="") as f:
        return {(r["formulation"], float(r["direction_deg"]), float(r["phase"])): float(r["impulse_max_Ns"])
                for r in csv.DictReader(f) if r["status"] == "ok"}


def summary(cells: dict, resolution: float) -> list[str]:
    by = defaultdict(dict)
    for (f, d, p), v in cells.items():
        by[f][(d, p)] = v
    fixed = by.get("fixed", {})
    lines = []
    for f, c in by.items():
        total = sum(c.values())
        gain = "" if f == "fixed" or not fixed else f"  {(total / sum(fixed[k] for k in c) - 1) * 100:+.1f} % over fixed"
        worse = [f"{d:g} deg phase {p:g}: {v:.2f} against {fixed[(d, p)]:.2f}" for (d, p), v in sorted(c.items())
                 if f != "fixed" and (d, p) in fixed and v < fixed[(d, p)] - resolution - 1e-9]
        lines.append(f"{f:5s} sum {total:6.2f} over {len(c)} cells{gain}; worse than fixed - {resolution:g}: "
                     + ("none" if not worse else f"{len(worse)} ({'; '.join(worse)})"))
    return lines


def markdown(cells: dict) -> str:
    """Every cell's limits [N s], with the ratio to ``fixed``'s, as a markdown table."""
    forms = list(dict.fromkeys(f for f, _, _ in cells))
    keys = sorted({(d, p) for _, d, p in cells}, key=lambda k: (k[1], k[0]))
    rows = [f"| cell | {' | '.join(forms)} |", "|---" * (len(forms) + 1) + "|"]
    for d, p in keys:
        fixed = cells.get(("fixed", d, p))
        row = [f"{cells[(f, d, p)]:.2f}" + ("" if f == "fixed" or not fixed else f" (x{cells[(f, d, p)] / fixed:.2f})")
               if (f, d, p) in cells else "-" for f in forms]
        rows.append(f"| {d:g} deg, {p:g} | {' | '.join(row)} |")
    return "\n".join(rows)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("before")
    p.add_argument("after", nargs="?")
    p.add_argument("--resolution", type=float, default=0.1)
    p.add_argument("--markdown", action="store_true", help="also the first CSV's cells as a markdown table")
    args = p.parse_args()
    before = read(args.before)
    print(f"{args.before}:")
    print("\n".join("  " + line for line in summary(before, args.resolution)))
    if args.markdown:
        print(markdown(before))
    if not args.after:
        return
    after = read(args.after)
    present = {f for f, _, _ in after}
    after.update({k: v for k, v in before.items() if k[0] not in present})
    print(f"{args.after}" + ("" if present >= {f for f, _, _ in before} else
                             f" (with {', '.join(sorted({f for f, _, _ in before} - present))} of {args.before})") + ":")
    print("\n".join("  " + line for line in summary(after, args.resolution)))
    print("cell: before -> after [N s]")
    for k in sorted(before, key=lambda k: (k[0], k[2], k[1])):
        if k in after and k[0] in present and abs(after[k] - before[k]) > 1e-9:
            print(f"  {k[0]:5s} {k[1]:5g} deg phase {k[2]:g}: {before[k]:.2f} -> {after[k]:.2f} ({after[k] - before[k]:+.2f})")


if __name__ == "__main__":
    main()
