"""Compare two rerun recordings (.rrd) entity by entity, as loaded, whatever their chunking.

    python scripts/compare_recordings.py A.rrd B.rrd

A change to how the recording is written (``walksim.app.recording``) must not change what it
holds: record the same run before and after, and compare. Each entity is read as rows: its
static components (the last write of each wins, as in the viewer), and its temporal rows in
``sim_time`` order (within one time, in the order they were written), each with its components'
values, and what the viewer reads each component column as (its archetype, component type and
arrow type). Floats are compared exactly (NaN equal to NaN).

Some values are wall-clock measurements and differ between any two runs, so they are compared
in shape only (times, row count, which values are NaN): the solve times ``plots/{mpc,ik}_us``
and ``plots/{mpc,ik}_first_us``, the ``log_time`` timeline (whether an entity has it is
compared), the recording's start time, and the result document's timing fields. Prints one line
per entity that differs and a summary; exits 1 if any differs.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import pyarrow as pa
from rerun.chunk import RrdReader

TIMELINE = "sim_time"
WALL_CLOCK_ENTITIES = {"/plots/mpc_us", "/plots/ik_us", "/plots/mpc_first_us", "/plots/ik_first_us"}
WALL_CLOCK_RESULT = {"wall_time", "realtime_factor", "timing"}  # keys of meta/result's JSON
WALL_CLOCK_STATS = {"solve_us_median", "solve_us_p99", "first_us", "bound_us_median", "bound_us_p99"}
SKIP_COLUMNS = {"rerun.controls.RowId", "log_time", TIMELINE}


def _canonical(value, shape_only=False):
    """Nested lists of floats with NaN made comparable (and, in shape only, every finite float 0)."""
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        return 0.0 if shape_only else value
    if isinstance(value, (list, tuple)):
        return [_canonical(v, shape_only) for v in value]
    if isinstance(value, dict):
        return {k: _canonical(v, shape_only) for k, v in value.items()}
    return value


def _result_text(text):
    """meta/result's JSON without its wall-clock fields."""
    doc = json.loads(text[0] if isinstance(text, list) else text)
    doc = {k: v for k, v in doc.items() if k not in WALL_CLOCK_RESULT}
    for key in ("mpc", "ik", "xi_bound"):
        if isinstance(doc.get(key), dict):
            doc[key] = {k: v for k, v in doc[key].items() if k not in WALL_CLOCK_STATS}
    return doc


def load(path: str) -> dict[str, dict]:
    """entity -> {"static": {component: value}, "rows": [(sim_time ns, {component: value})],
    "timelines": set of (timeline name, arrow type), "descriptors": {component: (archetype, component type, arrow type)}}."""
    raw: dict[str, dict] = {}
    for chunk in RrdReader(str(path)).stream().to_chunks():
        entity = str(chunk.entity_path)
        batch = chunk.to_record_batch()
        names = batch.schema.names
        entry = raw.setdefault(entity, {"static": [], "rows": [], "timelines": set(), "descriptors": {}})
        for field in batch.schema:  # what the viewer reads a column as
            meta = field.metadata or {}
            if meta.get(b"rerun:kind") == b"data":
                entry["descriptors"][field.name] = (meta.get(b"rerun:archetype"), meta.get(b"rerun:component_type"), str(field.type))
        row_ids = [str(r) for r in batch.column("rerun.controls.RowId").to_pylist()]
        times = batch.column(TIMELINE).cast(pa.int64()).to_pylist() if TIMELINE in names else None
        entry["timelines"] |= {(n, str(batch.schema.field(n).type)) for n in names if n in ("log_time", TIMELINE)}
        components = {n: batch.column(n).to_pylist() for n in names if n not in SKIP_COLUMNS}
        for i, row_id in enumerate(row_ids):
            values = {n: v[i] for n, v in components.items() if v[i] is not None}
            if times is None:
                entry["static"].append((row_id, values))
            else:
                entry["rows"].append((times[i], row_id, values))
    out = {}
    for entity, entry in raw.items():
        shape_only = entity in WALL_CLOCK_ENTITIES
        static: dict = {}
        for _, values in sorted(entry["static"], key=lambda r: r[0]):  # RowIds grow in write order
            static.update(values)
        if entity == "/__properties":
            static.pop("RecordingInfo:start_time", None)
        if entity == "/meta/result" and "TextDocument:text" in static:
            static["TextDocument:text"] = _result_text(static["TextDocument:text"])
        rows = [(t, values) for t, _, values in sorted(entry["rows"], key=lambda r: (r[0], r[1]))]
        out[entity] = {"static": _canonical(static), "rows": _canonical(rows, shape_only), "timelines": entry["timelines"],
                       "descriptors": entry["descriptors"]}
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("a")
    parser.add_argument("b")
    args = parser.parse_args()
    a, b = load(args.a), load(args.b)
    differing = 0
    for entity in sorted(set(a) | set(b)):
        if entity not in a or entity not in b:
            print(f"{entity}: only in {'A' if entity in a else 'B'}")
            differing += 1
            continue
        ea, eb = a[entity], b[entity]
        notes = []
        if ea["timelines"] != eb["timelines"]:
            notes.append(f"timelines {sorted(ea['timelines'])} vs {sorted(eb['timelines'])}")
        if ea["descriptors"] != eb["descriptors"]:
            changed = sorted(c for c in set(ea["descriptors"]) | set(eb["descriptors"])
                             if ea["descriptors"].get(c) != eb["descriptors"].get(c))
            notes.append(f"component descriptors differ ({', '.join(changed)})")
        if ea["static"] != eb["static"]:
            notes.append(f"static components differ ({sorted(ea['static'])} vs {sorted(eb['static'])})")
        if len(ea["rows"]) != len(eb["rows"]):
            notes.append(f"{len(ea['rows'])} vs {len(eb['rows'])} rows")
        elif ea["rows"] != eb["rows"]:
            first = next(i for i, (ra, rb) in enumerate(zip(ea["rows"], eb["rows"])) if ra != rb)
            notes.append(f"rows differ from row {first} (sim_time {ea['rows'][first][0] * 1e-9:.3f} s)")
        if notes:
            differing += 1
            print(f"{entity}: {'; '.join(notes)}")
    rows = sum(len(e["rows"]) for e in a.values())
    shape = sorted(set(a) & WALL_CLOCK_ENTITIES)
    print(f"{len(set(a) | set(b))} entities, {rows} temporal rows in A; {differing} differing "
          f"(wall-clock values compared in shape only: {', '.join(shape) or 'none'}; and meta/result's timing fields)")
    return 1 if differing else 0


if __name__ == "__main__":
    sys.exit(main())
