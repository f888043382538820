"""The one loop: a controller drives a plant, tick by tick, and observers see every tick.

Each tick at time t: the controller turns the measurement into a command; the plant applies it
until t + period (pushes included, which only the plant knows); a ``TickRecord`` of the tick goes
to every observer; the run ends at the scenario's duration, when the plant has fallen, or when
the controller's MPC has failed ``MAX_CONSECUTIVE_FAILURES`` re-plans in a row. The result is
built from the same records.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Any, Protocol

import numpy as np

from .errors import ScenarioError
from .plants.base import Command, Measurement, Plant, PlanSummary
from .planning.mpc.params import FORMULATIONS
from .result import RunResult, TimingStats, XiBoundStats, foot_deviations
from .scenario import Scenario

MAX_CONSECUTIVE_FAILURES = 3


class Controller(Protocol):
    """What ``simulate`` asks of a controller: its period [s] (a whole number of the plant's
    ``timestep``) and one command per measurement. Optionally ``footholds`` (a
    ``walksim.planning.footholds.Footholds``) for the result's footstep records."""

    period: float

    def step(self, measurement: Measurement) -> Command: ...


@dataclass
class TickRecord:
    """One tick, as observers see it.

    Attributes:
        index: the tick's number (0 first).
        start, time: the tick's start and end [s].
        measurement: what the controller measured at ``start``.
        command: what it commanded for the tick.
        after: the measurement at ``time``, after the plant applied the command.
        contact: the plant's contact state at ``time`` (``SoleSensing`` on the robot, else None).
        plant: the plant (observers may read what it offers them: body poses, pushes).
    """

    index: int
    start: float
    time: float
    measurement: Measurement
    command: Command
    after: Measurement
    contact: Any
    plant: Any

    @property
    def plan(self) -> PlanSummary | None:
        """What the controller planned at this tick (None for a controller without a plan)."""
        return self.command.plan


class Observer:
    """Sees a run: ``start`` once, ``tick`` after each tick, ``finish`` with the result. Each does
    nothing here; an observer overrides the ones it needs."""

    def start(self, scenario: Scenario, plant: Plant, controller: Controller) -> None:
        """Before the first tick."""

    def tick(self, record: TickRecord) -> None:
        """After each tick."""

    def finish(self, result: RunResult) -> None:
        """Once, with the run's result."""


def make_plant(scenario: Scenario, push: bool = True) -> Plant:
    """The scenario's plant (``scenario.plant``), with its pushes unless ``push`` is False."""
    pushes = scenario.pushes if push else []
    if scenario.plant == "lipm":
        from .plants.lipm_plant import LipmPlant

        return LipmPlant(scenario.lipm, scenario.mass, pushes, scenario.fall.capture_point_margin)
    from .plants.mujoco_plant import MujocoPlant
    from .plants.robot import Robot

    return MujocoPlant(Robot.load(scenario.model), pushes, scenario.fall, scenario.sim.velocity_feedforward,
                       scenario.sim.command_ramp)


def control_period(scenario: Scenario, timestep: float) -> float:
    """The robot's control period [s]: the whole number of plant steps nearest to
    1 / ``sim.control_rate``; ``lipm.T`` must be a whole number of such periods."""
    rate = scenario.sim.control_rate
    substeps = max(1, int(round((1.0 / rate) / timestep)))
    period = substeps * timestep
    T = scenario.lipm.T
    if abs(int(round(T / period)) * period - T) > 1e-9:
        raise ScenarioError(f"{scenario.path}: sim.control_rate: {rate} Hz gives a control period of {substeps} physics "
                            f"steps of {timestep} s, and lipm.T = {T} s must be a whole number of them")
    return period


def make_controller(scenario: Scenario, formulation: str, plant: Plant, measurement: Measurement) -> Controller:
    """The default controller of the scenario's plant, from its first measurement."""
    if scenario.plant == "lipm":
        from .control.ideal import IdealPlantController

        return IdealPlantController(scenario, formulation)
    from .control.controller import WalkingController

    return WalkingController(plant.robot, scenario, formulation, measurement, control_period(scenario, plant.timestep))


