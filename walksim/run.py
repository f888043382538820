"""One scenario end to end, on the ideal LIPM plant or on the MuJoCo robot, into a RunResult."""

from __future__ import annotations

import time
from dataclasses import asdict

import numpy as np

from .footsteps import rotation
from .lipm_plant import LipmPlant
from .mpc.params import FORMULATIONS
from .pattern_generator import PatternGenerator
from .result import FootstepRecord, RunResult, TimingStats, XiBoundStats
from .scenario import Scenario

MAX_CONSECUTIVE_FAILURES = 3


def distance_to_box(point: np.ndarray, centre: np.ndarray, yaw: float, box: np.ndarray) -> float:
    """Distance [m] from a point (2,) to a foot box (x_min, x_max, y_min, y_max) placed at
    ``centre`` with ``yaw``; 0 inside."""
    local = rotation(yaw).T @ (point - centre)
    out = np.maximum(np.maximum(box[[0, 2]] - local, local - box[[1, 3]]), 0.0)
    return float(np.linalg.norm(out))


def footstep_records(pg: PatternGenerator, landed_upto: int, actual: dict[int, np.ndarray] | None = None,
                     origin: np.ndarray = np.zeros(2), touchdown_times: dict[int, float] | None = None,
                     supported: dict[int, np.ndarray] | None = None) -> list[FootstepRecord]:
    """Records of the steps (index >= 2) that landed by sample ``landed_upto``, in the world.

    Args:
        actual: step -> measured (x, y, yaw) in the world; None on the ideal plant, where a step
            lands where it was planned.
        origin: (2,) the plan frame's origin in the world [m].
        touchdown_times: step -> measured touch-down time [s] (default: the timeline's).
        supported: step -> (x, y, yaw) in the world where its sole was last measured while it
            supported the robot (default: where it landed).
    """
    T = pg.lipm.T
    records = []
    for m, step in enumerate(pg.steps):
        if m < 2 or pg.timeline.touchdown[m] > landed_upto or (actual is not None and m not in actual):
            continue
        ref = [*map(float, step.position_in_world + origin), float(step.yaw)]
        planned = [*map(float, pg.planned_at_touchdown.get(m, pg.planned[m]) + origin), float(step.yaw)]
        act = planned if actual is None else [float(v) for v in actual[m][:3]]
        scheduled = float(pg.timeline.touchdown[m] * T)
        touched = (touchdown_times or {}).get(m, scheduled)
        slid = 0.0 if supported is None or m not in supported else float(np.hypot(*(supported[m][:2] - np.asarray(act[:2]))))
        records.append(FootstepRecord(m, step.side, ref, planned, act, touched, scheduled, slid))
    return records


def foot_deviations(records: list[FootstepRecord]) -> tuple[float, float]:
    """(max, final) planar distance between planned and reference over the landed steps [m]."""
    devs = [float(np.hypot(r.planned[0] - r.reference[0], r.planned[1] - r.reference[1])) for r in records]
    return (max(devs), devs[-1]) if devs else (0.0, 0.0)


def run_scenario(scenario: Scenario, formulation: str, push: bool = True, recorder=None) -> RunResult:
    """Run ``scenario`` with ``formulation`` on its plant; ``push=False`` drops the pushes."""
    if formulation not in FORMULATIONS:
        raise ValueError(f"unknown formulation {formulation!r}; valid: {FORMULATIONS}")
    if scenario.plant == "lipm":
        return run_lipm(scenario, formulation, push)
    from .closed_loop import run_mujoco

    return run_mujoco(scenario, formulation, push, recorder)


def run_lipm(scenario: Scenario, formulation: str, push: bool = True, on_sample=None) -> RunResult:
    """The receding horizon on the ideal plant: the LIPM integrates the first jerk of each plan.

    ``on_sample(pg, plan, state)``, if given, is called after every plan with the pattern
    generator and the CoM state (3, 2) the plan was made from (figures, tests).
    """
    start_wall = time.perf_counter()
    lipm = scenario.lipm
    pushes = scenario.pushes if push else []
    gains = scenario.gains[formulation]
    pg = PatternGenerator(lipm, scenario.mpc, gains, scenario.gait, xi_bound=True)  # l1, linf only
    bounds, bound_us = [], []
    plant = LipmPlant(lipm, scenario.mass, pushes)
    n_samples = int(round(scenario.duration / lipm.T))
    times, failures, consecutive = [], 0, 0
    last_plan = None
    fell, fall_time, fall_reason = False, None, None
    start_com = plant.state[0].copy()
    k = 0
    for k in range(n_samples):
        plan = pg.plan(k, plant.state)
        if on_sample is not None:
            on_sample(pg, plan, plant.state.copy())
        times.append(plan.build_us + plan.solve_us)
        if plan.xi_bound is not None:
            bounds.append(plan.xi_bound)
            bound_us.append(plan.xi_bound_us)
        if plan.found:
            last_plan, consecutive = plan, 0
            jerk = plan.jerks[0]
        else:
            failures += 1
            consecutive += 1
            age = k - last_plan.k if last_plan is not None else lipm.N
            jerk = last_plan.jerks[age] if age < lipm.N else np.zeros(2)
            if consecutive >= MAX_CONSECUTIVE_FAILURES:
                fell, fall_time = True, k * lipm.T
                fall_reason = f"MPC solver failed {consecutive} times in a row ({plan.solution.status})"
                break
        plant.step(k * lipm.T, jerk)
        t = (k + 1) * lipm.T
        if not np.all(np.isfinite(plant.state)):
            fell, fall_time, fall_reason = True, t, "non-finite CoM state"
            break
        cp = plant.capture_point()
        gap = min(
            distance_to_box(cp, pg.planned[m], pg.steps[m].yaw, scenario.mpc.zmp_box(pg.steps[m].side))
            for m in pg.horizon_steps(k + 1)
        )
        if gap > scenario.fall.capture_point_margin:
            fell, fall_time = True, t
            fall_reason = (
                f"capture point {gap:.3f} m outside every foot of the horizon "
                f"(limit {scenario.fall.capture_point_margin:.3f} m): the CoM diverges"
            )
            break
    done = k + 1
    records = footstep_records(pg, done, None)
    max_dev, final_dev = foot_deviations(records)
    return RunResult(
        scenario=scenario.name,
        formulation=formulation,
        plant="lipm",
        fell=fell,
        fall_time=fall_time,
        fall_reason=fall_reason,
        sim_time=done * lipm.T,
        footsteps=records,
        max_foot_deviation=max_dev,
        final_foot_deviation=final_dev,
        mpc=TimingStats.from_samples(times, failures),
        wall_time=time.perf_counter() - start_wall,
        distance=float(np.linalg.norm(plant.state[0] - start_com)),
        pushes=[p.to_dict() for p in pushes],
        expected=scenario.expect.get(formulation),
        xi_bound=asdict(XiBoundStats.from_samples(gains.xi, bounds, bound_us)) if pg.computes_xi_bound else {},
    )
