"""Videos of a run, headless: MuJoCo's offscreen renderer (EGL or OSMesa) and ffmpeg.

``VideoRecorder`` is an observer: each tick it keeps the robot's joint positions and what is
drawn over it (the push, the planned and landed footsteps); ``write_video`` then renders frames
at the video's times (the state interpolated between ticks, so slow motion is smooth), one
panel per run side by side (``walksim compare``), and encodes them with the ffmpeg that
imageio-ffmpeg ships (the ``video`` extra). The file is written under a temporary name and
renamed once complete, so a failure leaves nothing half-written.

Drawn: the robot; a camera that follows the robot's CoM (smoothed, so that a fall is seen
rather than followed into the floor); on the floor, as outlines (consecutive steps overlap),
the steps of the MPC's horizon still to land as planned (red) and as in the reference (grey),
and the landed ones where they touched down (green); the push as an orange arrow ending
at the pushed body while it acts (1 cm per N); the label and outcome top left, the time bottom
left, the push bottom right.
"""

from __future__ import annotations

import ctypes.util
import importlib
import os
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from ..errors import WalksimError
from ..simulate import Observer, TickRecord

BACKENDS = ("egl", "osmesa")
GL_LIBRARIES = {"egl": "EGL", "osmesa": "OSMesa"}
GL_HINT = ("install Debian's libegl1 libegl-mesa0 libgl1-mesa-dri (EGL) or libosmesa6 (OSMesa), "
           "or set MUJOCO_GL to a backend that works here")
ENCODER_HINT = "pip install 'walksim[video]' (imageio-ffmpeg, which ships its own ffmpeg)"
FORMATS = (".mp4", ".gif", ".webp")
PUSH_ARROW_M_PER_N = 0.01  # arrow length per newton of push force [m/N]
CAMERA_LAG_S = 0.4  # time constant of the camera's low-pass filter on the CoM [s]
HOLD_S = 1.0  # the last frame is held this long [s of video], with the outcome
COLOURS = {"reference": (0.85, 0.85, 0.85, 1.0), "planned": (0.95, 0.2, 0.2, 1.0), "actual": (0.2, 0.85, 0.3, 1.0),
           "push": (1.0, 0.55, 0.0, 1.0)}
FOOT_LINE_WIDTH = {"reference": 1.5, "planned": 3.0, "actual": 3.0}  # [px]
FOOT_LINE_HEIGHT = {"reference": 0.001, "actual": 0.002, "planned": 0.003}  # [m] above the floor: drawn in this order


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def open_gl_context(width: int, height: int):
    """An offscreen OpenGL context, current, and its backend's name: MUJOCO_GL if set to egl or
    osmesa, else the first of EGL, OSMesa that works. Raises WalksimError naming what was tried."""
    requested = os.environ.get("MUJOCO_GL", "").strip().lower()
    names = [requested] if requested in BACKENDS else list(BACKENDS)
    tried = []
    for name in names:
        library = GL_LIBRARIES[name]
        if ctypes.util.find_library(library) is None:
            tried.append(f"{name} (no lib{library} found)")
            continue
        platform = os.environ.get("PYOPENGL_PLATFORM")
        if platform and platform.lower() != name:
            # PyOpenGL binds one platform per process, at its first import.
            tried.append(f"{name} (not tried: this process's OpenGL is set up for {platform}; set MUJOCO_GL={name})")
            continue
        try:
            context = importlib.import_module(f"mujoco.{name}").GLContext(width, height)
            context.make_current()
            return context, name
        except Exception as exc:  # a library that loads but gives no context: say why, try the next
            tried.append(f"{name} ({_first_line(exc)})")
    raise WalksimError(f"--video: no headless OpenGL backend works here: tried {', '.join(tried)}; {GL_HINT}")


