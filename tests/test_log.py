"""The rerun recording, read back without a viewer."""

import json
import subprocess
import sys

import numpy as np
import pyarrow as pa
from rerun.chunk import RrdReader

from walksim.resources import scenarios_dir

SCENARIOS = scenarios_dir()  # the shipped ones: the tests also run against the installed wheel


def _chunks(path):
    by_entity = {}
    for chunk in RrdReader(str(path)).stream().to_chunks():
        by_entity.setdefault(str(chunk.entity_path), []).append(chunk.to_record_batch())
    return by_entity


def _column(batches, name):
    return [v for b in batches if name in b.schema.names for v in b.column(name).to_pylist()]


def test_recording_has_the_tree_and_agrees_with_the_result(tmp_path):
    """`walksim run --rerun` writes a recording whose entity tree is there and whose values agree
    with the JSON result: the last time on the timeline is the simulated time, and the actual
    footsteps are where the result says the feet landed."""
    rrd, out = tmp_path / "run.rrd", tmp_path / "run.json"
    proc = subprocess.run([sys.executable, "-m", "walksim", "run", str(SCENARIOS / "push_lateral.toml"),
                           "--formulation", "fixed", "--set", "pushes.0.force=[0.0, 45.0, 0.0]",
                           "--rerun", str(rrd), "--json", str(out)], capture_output=True, text=True)
    assert proc.returncode in (0, 1), proc.stderr  # 1: the outcome differs from the scenario's expectation
    result = json.loads(out.read_text())
    chunks = _chunks(rrd)
    for entity in ("/world/robot/torso", "/world/robot/l_foot", "/world/com/measured", "/world/com/planned",
                   "/world/zmp/measured", "/world/zmp/planned", "/world/capture_point", "/world/footsteps/reference",
                   "/world/footsteps/planned", "/world/footsteps/actual", "/world/support_polygon", "/world/mpc/zmp_boxes",
                   "/world/push", "/plots/zmp_margin", "/plots/foot_deviation", "/plots/com_height", "/plots/torso_tilt",
                   "/plots/mpc_us", "/plots/ik_us", "/meta/scenario", "/meta/result"):
        assert entity in chunks, entity
    times = [b.column("sim_time").cast(pa.int64()).to_numpy() for b in chunks["/plots/com_height"]]
    last = np.concatenate(times).max() * 1e-9  # durations are stored in nanoseconds
    assert abs(last - result["sim_time"]) < 1e-6
    assert result["fell"]  # 4.5 N s, beyond every formulation's limit (2.9-3.6 N s, docs/push_recovery.md), makes `fixed` fall: the recording stops at the fall
    # The last logged actual footsteps are those of the result.
    centres = _column(chunks["/world/footsteps/actual"], "Boxes3D:centers")[-1]
    assert len(centres) == len(result["footsteps"])
    text = _column(chunks["/meta/result"], "TextDocument:text")[-1]
    logged_meta = json.loads(text[0] if isinstance(text, list) else text)
    assert logged_meta["fall_time"] == result["fall_time"]
    assert logged_meta["footsteps"] == result["footsteps"]


def _rows(path):
    """entity -> sorted rows (sim_time, component values) of a recording, static rows at time -1;
    log_time and row ids (wall-clock, per run) left out."""
    rows = {}
    for chunk in RrdReader(str(path)).stream().to_chunks():
        batch = chunk.to_record_batch()
        names = [n for n in batch.schema.names if n not in ("rerun.controls.RowId", "log_time", "sim_time")]
        times = batch.column("sim_time").cast(pa.int64()).to_pylist() if "sim_time" in batch.schema.names else [-1] * batch.num_rows
        values = [batch.column(n).to_pylist() for n in names]
        for i, t in enumerate(times):
            rows.setdefault(str(chunk.entity_path), []).append((t, repr([(n, v[i]) for n, v in zip(names, values)])))
    return {entity: sorted(r) for entity, r in rows.items()}


def test_recording_is_the_same_when_its_buffers_grow(tmp_path, monkeypatch):
    """The recorder preallocates its per-tick buffers for the scenario's duration; a run with
    more ticks than that grows them, and records the same (but the wall-clock solve times)."""
    from walksim import load_scenario, simulate
    from walksim.app.recording import Recorder

    scenario = load_scenario(SCENARIOS / "walk_forward.toml", ["duration=1.0"])
    simulate(scenario, "fixed", observers=[Recorder(str(tmp_path / "a.rrd"))])
    start = Recorder.start

    def start_small(self, *args):
        start(self, *args)
        self._allocate(1, len(self.bodies))

    monkeypatch.setattr(Recorder, "start", start_small)
    simulate(scenario, "fixed", observers=[Recorder(str(tmp_path / "b.rrd"))])
    a, b = _rows(tmp_path / "a.rrd"), _rows(tmp_path / "b.rrd")
    timings = {"/plots/mpc_us", "/plots/ik_us", "/plots/mpc_first_us", "/plots/ik_first_us", "/meta/result", "/__properties"}
    assert set(a) == set(b)
    for entity in set(a) - timings:
        assert a[entity] == b[entity], entity
    assert len(a["/plots/com_height"]) == 100  # 1 s of 10 ms ticks
