"""The rerun recording of a closed-loop run, on one timeline of simulation time (``sim_time``).

Entity tree (documented in the README):

- ``world/robot/<body>``: body poses over time; ``world/robot/<body>/<geom>``: its geoms (static)
- ``world/com/{measured,planned}``, ``world/zmp/{measured,planned}``, ``world/capture_point``
- ``world/footsteps/{reference,planned,actual}``: foot rectangles (reference static; planned at
  each MPC sample; actual at each touch-down)
- ``world/support_polygon``, ``world/mpc/zmp_boxes`` (the ZMP boxes of the current window),
  ``world/push`` (an arrow at the pushed body while a push acts)
- ``plots/{zmp_margin,foot_deviation,com_height,torso_tilt,mpc_us,ik_us}``; the run's first MPC
  and IK solves, which load the compiled kernels (tens of ms), are ``plots/{mpc,ik}_first_us``,
  out of the timing plot
- the blueprint: the 3D view follows the torso from the front left; one plot per quantity
- ``meta/scenario``, ``meta/result``: text documents

Everything but the push arrow is buffered during the run (per tick: a copy of the body poses
and a row of values, in one compiled call; per MPC sample: the plan, whose window is built in
``finish``) and sent in ``finish``, with its geometry computed for all rows at once: the per-tick
columns of every entity in one record batch, the per-sample ones one ``send_columns`` per entity.
"""

from __future__ import annotations

import json
import math
import time

import mujoco
import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import Chunk

from .._aot import compiled
from ..errors import WalksimError
from ..outputs import commit, discard, temporary
from ..simulate import Observer, TickRecord
from .record_kernels import COM, COM_PLANNED, COM_VEL, IK_US, MARGIN, N_VALUES, TILT, ZMP_MEASURED, ZMP_PLANNED, buffer_tick

TIMELINE = "sim_time"


PLOTS = {  # view name -> the entities it plots: one quantity, in one unit, per plot
    "ZMP margin in the support polygon [m]": ["plots/zmp_margin"],
    "CoM height [m]": ["plots/com_height"],
    "torso tilt [deg]": ["plots/torso_tilt"],
    "foot deviation from the reference [m]": ["plots/foot_deviation"],
    "solve time per tick [us] (first solves apart)": ["plots/mpc_us", "plots/ik_us"],
    "xi bound of Sec. V-E [cost units] (sim.xi_bound)": ["plots/xi_bound"],
}
EYE_IN_WORLD = [1.0, 0.9, 0.55]  # where the 3D view's eye starts [m]; it then follows the torso


def blueprint() -> rrb.Blueprint:
    """A 3D view that follows the robot, beside one plot per quantity, so that a push and its
    recovery are seen at once."""
    plots = [rrb.TimeSeriesView(origin="plots", contents=entities, name=name) for name, entities in PLOTS.items()]
    eye = rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=EYE_IN_WORLD, look_target=[0.0, 0.0, 0.25],
                            tracking_entity="world/robot/torso")
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="world", name="robot, CoM, ZMP, footsteps", eye_controls=eye),
            rrb.Vertical(*plots),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def closed_strips(polygons: list[np.ndarray]) -> pa.Array:
    """The polygons (k_i, 2) in the world [m] as closed line strips (k_i + 1 points, the first
    repeated, at height 3 mm), built as one arrow array of rerun's LineStrip3D (converting each
    strip apart costs rerun ~20 us)."""
    hulls = np.concatenate(polygons)
    sizes = np.array([len(p) for p in polygons])
    closed = sizes + 1
    offsets = np.concatenate([[0], np.cumsum(closed)])
    first = np.repeat(np.concatenate([[0], np.cumsum(sizes)[:-1]]), closed)  # row of each strip's first point in hulls
    within = np.arange(offsets[-1]) - np.repeat(offsets[:-1], closed)  # point index inside its strip
    rows = first + np.where(within == np.repeat(sizes, closed), 0, within)
    points = np.column_stack([hulls[rows], np.full(len(rows), 0.003)]).astype(np.float32)
    batch_type = rr.components.LineStrip3DBatch._ARROW_DATATYPE
    values = pa.FixedSizeListArray.from_arrays(pa.array(points.ravel()), type=batch_type.value_type)
    return pa.ListArray.from_arrays(pa.array(offsets, type=pa.int32()), values, type=batch_type)


