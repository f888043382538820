"""scripts/compare_recordings.py: what it reads as equal and what it flags."""


import numpy as np
import pytest
import rerun as rr

from conftest import load_script



@pytest.fixture
def compare_recordings():
    return load_script("compare_recordings")


def _write(path, positions, component=None):
    """A recording of points at ``positions`` (n, 3) over sim_time 0.01 n s, in one send; with
    ``component`` (a descriptor), the same values sent as that component instead."""
    rec = rr.RecordingStream("walksim-test")
    rec.save(str(path))
    rec.log("meta/note", rr.TextDocument("test"), static=True)
    columns = rr.Points3D.columns(positions=positions)
    if component is not None:
        columns = [rr.ComponentColumn(component, rr.components.Position3DBatch(positions))]
    rec.send_columns("world/p", indexes=[rr.TimeColumn("sim_time", duration=0.01 * np.arange(len(positions)))],
                     columns=columns)
    rec.flush()
    rec.disconnect()


def test_equal_recordings_compare_equal_and_a_value_or_a_descriptor_is_flagged(compare_recordings, tmp_path, capsys, monkeypatch):
    positions = np.arange(12.0).reshape(4, 3)
    _write(tmp_path / "a.rrd", positions)
    _write(tmp_path / "b.rrd", positions)
    moved = positions.copy()
    moved[2, 1] += 1e-3
    _write(tmp_path / "c.rrd", moved)
    other = rr.ComponentDescriptor("Points3D:positions", archetype="rerun.archetypes.Boxes3D",
                                   component_type="rerun.components.Position3D")
    _write(tmp_path / "d.rrd", positions, component=other)

    def compare(x, y):
        monkeypatch.setattr("sys.argv", ["compare_recordings.py", str(tmp_path / x), str(tmp_path / y)])
        status = compare_recordings.main()
        return status, capsys.readouterr().out

    assert compare("a.rrd", "b.rrd")[0] == 0
    status, out = compare("a.rrd", "c.rrd")
    assert status == 1 and "/world/p: rows differ from row 2" in out
    status, out = compare("a.rrd", "d.rrd")
    assert status == 1 and "/world/p: component descriptors differ (Points3D:positions)" in out
