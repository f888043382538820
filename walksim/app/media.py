"""Videos and figures kept by ``walksim check`` and ``walksim sweep`` for the runs that matter.

Every run of those gets cheap observers (a ``VideoRecorder`` keeps joint positions, a
``FigureRecorder`` a few series); only the runs that are kept are rendered and drawn.
"""

from __future__ import annotations

import os
import subprocess
import sys

from ..errors import ScenarioError, WalksimError


def check_dirs(video_dir: str | None, plot_dir: str | None) -> None:
    """Raise ScenarioError (one line) unless the directories exist and, for videos, the encoder
    is installed and a GL backend works (tried in a separate process)."""
    for option, directory in (("--video-dir", video_dir), ("--plot-dir", plot_dir)):
        if directory is not None and not os.path.isdir(directory):
            raise ScenarioError(f"{option} {directory}: no such directory")
    if video_dir is None:
        return
    from .video import ENCODER_HINT

    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        raise ScenarioError(f"--video-dir: writing videos needs imageio-ffmpeg: {ENCODER_HINT}") from None
    probe = subprocess.run([sys.executable, "-c", "from walksim.app.video import open_gl_context as o; o(64, 64)"],
                           capture_output=True, text=True)
    if probe.returncode != 0:
        lines = [line for line in probe.stderr.strip().splitlines() if line.strip()]
        last = lines[-1] if lines else f"exit status {probe.returncode}"
        raise ScenarioError(last.removeprefix("walksim.errors.WalksimError: ").replace("--video:", "--video-dir:"))


def observers(video_dir: str | None, plot_dir: str | None) -> list:
    """The observers that keep what a video and a figure of a run need."""
    kept = []
    if video_dir is not None:
        from .video import VideoRecorder

        kept.append(VideoRecorder(None))
    if plot_dir is not None:
        from .figures import FigureRecorder

        kept.append(FigureRecorder(None))
    return kept


def write(kept: list, video_dir: str | None, plot_dir: str | None, stem: str) -> list[str]:
    """Write the video (VIDEO_DIR/STEM.mp4) and the figure (PLOT_DIR/STEM.png) of a finished run
    whose observers are ``kept``; returns one line per one that could not be written."""
    from .figures import FigureRecorder
    from .video import VideoRecorder, write_video

    problems = []
    for observer in kept:
        try:
            if isinstance(observer, VideoRecorder) and observer.model is not None:
                write_video(os.path.join(video_dir, f"{stem}.mp4"), [observer], observer.size, observer.fps, observer.speed)
            elif isinstance(observer, FigureRecorder):
                observer.write(os.path.join(plot_dir, f"{stem}.png"))
        except WalksimError as exc:
            problems.append(str(exc))
    return problems