class _Arrow:
    """An arrow array as a component batch (what ``rr.ComponentColumn`` takes)."""

    def __init__(self, array: pa.Array):
        self.array = array

    def as_arrow_array(self) -> pa.Array:
        return self.array


def geom_chunks(model: mujoco.MjModel) -> list[Chunk]:
    """The static chunks of the robot's geoms: ``world/robot/<body>/<geom>``, each its pose in its
    body's frame (Transform3D) and its shape (a box, capsule or sphere; others are drawn as
    their transform alone), built as columns of all geoms of a kind at once (logging each geom
    apart costs rerun ~0.2 ms)."""
    geoms = [g for b in range(1, model.nbody) for g in np.flatnonzero(model.geom_bodyid == b)]
    size, kind = model.geom_size[geoms], model.geom_type[geoms]
    colours = (model.geom_rgba[geoms, :3] * 255).astype(np.uint8)
    columns: list[list[tuple]] = [[] for _ in geoms]  # per geom: (descriptor, its one row)

    def add(rows, archetype_columns) -> None:
        for column in archetype_columns:
            array = column.component_batch.as_arrow_array()
            for j, row in enumerate(rows):
                columns[row].append((column.descriptor, array.slice(j, 1)))

    add(range(len(geoms)), rr.Transform3D.columns(translation=model.geom_pos[geoms],
                                                  quaternion=model.geom_quat[geoms][:, [1, 2, 3, 0]]))  # x, y, z, w
    shapes = {
        mujoco.mjtGeom.mjGEOM_BOX: lambda s, c: rr.Boxes3D.columns(half_sizes=s, colors=c, fill_mode=["solid"] * len(s)),
        mujoco.mjtGeom.mjGEOM_CAPSULE: lambda s, c: rr.Capsules3D.columns(
            lengths=2 * s[:, 1], radii=s[:, 0], translations=np.column_stack([np.zeros((len(s), 2)), -s[:, 1]]), colors=c),
        mujoco.mjtGeom.mjGEOM_SPHERE: lambda s, c: rr.Ellipsoids3D.columns(
            half_sizes=np.repeat(s[:, :1], 3, axis=1), colors=c, fill_mode=["solid"] * len(s)),
    }
    for geom_type, build in shapes.items():
        rows = np.flatnonzero(kind == geom_type)
        if len(rows):
            add(rows, build(size[rows], colours[rows]))
    return [Chunk.from_columns(f"world/robot/{model.body(model.geom_bodyid[g]).name}/{model.geom(g).name or f'geom{g}'}",
                               indexes=[], columns=[rr.ComponentColumn(d, _Arrow(a)) for d, a in cols])
            for g, cols in zip(geoms, columns)]


def send_entities(rec: rr.RecordingStream, index: rr.TimeColumn, columns: list[tuple[str, rr.ComponentColumn]]) -> None:
    """Columns of many entities over one time index, as ``send_columns`` would send each
    (entity, column), in one record batch that rerun splits per entity (a ``send_columns`` per
    entity costs ~0.1 ms). The columns are described by rerun's ``rerun:*`` field metadata, as
    ``Chunk.to_record_batch`` writes it in rerun-sdk 0.41 (pinned): after a bump,
    ``scripts/compare_recordings.py`` must find the recordings unchanged."""
    time = index.as_arrow_array()  # (rerun's conversion of the times)
    name = index.timeline_name()
    fields = [pa.field(name, time.type, metadata={"rerun:kind": "index", "rerun:index_name": name})]
    arrays = [time]
    for entity, column in columns:
        descriptor, array = column.component_descriptor(), column.as_arrow_array()
        entity = "/" + entity.lstrip("/")
        arrays.append(array)
        fields.append(pa.field(f"{entity}:{descriptor.component}", array.type, metadata={
            "rerun:kind": "data", "rerun:entity_path": entity, "rerun:archetype": descriptor.archetype,
            "rerun:component": descriptor.component, "rerun:component_type": descriptor.component_type}))
    rr.send_record_batch(pa.RecordBatch.from_arrays(arrays, schema=pa.schema(fields)), recording=rec, index=name)


