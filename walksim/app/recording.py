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

Dense per-tick data is buffered and sent once with ``send_columns``; the few per-sample items
(10 per simulated second) are logged directly.
"""

from __future__ import annotations

import json

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ..errors import WalksimError
from ..outputs import commit, discard, temporary
from ..simulate import Observer, TickRecord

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


class Recorder(Observer):
    """Records one run of the MuJoCo plant to an .rrd file (no viewer), or to a spawned viewer.

    Args:
        path: .rrd file to write, or None.
        spawn: open a viewer (only where a display exists).
        scenario_text: the scenario document, logged once as text.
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
        self.times: list[float] = []
        self.body_pos: list[np.ndarray] = []
        self.body_quat: list[np.ndarray] = []
        self.series: dict[str, list] = {k: [] for k in (
            "com_measured", "com_planned", "zmp_measured", "zmp_planned", "capture_point",
            "zmp_margin", "foot_deviation", "com_height", "torso_tilt", "ik_us")}
        self.mpc_times: list[float] = []
        self.mpc_us: list[float] = []
        self.xi_bounds: list[float] = []  # the xi bound of Sec. V-E at each sample (NaN: not computed)
        self.pushing = False
        self.last_k = -1
        self.landed_logged: set[int] = set()
        self._landed_state: tuple[int, int] | None = None  # (sample, touch-downs) at the last _landed
        self.foot_deviation = 0.0
        # Per-sample geometry, buffered: entity -> (times, per-row arrays).
        self.boxes: dict[str, tuple[list, list, list, list]] = {}
        self.polygons: tuple[list, list] = ([], [])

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
        for b in self.bodies:
            body = model.body(b).name
            for g in np.flatnonzero(model.geom_bodyid == b):
                name = model.geom(g).name or f"geom{g}"
                path = f"world/robot/{body}/{name}"
                pos, quat = model.geom_pos[g], model.geom_quat[g]
                rec.log(path, rr.Transform3D(translation=pos, quaternion=rr.Quaternion(xyzw=[*quat[1:], quat[0]])), static=True)
                size, kind = model.geom_size[g], model.geom_type[g]
                colour = (np.array(model.geom_rgba[g][:3]) * 255).astype(np.uint8)
                if kind == mujoco.mjtGeom.mjGEOM_BOX:
                    shape = rr.Boxes3D(half_sizes=[size], colors=[colour], fill_mode="solid")
                elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
                    shape = rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[[0, 0, -size[1]]], colors=[colour])
                elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
                    shape = rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[colour], fill_mode="solid")
                else:
                    continue
                rec.log(path, shape, static=True)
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
        """Centres (k, 3), half sizes (k, 3) and quaternions (k, 4) xyzw of foot rectangles."""
        offsets = np.array([self.foot_offset[side] for side in sides])
        c, s = np.cos(yaws), np.sin(yaws)
        centres = np.column_stack([xy[:, 0] + c * offsets[:, 0] - s * offsets[:, 1],
                                   xy[:, 1] + s * offsets[:, 0] + c * offsets[:, 1], np.full(len(yaws), 0.001)])
        quats = np.column_stack([np.zeros((len(yaws), 2)), np.sin(yaws / 2), np.cos(yaws / 2)])
        return centres, np.tile(self.foot_half, (len(yaws), 1)), quats

    def _log_feet(self, path, xy, yaws, sides, colour, static=False) -> None:
        centres, halves, quats = self._feet(np.asarray(xy), np.asarray(yaws), sides)
        self.rec.log(path, rr.Boxes3D(centers=centres, half_sizes=halves, quaternions=quats, colors=[colour]), static=static)

    def _buffer_boxes(self, path: str, t: float, centres, halves, quats) -> None:
        times, c, h, q = self.boxes.setdefault(path, ([], [], [], []))
        times.append(t)
        c.append(centres)
        h.append(halves)
        q.append(quats)

    # -- per tick ---------------------------------------------------------------------------
    def tick(self, record: TickRecord) -> None:
        """Buffer one control tick, at the time it ends [s]."""
        t, plant, plan = record.time, record.plant, record.plan
        model, data = plant.model, plant.data
        k = int(np.floor(t / self.T + 1e-9))
        if plan is not None and plan.footholds is not None:
            if k != self.last_k and plan.plan is not None:
                self.last_k = k
                self._per_sample(t, plan)
            landed_state = (k, len(plan.footholds.touchdown_pose))
            if landed_state != self._landed_state:  # (what _landed logs can change only then)
                self._landed_state = landed_state
                self._landed(t, plan.footholds, k)
        self.times.append(t)
        self.body_pos.append(data.xpos[1:].copy())  # self.bodies: 1 .. nbody - 1
        self.body_quat.append(data.xquat[1:].copy())
        s = self.series
        com = data.subtree_com[1].copy()
        s["com_measured"].append(com)
        no_point = (np.nan, np.nan, 0.0)
        s["com_planned"].append(plan.com_in_world if plan is not None and plan.com_in_world is not None else (np.nan,) * 3)
        zmp = plan.zmp_in_world if plan is not None else None
        s["zmp_planned"].append((zmp[0], zmp[1], 0.0) if zmp is not None else no_point)
        contact = record.contact
        measured = contact.zmp if contact is not None else None
        s["zmp_measured"].append((measured[0], measured[1], 0.0) if measured is not None else no_point)
        mujoco.mj_subtreeVel(model, data)
        com_vel = data.subtree_linvel[1]
        s["capture_point"].append((com[0] + com_vel[0] / self.omega, com[1] + com_vel[1] / self.omega, 0.0))
        margin = contact.margin if contact is not None else None
        s["zmp_margin"].append(np.nan if margin is None else margin)
        s["foot_deviation"].append(self.foot_deviation)  # changes only when the MPC re-plans
        s["com_height"].append(com[2])
        s["torso_tilt"].append(plant.torso_tilt())
        s["ik_us"].append(plan.ik_us if plan is not None and plan.ik_us is not None else np.nan)
        period = record.time - record.start
        if margin is not None and record.index % int(round(self.T / period)) == 0:  # once per MPC sample
            self.support_polygon(t, contact.hull)
        acting = plant.active_pushes(record.start)
        for push, position in acting:
            self.push(record.start, position, push.force_in_world)
        if self.pushing and not acting:
            self.push(record.start, None, None)
        self.pushing = bool(acting)

    def _landed(self, t: float, footholds, k: int) -> None:
        """Log the actual footsteps when one more has landed (the result's rule: index >= 2, its
        timeline touch-down by sample k; an early touch-down shows from then on)."""
        landed = sorted(m for m in footholds.touchdown_pose if m >= 2 and footholds.timeline.touchdown[m] <= k)
        if landed and set(landed) != self.landed_logged:
            self.landed_logged = set(landed)
            self.rec.set_time(TIMELINE, duration=t)
            poses = np.array([footholds.touchdown_pose[m] for m in landed])
            self._log_feet("world/footsteps/actual", poses[:, :2], poses[:, 2], [footholds.side(m) for m in landed],
                           [40, 160, 60])

    def _per_sample(self, t: float, summary) -> None:
        rec = self.rec
        rec.set_time(TIMELINE, duration=t)
        footholds, plan = summary.footholds, summary.plan
        self.foot_deviation = footholds.deviation()
        self.mpc_times.append(t)
        self.mpc_us.append(summary.mpc_us)
        self.xi_bounds.append(np.nan if summary.xi_bound is None else summary.xi_bound)
        future = [m for m in footholds.timeline.horizon_steps(plan.k, self.N) if footholds.timeline.touchdown[m] > plan.k]
        if future:
            self._buffer_boxes("world/footsteps/planned", t, *self._feet(
                footholds.to_world(footholds.planned[future]), np.array([footholds.steps[m].yaw for m in future]),
                [footholds.side(m) for m in future]))
        w = plan.window
        if w.coef.shape[1]:  # steps the plan moved (the robot's CoM plan moves none: its QP is not rebuilt)
            dF = (plan.qp.dF_map @ plan.solution.x).reshape(-1, 2)
            centres = footholds.to_world(w.centre + w.coef @ dF)
        else:
            centres = footholds.to_world(w.centre + 0.0)
        local = (w.lo + w.hi) / 2
        c, s = np.cos(w.yaw), np.sin(w.yaw)
        centres = centres + np.column_stack([c * local[:, 0] - s * local[:, 1], s * local[:, 0] + c * local[:, 1]])
        self._buffer_boxes(
            "world/mpc/zmp_boxes", t, np.column_stack([centres, np.full(w.N, 0.002)]),
            np.column_stack([(w.hi - w.lo) / 2, np.full(w.N, 0.0005)]),
            np.column_stack([np.zeros((w.N, 2)), np.sin(w.yaw / 2), np.cos(w.yaw / 2)]))

    def push(self, t: float, position: np.ndarray, force: np.ndarray | None) -> None:
        """The push arrow at the pushed body (None: no push acts, clear it)."""
        self.rec.set_time(TIMELINE, duration=t)
        if force is None:
            self.rec.log("world/push", rr.Clear(recursive=False))
        else:
            self.rec.log("world/push", rr.Arrows3D(origins=[position - force * 0.01], vectors=[force * 0.01], colors=[[250, 150, 0]]))

    def support_polygon(self, t: float, hull: np.ndarray) -> None:
        """Buffer the support polygon (k, 2) at time t."""
        pts = np.column_stack([np.vstack([hull, hull[:1]]), np.full(len(hull) + 1, 0.003)])
        self.polygons[0].append(t)
        self.polygons[1].append(pts)

    # -- the end ----------------------------------------------------------------------------
    def finish(self, result) -> None:
        """Send the buffered columns and the result; close the recording."""
        rec = self.rec
        if self.times:
            index = [rr.TimeColumn(TIMELINE, duration=np.array(self.times))]
            pos = np.array(self.body_pos)
            quat = np.array(self.body_quat)  # (ticks, bodies, 4) w, x, y, z
            for j, b in enumerate(self.bodies):
                rec.send_columns(f"world/robot/{self._names[b]}", indexes=index, columns=rr.Transform3D.columns(
                    translation=pos[:, j], quaternion=quat[:, j][:, [1, 2, 3, 0]]))
            for key in ("com_measured", "com_planned", "zmp_measured", "zmp_planned", "capture_point"):
                path = "world/" + key.replace("_measured", "/measured").replace("_planned", "/planned")
                rec.send_columns(path, indexes=index, columns=rr.Points3D.columns(positions=np.array(self.series[key])))
            ik = np.array(self.series["ik_us"], dtype=float)
            solved = np.flatnonzero(np.isfinite(ik))
            if len(solved):  # the first IK solve loads the kernels: on its own entity
                rec.set_time(TIMELINE, duration=self.times[solved[0]])
                rec.log("plots/ik_first_us", rr.Scalars(ik[solved[0]]))
                ik[solved[0]] = np.nan
            self.series["ik_us"] = ik
            for key in ("zmp_margin", "foot_deviation", "com_height", "torso_tilt", "ik_us"):
                rec.send_columns(f"plots/{key}", indexes=index, columns=rr.Scalars.columns(scalars=np.array(self.series[key], dtype=float)))
        colours = {"world/footsteps/planned": [220, 60, 60], "world/mpc/zmp_boxes": [80, 120, 230]}
        for path, (times, c, h, q) in self.boxes.items():
            rec.log(path, rr.Boxes3D.from_fields(colors=[colours[path]]), static=True)
            rec.send_columns(path, indexes=[rr.TimeColumn(TIMELINE, duration=np.array(times))],
                             columns=rr.Boxes3D.columns(centers=np.vstack(c), half_sizes=np.vstack(h),
                                                        quaternions=np.vstack(q)).partition([len(x) for x in c]))
        if self.polygons[0]:
            rec.log("world/support_polygon", rr.LineStrips3D.from_fields(colors=[[230, 200, 40]]), static=True)
            rec.send_columns("world/support_polygon", indexes=[rr.TimeColumn(TIMELINE, duration=np.array(self.polygons[0]))],
                             columns=rr.LineStrips3D.columns(strips=self.polygons[1]).partition([1] * len(self.polygons[1])))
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
