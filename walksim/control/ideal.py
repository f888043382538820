"""The controller of the ideal LIPM plant: one MPC iteration per sample, its first jerk applied.

It measures the pendulum's whole state (``Measurement.com_state_in_world``). When a QP fails, the
last solved plan goes on (its jerk at the failed sample's age, zero past its horizon).
"""

from __future__ import annotations

import numpy as np

from ..planning.pattern_generator import Plan, PatternGenerator
from ..planning.timing import TimingBounds
from ..plants.base import Command, Measurement, PlanSummary
from ..scenario import Scenario


class IdealPlantController:
    """Receding horizon at the sampling period T, from the measured CoM state.

    Args:
        scenario: the pendulum, gait and MPC parameters.
        formulation: "fixed", "l2", "l1" or "linf".
    """

    def __init__(self, scenario: Scenario, formulation: str):
        self.lipm = scenario.lipm
        self.mpc = scenario.mpc
        self.period = self.lipm.T
        mpc = scenario.mpc
        timing = TimingBounds.of(mpc) if mpc.step_timing else None  # ideal feet
        self.pg = PatternGenerator(self.lipm, mpc, scenario.gains[formulation], scenario.gait, xi_bound=True,
                                   timing=timing)
        self.footholds = self.pg.footholds
        self.last_plan: Plan | None = None
        self._k = 0

    def step(self, measurement: Measurement) -> Command:
        """The plan at this sample from the measured state; its first jerk, and the feet it puts
        down over the horizon from the next sample (the ideal plant's fall criterion)."""
        k, self._k = self._k, self._k + 1
        pg = self.pg
        choice = pg.choose_timing(k, k * self.lipm.T, measurement.com_state_in_world)
        plan = pg.plan(k, measurement.com_state_in_world)
        if plan.found:
            self.last_plan = plan
            jerk = plan.jerks[0]
        else:
            age = k - self.last_plan.k if self.last_plan is not None else self.lipm.N
            jerk = self.last_plan.jerks[age] if age < self.lipm.N else np.zeros(2)
        feet = [(self.footholds.to_world(pg.planned[m]), pg.steps[m].yaw, self.mpc.zmp_box(pg.steps[m].side))
                for m in pg.horizon_steps(k + 1)]
        summary = PlanSummary(replanned=True, found=plan.found, status=plan.solution.status,
                              mpc_us=plan.build_us + plan.solve_us,
                              failures=int(not plan.found) + (0 if choice is None else choice.failures),
                              plan=plan, footholds=self.footholds, xi_bound=plan.xi_bound,
                              xi_bound_us=plan.xi_bound_us)
        return Command(com_jerk=jerk, footholds_in_world=feet, plan=summary)