def check_encoder(path: str) -> None:
    """Raise WalksimError (one line) unless ``path`` can be encoded: a known extension, an
    existing directory, and imageio-ffmpeg installed."""
    p = Path(path)
    if p.suffix.lower() not in FORMATS:
        raise WalksimError(f"{path}: unknown video format {p.suffix or '(none)'} (valid: {', '.join(FORMATS)})")
    from ..outputs import check_output

    check_output(path, "--video")  # a new or regular file in a writable directory
    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        raise WalksimError(f"{path}: writing a video needs imageio-ffmpeg: {ENCODER_HINT}") from None


def parse_size(text: str) -> tuple[int, int]:
    """'640x480' -> (640, 480); raise WalksimError unless both are even and in [64, 4096]."""
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise WalksimError(f"--video-size: {text!r} is not WIDTHxHEIGHT (valid: e.g. 640x480)") from None
    if not (64 <= width <= 4096 and 64 <= height <= 4096 and width % 2 == 0 and height % 2 == 0):
        raise WalksimError(f"--video-size: {text} (valid: even widths and heights in [64, 4096])")
    return width, height


@dataclass
class Overlay:
    """What is drawn over the robot during one tick: footstep rectangles per kind as (centre
    (k, 2) [m], yaw (k,) [rad]) in the world, and the push arrows as (start (3,), end (3,)) [m]
    with their force [N]."""

    feet: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    pushes: list[tuple[np.ndarray, np.ndarray, float]] = field(default_factory=list)


