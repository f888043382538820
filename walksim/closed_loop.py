"""The closed loop in headless MuJoCo: physics at the model's timestep, control at the control rate.

Each control tick: (at every MPC sample) touch-downs are measured and the pattern generator
re-plans from the measured CoM; the controller makes joint targets; MuJoCo steps with the pushes
applied as external forces (the controller never sees them); the ZMP is measured from the
soles' contact forces; the fall criteria are checked.
"""

from __future__ import annotations

import math
import time

import mujoco
import numpy as np

from .errors import ScenarioError
from .controller import SOLE_FRAMES, WalkingController
from .footsteps import SS
from .result import RunResult, TimingStats
from .robot import Robot
from .run import foot_deviations, footstep_records
from .scenario import Scenario
from .sensing import floor_touch, sense_soles


class LoopProbe:
    """The hooks that ``run_mujoco`` calls on its ``recorder`` (``walksim.log.Recorder`` records
    them all to rerun); each does nothing here: a probe overrides the ones it needs."""

    def tick(self, t: float, data: mujoco.MjData, ctrl: WalkingController, out, zmp, margin) -> None:
        """After each control tick: time t [s] at its end, the MuJoCo state, the controller, its
        ControlOutput, the measured ZMP (2,) in the world [m] (or None) and its margin [m] (or None)."""

    def support_polygon(self, t: float, hull: np.ndarray) -> None:
        """Once per MPC sample: the soles' support polygon (k, 2) in the world [m]."""

    def push(self, t: float, position: np.ndarray, force: np.ndarray | None) -> None:
        """While a push acts (and at the tick after): the pushed body's position (3,) [m] and the
        force (3,) [N] in the world, or None once it has ended."""

    def finish(self, result: RunResult) -> None:
        """Once, with the run's result."""


def sole_pose_in_world(data: mujoco.MjData, site: str) -> np.ndarray:
    """(x, y, yaw) [m, m, rad] of a sole site in the world, as MuJoCo measures it now."""
    s = data.site(site)
    R = s.xmat.reshape(3, 3)
    return np.array([s.xpos[0], s.xpos[1], np.arctan2(R[1, 0], R[0, 0])])


def _fall(model, data, scenario: Scenario, floor: int, soles: np.ndarray, torso: int, com_z: float, nominal_z: float):
    """The first fall criterion met now, or None (``soles``: (ngeom,) bool mask of the sole geoms)."""
    if not np.isfinite(data.qpos).all():
        return "non-finite state"
    g = floor_touch(data.contact.geom, floor, soles)
    if g >= 0:
        geom_name = model.geom(g).name or f"#{g}"
        return f"geom {geom_name} of body '{model.body(model.geom_bodyid[g]).name}' touched the floor"
    tilt = math.degrees(math.acos(min(max(float(data.xmat[torso, 8]), -1.0), 1.0)))
    if tilt > scenario.fall.tilt_max:
        return f"torso tilt {tilt:.0f} deg over {scenario.fall.tilt_max:.0f} deg"
    if com_z < scenario.fall.com_height_ratio * nominal_z:
        return f"CoM height {com_z:.3f} m under {scenario.fall.com_height_ratio:.2f} of its nominal {nominal_z:.3f} m"
    return None