_call_buffer_tick = compiled(buffer_tick)
_NAN3, _NAN2 = np.full(3, np.nan), np.full(2, np.nan)  # what a tick lacks


class Recorder(Observer):
    """Records one run of the MuJoCo plant to an .rrd file (no viewer), or to a spawned viewer.

    Args:
        path: .rrd file to write, or None.
        spawn: open a viewer (only where a display exists).
        scenario_text: the scenario document, logged once as text.

    Each tick only copies what it needs into preallocated arrays (and, once per MPC sample,
    keeps the plan and references to its arrays, which are replaced, never written in place);
    the geometry is computed for all ticks and samples at once in ``finish``, which sends each
    entity's columns at once. Only the push arrow is logged as it happens.
    """

    def __init__(self, path: str | None, spawn: bool = False, scenario_text: str = "", application_id: str = "walksim"):
        self.rec = rr.RecordingStream(application_id)
        self.path, self._tmp = path, None
        if path:  # written to a temporary file, moved into place by finish (walksim.outputs)
            self._tmp = temporary(path, "--rerun")
            self.rec.save(self._tmp, default_blueprint=blueprint())
        if spawn:
            try:
                self.rec.spawn(default_blueprint=blueprint())
            except Exception as exc:  # no viewer binary, no display: say so in one line
                first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
                raise WalksimError(f"--spawn: cannot start a rerun viewer ({first}); write a recording with "
                                   f"--rerun OUT.rrd and open it with `rerun OUT.rrd`") from None
        self.scenario_text = scenario_text
        self.n = 0  # ticks buffered
        self._allocate(0, 0)
        self._ticks_per_sample: int | None = None  # control ticks per MPC sample (from the first tick)
        # Per MPC sample (a re-plan seen at the first tick of a new sample k):
        self.mpc_times: list[float] = []  # [s]
        self.mpc_us: list[float] = []
        self.xi_bounds: list[float] = []  # the xi bound of Sec. V-E at each sample (NaN: not computed)
        self._planned: list[np.ndarray] = []  # footholds.planned (n_steps, 2), plan frame [m]
        self._references: list[np.ndarray] = []  # footholds.reference (n_steps, 2), plan frame [m]
        self._future: tuple[list, list, list] = ([], [], [])  # steps still to land: times [s], their ranges, planned
        self._plans: list = []  # each sample's plan (its window: the boxes' lo, hi (N, 2) [m], yaw (N,) [rad])
        self._footholds = None
        # Per touch-down that changed the landed steps: sim time [s], log time [ns], poses (k, 3) world, sides.
        self._actual: list[tuple[float, int, np.ndarray, list[str]]] = []
        self.pushing = False
        self.last_k = -1
        self.landed_logged: set[int] = set()
        self._landed_state: tuple[int, int] | None = None  # (sample, touch-downs) at the last _landed
        self._landed_count, self._landed_timeline, self._landed_next = -1, None, -math.inf  # see _landed
        self.polygons: tuple[list, list] = ([], [])  # times [s], support polygons (k, 2) world [m]
        self._data = None  # the MjData of the views below (see _views)

    def _views(self, plant) -> None:
        """Views into the plant's MjData arrays, kept: each attribute access builds a new view
        (~0.2 us), and the arrays are allocated once with the MjData."""
        data = self._data = plant.data
        self._model = plant.model
        self._xpos, self._xquat, self._xmat = data.xpos, data.xquat, data.xmat  # (nbody, 3 | 4 | 9)
        self._subtree_com, self._subtree_linvel = data.subtree_com, data.subtree_linvel

    def _allocate(self, ticks: int, bodies: int) -> None:
        """Buffers for ``ticks`` ticks: times (s), body poses (ticks, bodies, 3 | 4 (w, x, y, z)),
        the values of ``N_VALUES`` and, per tick, the index of the latest MPC sample (-1: none)."""
        self._times = np.empty(ticks)
        self._pos = np.empty((ticks, bodies, 3))
        self._quat = np.empty((ticks, bodies, 4))
        self._values = np.full((ticks, N_VALUES), np.nan)
        self._sample_of_tick = np.full(ticks, -1)

    def _grow(self) -> None:
        """Twice the room (a run longer than its scenario's duration said; kept data is moved)."""
        old = (self._times, self._pos, self._quat, self._values, self._sample_of_tick)
        self._allocate(max(16, 2 * len(self._times)), self._pos.shape[1])
        for new, kept in zip((self._times, self._pos, self._quat, self._values, self._sample_of_tick), old):
            new[:len(kept)] = kept

    # -- static data ------------------------------------------------------------------------
    def start(self, scenario, plant, controller) -> None:
        """The static data: the scenario, the robot's geoms, the reference footsteps, the floor."""
        model = plant.model
        rec = self.rec
        rec.log("meta/scenario", rr.TextDocument(self.scenario_text, media_type="text/plain"), static=True)
        self.bodies = list(range(1, model.nbody))
        self.torso = model.body("torso").id
        self.T, self.N = scenario.lipm.T, scenario.lipm.N
        self.omega = scenario.lipm.omega
        self._names = {b: model.body(b).name for b in self.bodies}
        period = getattr(controller, "period", None)
        self._allocate(int(round(scenario.duration / period)) + 1 if period else 0, len(self.bodies))
        rr.send_chunks(geom_chunks(model), recording=rec)
        sole = model.geom("l_sole")
        self.foot_half = np.array([sole.size[0], sole.size[1], 0.001])
        self.foot_offset = {"left": sole.pos[:2].copy(), "right": sole.pos[:2] * np.array([1.0, -1.0])}
        footholds = getattr(controller, "footholds", None)
        if footholds is not None:
            yaws = np.array([s.yaw for s in footholds.steps])
            self._log_feet("world/footsteps/reference", footholds.to_world(footholds.reference), yaws,
                           [s.side for s in footholds.steps], [0, 0, 0], static=True)
        rec.log("world/floor", rr.Boxes3D(half_sizes=[[2.0, 2.0, 0.0005]], centers=[[0, 0, -0.0005]], colors=[[60, 70, 80]]), static=True)

    def _feet(self, xy, yaws, sides):
        """Centres (k, 3), half sizes (k, 3) and quaternions (k, 4) xyzw of foot rectangles, from
        the steps' positions xy (k, 2) in the world [m], yaws (k,) [rad] and sides (k,) ("left" or
        "right")."""
        offsets = np.where((np.asarray(sides) == "left")[:, None], self.foot_offset["left"], self.foot_offset["right"])
        c, s = np.cos(yaws), np.sin(yaws)
        centres = np.column_stack([xy[:, 0] + c * offsets[:, 0] - s * offsets[:, 1],
                                   xy[:, 1] + s * offsets[:, 0] + c * offsets[:, 1], np.full(len(yaws), 0.001)])
        quats = np.column_stack([np.zeros((len(yaws), 2)), np.sin(yaws / 2), np.cos(yaws / 2)])
        return centres, np.tile(self.foot_half, (len(yaws), 1)), quats

    def _log_feet(self, path, xy, yaws, sides, colour, static=False) -> None:
        centres, halves, quats = self._feet(np.asarray(xy), np.asarray(yaws), sides)
        self.rec.log(path, rr.Boxes3D(centers=centres, half_sizes=halves, quaternions=quats, colors=[colour]), static=static)

    # -- per tick ---------------------------------------------------------------------------
    def tick(self, record: TickRecord) -> None:
        """Buffer one control tick, at the time it ends [s]."""
        t, plant, plan = record.time, record.plant, record.plan
        if plant.data is not self._data:
            self._views(plant)
        i = self.n
        if i == len(self._times):
            self._grow()
        if plan is not None and plan.footholds is not None:
            k = math.floor(t / self.T + 1e-9)
            if k != self.last_k and plan.plan is not None:
                self.last_k = k
                self._per_sample(t, plan)
            landed_state = (k, len(plan.footholds.touchdown_pose))
            if landed_state != self._landed_state:  # (what _landed logs can change only then)
                self._landed_state = landed_state
                self._landed(t, plan.footholds, k)
        com_planned, zmp_planned, ik_us = _NAN3, _NAN2, math.nan
        if plan is not None:
            com_planned = _NAN3 if plan.com_in_world is None else plan.com_in_world
            zmp_planned = _NAN2 if plan.zmp_in_world is None else plan.zmp_in_world
            ik_us = math.nan if plan.ik_us is None else plan.ik_us
        contact = record.contact
        measured, margin = (None, None) if contact is None else (contact.zmp, contact.margin)
        mujoco.mj_subtreeVel(self._model, self._data)
        _call_buffer_tick(i, t, self._xpos, self._xquat, self._xmat, self._subtree_com, self._subtree_linvel, self.torso,
                          com_planned, zmp_planned, ik_us, _NAN2 if measured is None else measured,
                          math.nan if margin is None else margin, self._times, self._pos, self._quat, self._values)
        self._sample_of_tick[i] = len(self.mpc_times) - 1  # its foot deviation: that of the latest re-plan
        self.n = i + 1
        if self._ticks_per_sample is None:
            self._ticks_per_sample = int(round(self.T / (record.time - record.start)))
        if margin is not None and record.index % self._ticks_per_sample == 0:  # once per MPC sample
            self.support_polygon(t, contact.hull)
        acting = plant.active_pushes(record.start) if plant.pushes else ()  # (a call less per tick without pushes)
        for push, position in acting:
            self.push(record.start, position, push.force_in_world)
        if self.pushing and not acting:
            self.push(record.start, None, None)
        self.pushing = bool(acting)

    def _landed(self, t: float, footholds, k: int) -> None:
        """Buffer the actual footsteps when one more has landed (the result's rule: index >= 2, its
        timeline touch-down by sample k; an early touch-down shows from then on)."""
        poses, timeline = footholds.touchdown_pose, footholds.timeline
        # k only grows, so the landed set changes only when a step touches down, the timeline is
        # re-timed (replaced, never written in place) or k reaches a landed step's touch-down.
        if len(poses) == self._landed_count and timeline is self._landed_timeline and k < self._landed_next:
            return
        self._landed_count, self._landed_timeline = len(poses), timeline
        touchdown = timeline.touchdown
        landed, self._landed_next = [], math.inf
        for m in poses:
            if m >= 2:
                if touchdown[m] <= k:
                    landed.append(m)
                else:
                    self._landed_next = min(self._landed_next, touchdown[m])
        landed.sort()
        if landed and set(landed) != self.landed_logged:
            self.landed_logged = set(landed)
            # (log_time: when it was known, as rerun stamps what is logged as it happens)
            self._actual.append((t, time.time_ns(), np.array([poses[m] for m in landed]),
                                 [footholds.side(m) for m in landed]))

    def _per_sample(self, t: float, summary) -> None:
        """Keep what the recording shows of the plan at a new sample (at time t [s])."""
        footholds, plan = summary.footholds, summary.plan
        self._footholds = footholds
        self.mpc_times.append(t)
        self.mpc_us.append(summary.mpc_us)
        self.xi_bounds.append(np.nan if summary.xi_bound is None else summary.xi_bound)
        self._planned.append(footholds.planned)  # (replaced, never written in place: Footholds)
        self._references.append(footholds.reference)
        future = footholds.steps_to_land(plan.k, self.N)
        if future:
            self._future[0].append(t)
            self._future[1].append(future)
            self._future[2].append(footholds.planned)
        self._plans.append(plan)  # (its window is built in finish, out of the loop, where it costs a fifth)

    @staticmethod
    def _box_centre(plan) -> np.ndarray:
        """(N, 2) the plan's window's box centres before rotation, plan frame [m], with the steps it moved."""
        w = plan.window
        if w.coef.shape[1]:  # (the robot's CoM plan moves none: its QP is not rebuilt)
            dF = (plan.qp.dF_map @ plan.solution.x).reshape(-1, 2)
            return w.centre + w.coef @ dF
        return w.centre + 0.0

    def push(self, t: float, position: np.ndarray, force: np.ndarray | None) -> None:
        """The push arrow at the pushed body (None: no push acts, clear it)."""
        self.rec.set_time(TIMELINE, duration=t)
        if force is None:
            self.rec.log("world/push", rr.Clear(recursive=False))
        else:
            self.rec.log("world/push", rr.Arrows3D(origins=[position - force * 0.01], vectors=[force * 0.01], colors=[[250, 150, 0]]))

    def support_polygon(self, t: float, hull: np.ndarray) -> None:
        """Buffer the support polygon ``hull`` (k, 2) in the world [m] at time t [s]."""
        self.polygons[0].append(t)
        self.polygons[1].append(hull)

    # -- the end ----------------------------------------------------------------------------
    def _send_boxes(self, path: str, times: list[float], centres, halves, quats, lengths: list[int]) -> None:
        """Boxes (rows, 3 | 3 | 4 xyzw) of len(times) rows of ``lengths`` boxes each, in one send."""
        self.rec.send_columns(path, indexes=[rr.TimeColumn(TIMELINE, duration=np.array(times))],
                              columns=rr.Boxes3D.columns(centers=centres, half_sizes=halves,
                                                         quaternions=quats).partition(lengths))

    def _send_samples(self) -> None:
        """The per-sample geometry: planned and actual footsteps, the MPC's ZMP boxes, the
        support polygons (each computed for all samples at once, row by row as ``_feet`` does)."""
        rec, footholds = self.rec, self._footholds
        colours = {"world/footsteps/planned": [220, 60, 60], "world/mpc/zmp_boxes": [80, 120, 230]}
        times, future, planned = self._future
        if times:
            steps = np.concatenate([np.arange(r.start, r.stop) for r in future])
            xy = footholds.to_world(np.concatenate([p[r.start:r.stop] for p, r in zip(planned, future)]))
            yaws = np.array([s.yaw for s in footholds.steps])[steps]
            sides = np.array([s.side for s in footholds.steps])[steps]
            rec.log("world/footsteps/planned", rr.Boxes3D.from_fields(colors=[colours["world/footsteps/planned"]]), static=True)
            self._send_boxes("world/footsteps/planned", times, *self._feet(xy, yaws, sides), [len(r) for r in future])
        if self._plans:
            windows = [plan.window for plan in self._plans]  # (built on the timeline each was solved on)
            lo, hi = np.concatenate([w.lo for w in windows]), np.concatenate([w.hi for w in windows])
            yaw = np.concatenate([w.yaw for w in windows])
            local = (lo + hi) / 2
            c, s = np.cos(yaw), np.sin(yaw)
            centres = footholds.to_world(np.concatenate([self._box_centre(plan) for plan in self._plans]))
            centres = centres + np.column_stack([c * local[:, 0] - s * local[:, 1], s * local[:, 0] + c * local[:, 1]])
            rows = len(yaw)
            rec.log("world/mpc/zmp_boxes", rr.Boxes3D.from_fields(colors=[colours["world/mpc/zmp_boxes"]]), static=True)
            self._send_boxes("world/mpc/zmp_boxes", self.mpc_times, np.column_stack([centres, np.full(rows, 0.002)]),
                             np.column_stack([(hi - lo) / 2, np.full(rows, 0.0005)]),
                             np.column_stack([np.zeros((rows, 2)), np.sin(yaw / 2), np.cos(yaw / 2)]),
                             [w.N for w in windows])
        if self._actual:
            poses = np.concatenate([a[2] for a in self._actual])
            centres, halves, quats = self._feet(poses[:, :2], poses[:, 2], [side for a in self._actual for side in a[3]])
            rows = len(self._actual)
            # One colour per row, as a logged Boxes3D(colors=[colour]) has it.
            rec.send_columns("world/footsteps/actual", indexes=[
                rr.TimeColumn(TIMELINE, duration=np.array([a[0] for a in self._actual])),
                rr.TimeColumn("log_time", timestamp=np.array([a[1] for a in self._actual], dtype="datetime64[ns]"))],
                columns=[*rr.Boxes3D.columns(centers=centres, half_sizes=halves, quaternions=quats).partition(
                    [len(a[2]) for a in self._actual]),
                    *rr.Boxes3D.columns(colors=np.tile([40, 160, 60], (rows, 1))).partition([1] * rows)])
        if self.polygons[0]:
            rec.log("world/support_polygon", rr.LineStrips3D.from_fields(colors=[[230, 200, 40]]), static=True)
            rec.send_columns("world/support_polygon", indexes=[rr.TimeColumn(TIMELINE, duration=np.array(self.polygons[0]))],
                             columns=rr.LineStrips3D.columns(strips=closed_strips(self.polygons[1])))

    def finish(self, result) -> None:
        """Send the buffered columns and the result; close the recording."""
        rec, n = self.rec, self.n
        if n:
            index = rr.TimeColumn(TIMELINE, duration=self._times[:n])
            pos, quat, v = self._pos[:n], self._quat[:n], self._values[:n]
            # All bodies converted at once (rows body-major), each body sent as its slice of rows.
            translations = rr.components.Translation3DBatch(pos.transpose(1, 0, 2).reshape(-1, 3)).as_arrow_array()
            rotations = rr.components.RotationQuatBatch(
                quat[:, :, [1, 2, 3, 0]].transpose(1, 0, 2).reshape(-1, 4)).as_arrow_array()  # x, y, z, w
            columns = []  # (entity, column): every per-tick column, sent at once
            for j, b in enumerate(self.bodies):
                entity = f"world/robot/{self._names[b]}"
                columns += [(entity, rr.ComponentColumn(rr.Transform3D.descriptor_translation(),
                                                        rr.components.Translation3DBatch(translations.slice(j * n, n)))),
                            (entity, rr.ComponentColumn(rr.Transform3D.descriptor_quaternion(),
                                                        rr.components.RotationQuatBatch(rotations.slice(j * n, n))))]
            com, vel, zero = v[:, COM], v[:, COM_VEL], np.zeros(n)
            points = {
                "world/com/measured": com, "world/com/planned": v[:, COM_PLANNED],
                "world/zmp/measured": np.column_stack([v[:, ZMP_MEASURED], zero]),
                "world/zmp/planned": np.column_stack([v[:, ZMP_PLANNED], zero]),
                "world/capture_point": np.column_stack([com[:, 0] + vel[:, 0] / self.omega, com[:, 1] + vel[:, 1] / self.omega, zero]),
            }
            columns += [(path, column) for path, positions in points.items() for column in rr.Points3D.columns(positions=positions)]
            ik = v[:, IK_US].copy()
            solved = np.flatnonzero(np.isfinite(ik))
            if len(solved):  # the first IK solve loads the kernels: on its own entity
                rec.set_time(TIMELINE, duration=float(self._times[solved[0]]))
                rec.log("plots/ik_first_us", rr.Scalars(ik[solved[0]]))
                ik[solved[0]] = np.nan
            deviation = np.zeros(n)  # largest planar distance of a planned step from its reference [m]
            sample = self._sample_of_tick[:n]
            if self._planned:
                per_sample = np.linalg.norm(np.stack(self._planned) - np.stack(self._references), axis=2).max(axis=1)
                deviation[sample >= 0] = per_sample[sample[sample >= 0]]
            scalars = {"zmp_margin": v[:, MARGIN], "foot_deviation": deviation, "com_height": com[:, 2],
                       "torso_tilt": v[:, TILT], "ik_us": ik}
            columns += [(f"plots/{key}", column) for key, values in scalars.items() for column in rr.Scalars.columns(scalars=values)]
            send_entities(rec, index, columns)
        self._send_samples()
        if self.mpc_times:  # the first re-plan loads the kernels: on its own entity
            rec.set_time(TIMELINE, duration=self.mpc_times[0])
            rec.log("plots/mpc_first_us", rr.Scalars(self.mpc_us[0]))
        if len(self.mpc_times) > 1:
            rec.send_columns("plots/mpc_us", indexes=[rr.TimeColumn(TIMELINE, duration=np.array(self.mpc_times[1:]))],
                             columns=rr.Scalars.columns(scalars=np.array(self.mpc_us[1:])))
        for key, name in (("mpc_us", "MPC re-plan"), ("ik_us", "IK")):
            rec.log(f"plots/{key}", rr.SeriesLines(names=name), static=True)
        if np.isfinite(self.xi_bounds).any():
            rec.send_columns("plots/xi_bound", indexes=[rr.TimeColumn(TIMELINE, duration=np.array(self.mpc_times))],
                             columns=rr.Scalars.columns(scalars=np.array(self.xi_bounds, dtype=float)))
        rec.log("meta/result", rr.TextDocument(json.dumps(result.to_dict(), indent=2), media_type="text/plain"), static=True)
        rec.flush()
        rec.disconnect()
        if self._tmp is not None:
            commit(self._tmp, self.path, "--rerun")
            self._tmp = None

    def discard(self) -> None:
        """Drop the recording of a run that did not finish (its temporary file is removed)."""
        if self._tmp is not None:
            self.rec.disconnect()
            discard(self._tmp)
            self._tmp = None