class VideoRecorder(Observer):
    """Keeps what a video of the run needs (MuJoCo plant); writes it at the end if ``path``.

    Args:
        path: the video to write at ``finish`` (.mp4, .gif or .webp), or None (``write_video``
            is called by the owner, e.g. to put several runs side by side).
        size: (width, height) [px] of the video.
        fps: frames per second of the video.
        speed: simulated seconds per second of video (0.25: four times slower than real time).
        label: the panel's title (default: scenario and formulation).
        canvas: the ``Canvas`` to render on (default: one opened at ``finish``; open it before
            the run to fail before it when no GL backend works).
    """

    def __init__(self, path: str | None = None, size: tuple[int, int] = (640, 480), fps: float = 30.0,
                 speed: float = 1.0, label: str | None = None, canvas: "Canvas | None" = None):
        self.path, self.size, self.fps, self.speed, self.label = path, size, fps, speed, label
        self.canvas = canvas
        self.times: list[float] = []
        self.qpos: list[np.ndarray] = []
        self.com: list[np.ndarray] = []
        self.overlays: list[Overlay] = []
        self.result = None
        self.model = None

    def start(self, scenario, plant, controller) -> None:
        """The initial state and the reference footsteps."""
        self.scenario_name = scenario.name
        if not hasattr(plant, "data"):  # not the MuJoCo plant: nothing to render (write_video says so)
            return
        self.model = plant.model
        sole = self.model.geom("l_sole")
        self.sole_half = np.array([sole.size[0], sole.size[1], 0.0005])
        self.sole_offset = {"left": sole.pos[:2].copy(), "right": sole.pos[:2] * np.array([1.0, -1.0])}
        self.T, self.N = scenario.lipm.T, scenario.lipm.N
        self._planned = self._reference = self._landed = None
        self._sample = -1
        self._landed_steps: tuple = ()
        self._snapshot(0.0, plant, Overlay(feet=self._feet()))

    def _rectangles(self, xy, yaw, sides):
        """Sole rectangle centres (k, 2) [m] and yaws (k,) of step poses (the sole site's) [m, rad]."""
        offsets = np.array([self.sole_offset[s] for s in sides]).reshape(-1, 2)
        c, s = np.cos(yaw), np.sin(yaw)
        centres = np.column_stack([xy[:, 0] + c * offsets[:, 0] - s * offsets[:, 1],
                                   xy[:, 1] + s * offsets[:, 0] + c * offsets[:, 1]])
        return centres, np.asarray(yaw, dtype=float)

    def _feet(self) -> dict:
        feet = {}
        for kind, value in (("reference", self._reference), ("planned", self._planned), ("actual", self._landed)):
            if value is not None and len(value[0]):
                feet[kind] = value
        return feet

    def _snapshot(self, t: float, plant, overlay: Overlay) -> None:
        self.times.append(t)
        self.qpos.append(plant.data.qpos.copy())
        self.com.append(plant.data.subtree_com[1].copy())
        self.overlays.append(overlay)

    def tick(self, record: TickRecord) -> None:
        """The state at the end of the tick, the push during it, the footsteps as planned then."""
        if self.model is None:
            return
        plan, plant = record.plan, record.plant
        if plan is not None and plan.footholds is not None:
            footholds = plan.footholds
            k = int(np.floor(record.time / self.T + 1e-9))
            if k != self._sample:  # the steps of the horizon still to land, as planned at this sample
                self._sample = k
                future = list(footholds.steps_to_land(k, self.N))
                yaws = np.array([footholds.steps[m].yaw for m in future])
                sides = [footholds.side(m) for m in future]
                self._planned = self._rectangles(footholds.to_world(footholds.planned[future]), yaws, sides) if future else None
                self._reference = self._rectangles(footholds.to_world(footholds.reference[future]), yaws, sides) if future else None
            landed = tuple(sorted(m for m in footholds.touchdown_pose if m >= 2))
            if landed != self._landed_steps:
                self._landed_steps = landed
                poses = np.array([footholds.touchdown_pose[m] for m in landed])
                self._landed = self._rectangles(poses[:, :2], poses[:, 2], [footholds.side(m) for m in landed])
        pushes = []
        for push, position in plant.active_pushes(record.start):
            force = np.asarray(push.force_in_world, dtype=float)
            pushes.append((position - force * PUSH_ARROW_M_PER_N, position, float(np.linalg.norm(force))))
        self._snapshot(record.time, plant, Overlay(self._feet(), pushes))

    def finish(self, result) -> None:
        """Write the video if this recorder has a path."""
        self.result = result
        if self.path is not None:
            write_video(self.path, [self], self.size, self.fps, self.speed, self.canvas)

    # -- what write_video asks of a run -------------------------------------------------------
    @property
    def duration(self) -> float:
        """Simulated time covered [s]."""
        return self.times[-1] if self.times else 0.0

    def title(self) -> str:
        """The panel's label and the run's outcome."""
        label = self.label or (f"{self.scenario_name} | {self.result.formulation}" if self.result else self.scenario_name)
        if self.result is None:
            return label
        if self.result.fell:
            return f"{label}\nfell at {self.result.fall_time:.2f} s"
        return f"{label}\nwalked {self.result.sim_time:.1f} s, no fall"

    def state_at(self, t: float, data: mujoco.MjData) -> tuple[np.ndarray, Overlay]:
        """Put the state at time t [s] (interpolated between ticks) into ``data``; the CoM (3,)
        [m] and the overlay of the tick that t falls in."""
        times = self.times
        i = int(np.searchsorted(times, t, side="left"))
        if i <= 0 or t >= times[-1]:
            j = 0 if i <= 0 else len(times) - 1
            data.qpos[:] = self.qpos[j]
            return self.com[j], self.overlays[j]
        a = (t - times[i - 1]) / (times[i] - times[i - 1])
        velocity = np.zeros(self.model.nv)
        mujoco.mj_differentiatePos(self.model, velocity, 1.0, self.qpos[i - 1], self.qpos[i])
        q = self.qpos[i - 1].copy()
        mujoco.mj_integratePos(self.model, q, velocity, a)
        data.qpos[:] = q
        return (1 - a) * self.com[i - 1] + a * self.com[i], self.overlays[i]


