"""Videos, run figures, the sweep figure and the rerun blueprint, read back."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from walksim.resources import scenarios_dir

SCENARIOS = scenarios_dir()  # the shipped ones: the tests also run against the installed wheel
NO_GL = "no headless OpenGL backend works here"


def _run(*args, env=None):
    return subprocess.run([sys.executable, "-m", "walksim", *args], capture_output=True, text=True,
                          env={**os.environ, **(env or {})})


def test_a_short_run_rendered_to_a_video_reads_back(tmp_path):
    """`walksim run --video` writes an H.264 video with one frame per 1/30 s of simulated time
    (and one second's hold of the last), of the size asked for, whose frames show something."""
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    from walksim.app.video import frame_times

    out = tmp_path / "run.mp4"
    proc = _run("run", str(SCENARIOS / "walk_forward.toml"), "--set", "duration=0.5", "--video", str(out),
                "--video-size", "160x120")
    if proc.returncode == 2 and NO_GL in proc.stderr:
        pytest.skip(proc.stderr.strip())
    assert proc.returncode in (0, 1), proc.stderr
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = reader.__next__()
    assert tuple(meta["size"]) == (160, 120)
    frames = [np.frombuffer(f, dtype=np.uint8).reshape(120, 160, 3) for f in reader]
    assert len(frames) == len(frame_times(0.5, 30.0, 1.0)) == 16 + 30
    first, last = frames[0].astype(float), frames[-1].astype(float)
    assert first.std() > 10  # not a blank frame: the robot, the floor, the text
    # The robot stands in the middle of the frame (bright body geoms over a dark floor).
    middle = first[30:90, 55:105].mean(axis=2)
    assert (middle > 170).mean() > 0.05
    assert np.abs(first - last).mean() > 0.5  # it walked: the picture changed
    assert not list(tmp_path.glob(".*partial*"))


def test_without_a_gl_backend_the_video_is_refused_in_one_line(tmp_path):
    """A GL backend that is not there (OSMesa where libOSMesa is missing): one line naming what
    was tried and what to install, exit status 2, no file."""
    import ctypes.util

    if ctypes.util.find_library("OSMesa") is not None:
        pytest.skip("libOSMesa is installed here")
    pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "run.mp4"
    proc = _run("run", str(SCENARIOS / "walk_forward.toml"), "--set", "duration=0.1", "--video", str(out),
                env={"MUJOCO_GL": "osmesa"})
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "osmesa" in lines[0] and "libosmesa6" in lines[0] and "libegl1" in lines[0], lines
    assert not out.exists() and proc.stdout == ""


def test_the_run_figure_is_written_and_reads_back(tmp_path):
    """`walksim run --plot` writes one PNG of the figure's size with the run drawn on it."""
    import matplotlib.image

    out = tmp_path / "run.png"
    proc = _run("run", str(SCENARIOS / "walk_forward.toml"), "--set", "duration=0.5", "--plot", str(out))
    assert proc.returncode in (0, 1), proc.stderr
    image = matplotlib.image.imread(out)
    assert image.shape[:2] == (935, 1210)  # 8.5 x 11 in at 110 dpi
    assert image[..., :3].std() > 0.05
    assert not list(tmp_path.glob(".*partial*"))


def test_the_figure_recorder_keeps_every_tick():
    """The run figure's series have one value per control tick, the CoM height where the robot
    stands, and the reference feet of the plan."""
    from walksim.app.figures import FigureRecorder
    from walksim.scenario import load_scenario
    from walksim.simulate import simulate

    scenario = load_scenario(SCENARIOS / "walk_forward.toml", ["duration=0.3"])
    figure = FigureRecorder(None)
    result = simulate(scenario, "l1", observers=[figure])
    ticks = int(round(result.sim_time * scenario.sim.control_rate))
    assert len(figure.t) == ticks and all(len(v) == ticks for v in figure.series.values())
    com = np.array(figure.series["com"])
    assert np.all(np.abs(com[:, 2] - com[0, 2]) < 0.02)
    from walksim.planning.footsteps import reference_footsteps

    assert len(figure.reference) == len(reference_footsteps(scenario.gait))


def test_the_sweep_figure_has_a_panel_per_phase_and_the_gains(tmp_path):
    """One panel per phase and one of the gains over fixed; written and read back."""
    import matplotlib.image

    from walksim.app.figures import write_sweep_figure
    from walksim.app.sweep import SweepCell

    cells = [SweepCell(f, d, p, v, 1) for p in (0.25, 0.5) for f, scale in (("fixed", 1.0), ("l1", 1.2))
             for d, v in ((0.0, 2.0 * scale), (90.0, 3.0 * scale), (180.0, 2.5 * scale), (270.0, 1.0 * scale))]
    out = tmp_path / "frontier.png"
    write_sweep_figure(cells, str(out))
    image = matplotlib.image.imread(out)
    assert image.shape[0] > 300 and image.shape[1] > 3 * image.shape[0]  # three panels side by side, legend outside


def test_the_rerun_blueprint_follows_the_robot_and_plots_one_quantity_per_view():
    """The 3D view tracks the torso; each plot has one quantity in one unit (CoM height and torso
    tilt apart); the first solves, which load the kernels, are in no plot."""
    import rerun.blueprint as rrb

    from walksim.app.recording import blueprint

    root = blueprint().root_container
    views = []

    def walk(item):
        if isinstance(item, rrb.Container):
            for child in item.contents:
                walk(child)
        else:
            views.append(item)

    walk(root)
    spatial = [v for v in views if isinstance(v, rrb.Spatial3DView)]
    series = [v for v in views if isinstance(v, rrb.TimeSeriesView)]
    assert len(spatial) == 1 and spatial[0].origin == "world"
    eye = spatial[0].properties["EyeControls3D"]
    assert eye.tracking_entity.as_arrow_array().to_pylist() == ["world/robot/torso"]
    plotted = {}
    for view in series:
        contents = [view.contents] if isinstance(view.contents, str) else list(view.contents)
        assert "[" in view.name and view.name.count("[") == 1, view.name  # one unit, named
        for entity in contents:
            plotted.setdefault(entity, []).append(view.name)
    for entity in ("plots/zmp_margin", "plots/com_height", "plots/torso_tilt", "plots/foot_deviation",
                   "plots/mpc_us", "plots/ik_us"):
        assert len(plotted.get(entity, [])) == 1, entity
    assert plotted["plots/com_height"] != plotted["plots/torso_tilt"]
    assert not any("first" in entity for entity in plotted)