def simulate(scenario: Scenario, formulation: str = "l1", controller: Controller | None = None,
             observers: tuple[Observer, ...] | list[Observer] = (), push: bool = True) -> RunResult:
    """Run ``scenario`` on its plant with ``formulation``'s controller (or ``controller``: anything
    with a ``period`` and ``step(measurement) -> Command``); ``push=False`` drops the pushes."""
    own = controller is None
    if own and formulation not in FORMULATIONS:
        raise ValueError(f"unknown formulation {formulation!r}; valid: {FORMULATIONS}")
    wall_start = time.perf_counter()
    plant = make_plant(scenario, push)
    measurement = plant.reset()
    if controller is None:
        controller = make_controller(scenario, formulation, plant, measurement)
    for observer in observers:
        observer.start(scenario, plant, controller)
    period = controller.period
    n_ticks = int(round(scenario.duration / period))
    start_com = plant.com_in_world()
    fell, fall_time, fall_reason = False, None, None
    consecutive = failures = 0
    mpc_us, ik_us, ik_res, margins, bounds, bound_us = [], [], [], [], [], []
    physics_s = control_s = 0.0
    airborne = 0.0  # [s] neither sole on the floor
    has_soles = False
    setup_s = None  # wall time until the end of the first tick (model, controller, first kernel calls)
    tick = 0
    for tick in range(n_ticks):
        if tick == 1:
            setup_s = time.perf_counter() - wall_start
        t = tick * period
        c0 = time.perf_counter()
        command = controller.step(measurement)
        plan = command.plan
        if plan is not None and plan.replanned:
            mpc_us.append(plan.mpc_us)
            failures += plan.failures
            if plan.xi_bound is not None:
                bounds.append(plan.xi_bound)
                bound_us.append(plan.xi_bound_us)
            consecutive = 0 if plan.found else consecutive + 1
            if consecutive >= MAX_CONSECUTIVE_FAILURES:
                fell, fall_time = True, t
                fall_reason = f"MPC solver failed {consecutive} times in a row ({plan.status})"
                break
        if plan is not None and plan.ik_us is not None:
            ik_us.append(plan.ik_us)
            ik_res.append(plan.ik_residual)
        c1 = time.perf_counter()
        after = plant.step(command, (tick + 1) * period)
        c2 = time.perf_counter()
        control_s += c1 - c0
        physics_s += c2 - c1
        contact = plant.contact()
        if contact is not None:
            has_soles = True
            if contact.margin is not None:
                margins.append(contact.margin)
            for force in contact.force_by_side.values():  # (a loop: any() of a generator costs a microsecond)
                if force > 0.0:
                    break
            else:
                airborne += period
        reason = plant.fallen()
        if observers:  # (the record is for them alone)
            record = TickRecord(tick, t, (tick + 1) * period, measurement, command, after, contact, plant)
            for observer in observers:
                observer.tick(record)
        measurement = after
        if reason is not None:
            fell, fall_time, fall_reason = True, (tick + 1) * period, reason
            break

    sim_time = (tick + 1) * period
    wall = time.perf_counter() - wall_start
    loop_rtf = (sim_time - period) / (wall - setup_s) if setup_s is not None and wall > setup_s else None
    footholds = getattr(controller, "footholds", None)
    records = footholds.records(int(np.floor(sim_time / scenario.lipm.T + 1e-9))) if footholds is not None else []
    max_dev, final_dev = foot_deviations(records)
    end_com = plant.com_in_world()
    ik = {}
    if ik_us:
        stats = TimingStats.from_samples(ik_us, 0)
        ik = {"solve_us_median": stats.solve_us_median, "solve_us_p99": stats.solve_us_p99, "solves": stats.solves,
              "residual_max": float(max(ik_res))}
    result = RunResult(
        scenario=scenario.name,
        formulation=formulation if own else getattr(controller, "name", type(controller).__name__),
        plant=scenario.plant,
        fell=fell,
        fall_time=fall_time,
        fall_reason=fall_reason,
        sim_time=sim_time,
        footsteps=records,
        max_foot_deviation=max_dev,
        final_foot_deviation=final_dev,
        mpc=TimingStats.from_samples(mpc_us, failures),
        wall_time=wall,
        distance=float(np.linalg.norm(end_com[:2] - start_com[:2])),
        zmp_margin_min=float(min(margins)) if margins else None,
        ik=ik,
        realtime_factor=sim_time / wall if wall > 0 else None,
        pushes=[p.to_dict() for p in plant.pushes],
        expected=scenario.expect.get(formulation) if own else None,
        xi_bound=asdict(XiBoundStats.from_samples(scenario.gains[formulation].xi, bounds, bound_us)) if bounds else {},
        airborne_time=airborne if has_soles else None,
        timing={"physics_s": physics_s, "control_s": control_s, "mpc_s": sum(mpc_us) * 1e-6,
                "ik_s": sum(ik_us) * 1e-6, "setup_s": wall if setup_s is None else setup_s,
                "loop_realtime_factor": loop_rtf},
    )
    for observer in observers:
        observer.finish(result)
    return result