class Canvas:
    """An offscreen OpenGL framebuffer of ``width`` x ``height`` [px] that renders MuJoCo scenes."""

    def __init__(self, width: int, height: int):
        self.width, self.height = width, height
        self.gl, self.backend = open_gl_context(width, height)
        self._contexts: dict[int, tuple] = {}
        self.rgb = np.zeros((height, width, 3), dtype=np.uint8)

    def _context(self, model: mujoco.MjModel):
        key = id(model)
        if key not in self._contexts:
            model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
            model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
            # On a software renderer (llvmpipe) multisampling and 4096-pixel shadow maps cost
            # 4x the rest of a frame (182 against 40 ms of CPU at 480x360): drop them.
            model.vis.quality.offsamples = 0
            model.vis.quality.shadowsize = min(model.vis.quality.shadowsize, 1024)
            scale = mujoco.mjtFontScale.mjFONTSCALE_100 if self.height < 400 else mujoco.mjtFontScale.mjFONTSCALE_150
            context = mujoco.MjrContext(model, scale)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, context)
            scene = mujoco.MjvScene(model, maxgeom=model.ngeom + 400)
            scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
            self._contexts[key] = (context, scene, mujoco.MjvOption())
        return self._contexts[key]

    def render(self, model, data, camera: mujoco.MjvCamera, overlay: Overlay, texts: dict,
               sole_half: np.ndarray) -> np.ndarray:
        """(height, width, 3) uint8 of ``data``'s state (kinematics recomputed here) with the
        overlay (footsteps as boxes of half sizes ``sole_half`` (3,) [m]), and ``texts``:
        mjtGridPos -> (left column, right column)."""
        self.gl.make_current()
        context, scene, option = self._context(model)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_camlight(model, data)
        mujoco.mjv_updateScene(model, data, option, None, camera, mujoco.mjtCatBit.mjCAT_ALL, scene)
        for kind, (centres, yaws) in overlay.feet.items():  # outlines: consecutive steps overlap
            z = FOOT_LINE_HEIGHT[kind]
            for centre, yaw in zip(centres, yaws):
                c, s = np.cos(yaw), np.sin(yaw)
                local = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1], [1, 1]]) * sole_half[:2]
                corners = centre + local @ np.array([[c, s], [-s, c]])
                for a, b in zip(corners[:-1], corners[1:]):
                    self._line(scene, [a[0], a[1], z], [b[0], b[1], z], FOOT_LINE_WIDTH[kind], COLOURS[kind])
        for start, end, _ in overlay.pushes:
            if scene.ngeom < scene.maxgeom:
                geom = scene.geoms[scene.ngeom]
                mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.eye(3).ravel(),
                                    np.array(COLOURS["push"], dtype=np.float32))
                mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_ARROW, 0.015, start, end)
                scene.ngeom += 1
        viewport = mujoco.MjrRect(0, 0, self.width, self.height)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, context)  # each context has its own buffer
        mujoco.mjr_render(viewport, scene, context)
        for grid, (left, right) in texts.items():
            mujoco.mjr_overlay(mujoco.mjtFont.mjFONT_NORMAL, grid, viewport, left, right, context)
        mujoco.mjr_readPixels(self.rgb, None, viewport, context)
        return np.flipud(self.rgb).copy()

    @staticmethod
    def _line(scene, start, end, width: float, rgba) -> None:
        """A line of ``width`` [px] from ``start`` to ``end`` (3,) [m] in the world."""
        if scene.ngeom >= scene.maxgeom:
            return
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), np.eye(3).ravel(),
                            np.array(rgba, dtype=np.float32))
        mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_LINE, width, np.asarray(start, dtype=float), np.asarray(end, dtype=float))
        scene.ngeom += 1

    def close(self) -> None:
        """Free the GL resources."""
        for context, _, _ in self._contexts.values():
            context.free()
        self._contexts.clear()
        free = getattr(self.gl, "free", None)
        if free is not None:
            free()