def run_mujoco(scenario: Scenario, formulation: str, push: bool = True, recorder: LoopProbe | None = None) -> RunResult:
    """Run the scenario on the MuJoCo robot; see the module docstring. ``recorder``: anything with
    the hooks of ``LoopProbe``."""
    wall_start = time.perf_counter()
    robot = Robot.load(scenario.model)
    model = robot.mj_model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    pushes = scenario.pushes if push else []
    push_bodies = [model.body(p.body).id for p in pushes]

    ctrl = WalkingController(robot, scenario, formulation, data.qpos.copy())
    pg = ctrl.pg
    for m in (0, 1):
        ctrl.land(m, sole_pose_in_world(data, SOLE_FRAMES[pg.steps[m].side]), 0.0)
    rate = scenario.raw["sim"]["control_rate"]
    dt_control = 1.0 / rate
    substeps = max(1, int(round(dt_control / model.opt.timestep)))
    dt_control = substeps * model.opt.timestep
    T = scenario.lipm.T
    ticks_per_sample = int(round(T / dt_control))
    if abs(ticks_per_sample * dt_control - T) > 1e-9:
        raise ScenarioError(f"{scenario.path}: sim.control_rate: {rate} Hz gives a control period of {substeps} physics "
                            f"steps of {model.opt.timestep} s, and lipm.T = {T} s must be a whole number of them")
    replan_ticks = int(round(rate / scenario.raw["sim"]["replan_rate"]))  # checked by the loader
    n_ticks = int(round(scenario.duration / dt_control))
    ramp = scenario.raw["sim"]["command_ramp"]
    ramp_per_step = ramp * model.opt.timestep if ramp > 0.0 and substeps > 1 else None  # [s] of IK motion per step
    floor = model.geom("floor").id
    sole_geoms = {side: model.geom(SOLE_FRAMES[side]).id for side in SOLE_FRAMES}
    soles = np.zeros(model.ngeom, dtype=bool)  # mask over the geoms: True for a sole
    soles[list(sole_geoms.values())] = True
    torso = model.body("torso").id
    nominal_z = ctrl.com_height
    start_com = ctrl.measure_com(data.qpos, data.qvel)[0]

    fell, fall_time, fall_reason = False, None, None
    margins, ik_us, ik_res = [], [], []
    physics_s = control_s = 0.0
    setup_s = None  # wall time until the end of the first tick (model, controller, first kernel calls)
    tick = 0
    sensed = None
    for tick in range(n_ticks):
        if tick == 1:
            setup_s = time.perf_counter() - wall_start
        t = tick * dt_control
        c0 = time.perf_counter()
        if tick % ticks_per_sample == 0:
            k = tick // ticks_per_sample
            for m in np.flatnonzero(pg.timeline.touchdown == k):
                if m >= 2 and m not in ctrl.landed_pose:  # (an early touchdown already landed it)
                    ctrl.land(int(m), sole_pose_in_world(data, SOLE_FRAMES[pg.steps[m].side]), t)
        if tick % replan_ticks == 0:
            if sensed is not None:  # the soles as measured at the end of the previous tick
                ctrl.relocalise_supports(t, sensed.force_by_side, {s: sole_pose_in_world(data, f) for s, f in SOLE_FRAMES.items()})
            com, com_vel = ctrl.measure_com(data.qpos, data.qvel)
            plan = ctrl.replan(t, com, com_vel)
            if ctrl.consecutive_failures >= 3:
                fell, fall_time = True, t
                fall_reason = f"MPC solver failed {ctrl.consecutive_failures} times in a row ({plan.solution.status})"
                break
        out = ctrl.control(t, data.subtree_com[1])
        data.ctrl[:] = out.actuator_targets
        ik_us.append(out.ik_us)
        ik_res.append(out.ik_residual)
        c1 = time.perf_counter()
        pushed = any(p.start < t + dt_control and p.end > t for p in pushes)
        if pushed or ramp_per_step is not None:
            for sub in range(substeps):  # set the commands (and the forces of a push) physics step by physics step
                if ramp_per_step is not None:
                    data.ctrl[:] = out.actuator_targets + (sub * ramp_per_step) * out.joint_velocities
                if pushed:
                    ts = t + sub * model.opt.timestep
                    data.xfrc_applied[:] = 0.0
                    for p, body in zip(pushes, push_bodies):
                        if p.active(ts):
                            data.xfrc_applied[body, :3] += p.force_in_world
                mujoco.mj_step(model, data)
            data.xfrc_applied[:] = 0.0
        else:
            mujoco.mj_step(model, data, substeps)
        c2 = time.perf_counter()
        control_s += c1 - c0
        physics_s += c2 - c1
        sensed = sense_soles(model, data, sole_geoms)
        zmp, margin = sensed.zmp, sensed.margin
        early = ctrl.early_touchdown(t + dt_control, sensed.force_by_side)
        if early is not None:
            ctrl.land(early, sole_pose_in_world(data, SOLE_FRAMES[pg.steps[early].side]), t + dt_control, early=True)
        if margin is not None:
            margins.append(margin)
            if recorder is not None and tick % ticks_per_sample == 0:
                recorder.support_polygon((tick + 1) * dt_control, sensed.hull)
        com_z = float(data.subtree_com[1][2])
        reason = _fall(model, data, scenario, floor, soles, torso, com_z, nominal_z)
        if recorder is not None:
            recorder.tick((tick + 1) * dt_control, data, ctrl, out, zmp, margin)
            for p, body in zip(pushes, push_bodies):
                if p.active(t) or p.active(t - dt_control):
                    recorder.push(t, data.xipos[body].copy(), p.force_in_world if p.active(t) else None)
        if reason is not None:
            fell, fall_time, fall_reason = True, (tick + 1) * dt_control, reason
            break

    sim_time = (tick + 1) * dt_control
    wall = time.perf_counter() - wall_start
    loop_rtf = (sim_time - dt_control) / (wall - setup_s) if setup_s is not None and wall > setup_s else None
    done_sample = int(np.floor(sim_time / T + 1e-9))
    records = footstep_records(pg, done_sample, ctrl.touchdown_pose, ctrl.origin[:2], ctrl.landed_time, ctrl.landed_pose)
    max_dev, final_dev = foot_deviations(records)
    end_com = ctrl.measure_com(data.qpos, data.qvel)[0]
    ik_stats = TimingStats.from_samples(ik_us, 0)
    result = RunResult(
        scenario=scenario.name,
        formulation=formulation,
        plant="mujoco",
        fell=fell,
        fall_time=fall_time,
        fall_reason=fall_reason,
        sim_time=sim_time,
        footsteps=records,
        max_foot_deviation=max_dev,
        final_foot_deviation=final_dev,
        mpc=TimingStats.from_samples(ctrl.mpc_us, ctrl.failures),
        wall_time=wall,
        distance=float(np.linalg.norm(end_com[:2] - start_com[:2])),
        zmp_margin_min=float(min(margins)) if margins else None,
        ik={"solve_us_median": ik_stats.solve_us_median, "solve_us_p99": ik_stats.solve_us_p99,
            "solves": ik_stats.solves, "residual_max": float(max(ik_res)) if ik_res else 0.0},
        realtime_factor=sim_time / wall if wall > 0 else None,
        pushes=[p.to_dict() for p in pushes],
        expected=scenario.expect.get(formulation),
        timing={"physics_s": physics_s, "control_s": control_s, "mpc_s": sum(ctrl.mpc_us) * 1e-6,
                "ik_s": sum(ik_us) * 1e-6, "setup_s": wall if setup_s is None else setup_s,
                "loop_realtime_factor": loop_rtf},
    )
    if recorder is not None:
        recorder.finish(result)
    return result