def _encoder(path: str, size: tuple[int, int], fps: float):
    """An imageio-ffmpeg frame writer for the format of ``path``'s extension (seeded)."""
    import imageio_ffmpeg

    suffix = Path(path).suffix.lower()
    if suffix == ".gif":  # one palette for the whole clip: small files, no dithering noise
        kwargs = dict(codec="gif", pix_fmt_out="pal8", quality=None, output_params=[
            "-filter_complex", "split[a][b];[a]palettegen=stats_mode=diff[p];[b][p]paletteuse=dither=none", "-loop", "0"])
    elif suffix == ".webp":
        kwargs = dict(codec="libwebp_anim", pix_fmt_out="yuv420p", quality=None, output_params=["-loop", "0", "-q:v", "60"])
    else:
        kwargs = dict(codec="libx264", pix_fmt_out="yuv420p", quality=6)
    writer = imageio_ffmpeg.write_frames(path, size, fps=fps, macro_block_size=1, ffmpeg_log_level="error", **kwargs)
    writer.send(None)
    return writer


def frame_times(duration: float, fps: float, speed: float) -> np.ndarray:
    """Simulated times [s] of the frames of a video of ``duration`` simulated seconds, then the
    last one held for ``HOLD_S`` seconds of video."""
    n = int(np.floor(duration * fps / speed + 1e-9)) + 1
    times = np.arange(n) * speed / fps
    return np.concatenate([times, np.full(int(round(HOLD_S * fps)), duration)])


def write_video(path: str, runs: list[VideoRecorder], size: tuple[int, int] = (640, 480), fps: float = 30.0,
                speed: float = 1.0, canvas: Canvas | None = None) -> int:
    """Render ``runs`` side by side (each a ``size`` panel, all on one clock: a run that ended
    holds its last frame) and encode them to ``path``; returns the number of frames."""
    check_encoder(path)
    if any(run.model is None for run in runs):
        raise WalksimError(f"{path}: a video renders the MuJoCo plant (valid: plant = 'mujoco')")
    width, height = size
    own = canvas is None
    canvas = canvas or Canvas(width, height)
    final = Path(path)
    partial = final.with_name(f".{final.stem}.partial{final.suffix}")
    writer = None
    n = 0
    try:
        writer = _encoder(str(partial), (width * len(runs), height), fps)
        datas = [mujoco.MjData(run.model) for run in runs]
        cameras, looks = [], []
        for run in runs:
            camera = mujoco.MjvCamera()
            camera.type = mujoco.mjtCamera.mjCAMERA_FREE
            camera.distance, camera.azimuth, camera.elevation = 1.5, 200.0, -25.0
            cameras.append(camera)
            looks.append(None)
        duration = max(run.duration for run in runs)
        keep = 1.0 - np.exp(-(speed / fps) / CAMERA_LAG_S)
        for t in frame_times(duration, fps, speed):
            panels = []
            for j, run in enumerate(runs):
                t_run = min(t, run.duration)
                com, overlay = run.state_at(t_run, datas[j])
                target = np.array([com[0], com[1], 0.22])
                looks[j] = target if looks[j] is None else looks[j] + keep * (target - looks[j])
                cameras[j].lookat[:] = looks[j]
                texts = {mujoco.mjtGridPos.mjGRID_TOPLEFT: (run.title(), ""),
                         mujoco.mjtGridPos.mjGRID_BOTTOMLEFT: ("t", f"{t_run:5.2f} s")}
                if overlay.pushes:
                    force = sum(p[2] for p in overlay.pushes)
                    texts[mujoco.mjtGridPos.mjGRID_BOTTOMRIGHT] = ("push", f"{force:.0f} N")
                panels.append(canvas.render(run.model, datas[j], cameras[j], overlay, texts, run.sole_half))
            writer.send(np.ascontiguousarray(np.hstack(panels)))
            n += 1
        writer.close()
        writer = None
        from ..outputs import commit

        commit(str(partial), path, "--video")  # checked again: replaces a regular file or nothing
    except Exception as exc:
        if writer is not None:
            try:
                writer.close()
            except Exception:  # the encoder already failed; the file is removed below
                pass
        partial.unlink(missing_ok=True)
        if isinstance(exc, WalksimError):
            raise
        raise WalksimError(f"{path}: cannot write the video: {_first_line(exc)}") from None
    finally:
        if own:
            canvas.close()
    return n
