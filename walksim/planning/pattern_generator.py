"""The receding-horizon pattern generator: one QP per sample, from the measured CoM state.

Footstep rule (stated in the README): a step that has landed is fixed where it landed; a step
still ahead keeps its reference and is displaced only by the QP (the displacement is always
measured from the reference, so that l1 / linf return exactly to it); the landing point of the
step in swing may change by at most ``max_swing_speed * T`` per axis per sample, and is frozen at
touch-down.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Callable

import numpy as np

from .._aot import compiled
from .footholds import Footholds
from .footsteps import Footstep, Gait, Timeline, reference_footsteps
from .lipm import Lipm
from .mpc.objective import Objective, shared_objective
from .mpc.params import Gains, MpcParams
from .mpc.fused import fused_inputs, shifted_start, solve_fixed
from .mpc.fused_variable import displaced, referenced, solve_variable, variable_inputs
from .mpc.screen import screen
from .mpc.qp import QP, build_fixed, build_qp
from ..qp.solve import Solution, Solver
from .mpc.window import StepTable, Window, build_window
from .mpc.xibound import xi_bound
from .timing import TimingBounds, TimingChoice, choose_timing

FIXED = Gains("fixed")

_call_solve_fixed = compiled(solve_fixed)
_call_solve_variable = compiled(solve_variable)
_call_screen = compiled(screen)
_call_displaced = compiled(displaced)
_call_referenced = compiled(referenced)
FUSED_FORMULATIONS = ("l2", "l1", "linf")


@dataclass
class Plan:
    """The result of one MPC iteration at sample k.

    Attributes:
        k: global sample index (time k T) of the state it was planned from.
        found: whether the QP was solved.
        zmp: (N, 2) planned ZMP z_{k+1..k+N} in the world [m] (NaN if not found).
        jerks: (N, 2) CoM jerks over the window [m/s^3].
        solution: the QP's solution.
        build_us, solve_us: time to build the window and QP, and to solve it [us] (a ``fixed``
            iteration, and an ``l2``, ``l1`` or ``linf`` one solved by the dual active-set solver,
            does all in one compiled call, counted in ``solve_us``).
        window, qp: the problem, for inspection (a compiled iteration builds them only when they
            are asked for, from the inputs it was solved with).
        xi_bound: for ``l1`` and ``linf`` with ``PatternGenerator(xi_bound=True)``, the least xi
            that keeps every step of this window on its reference (Sec. V-E, ``mpc.xibound``; inf
            if no xi can, NaN if the fixed-feet QP was not solved) [cost units]; else None.
        xi_bound_us: time to compute it [us] (not in ``build_us`` or ``solve_us``).
    """

    k: int
    found: bool
    zmp: np.ndarray
    jerks: np.ndarray
    solution: Solution
    build_us: float
    solve_us: float
    problem: Callable[[], tuple[Window, QP]] = field(repr=False, compare=False)
    xi_bound: float | None = None
    xi_bound_us: float = 0.0
    window_builder: Callable[[], Window] | None = field(default=None, repr=False, compare=False)

    @cached_property
    def _problem(self) -> tuple[Window, QP]:
        return self.problem()

    @cached_property
    def window(self) -> Window:
        """The window it was solved on (a ``fixed`` iteration's is built on first use, without
        its QP: a recording draws the window's ZMP boxes at every sample)."""
        return self.window_builder() if self.window_builder is not None else self._problem[0]

    @property
    def qp(self) -> QP:
        return self._problem[1]


class PatternGenerator:
    """Dimitrov-Paolillo-Wieber linear MPC over a reference gait.

    Args:
        lipm: the sampled pendulum (T, N, CoM height, g).
        params: weights and constraints shared by the formulations.
        gains: the formulation and its footstep penalty.
        gait: the reference gait.
        solver: the QP solver (default: walksim's own, proxsuite as backup).
        origin_in_world: (2,) where the plan frame's origin is in the world [m] (default: zero).
        xi_bound: for ``l1`` and ``linf``, compute the bound of Sec. V-E at every plan
            (``Plan.xi_bound``): one more fixed-feet QP per plan, about as long as the plan's own
            (scripts/bench_xi_bound.py), so off unless asked for.
        timing: with bounds, ``choose_timing`` may move the swing step's touch-down
            (``mpc.step_timing``, ``planning.timing``); None: the nominal timing throughout.

    The footsteps (reference, planned, landed) are kept by ``footholds``; ``planned`` and
    ``touchdown`` are its arrays, which the QPs read.
    """

    def __init__(self, lipm: Lipm, params: MpcParams, gains: Gains, gait: Gait, solver: Solver | None = None,
                 origin_in_world: np.ndarray | None = None, xi_bound: bool = False, timing: TimingBounds | None = None):
        self.lipm, self.params, self.gains, self.gait = lipm, params, gains, gait
        self.computes_xi_bound = xi_bound and gains.formulation in ("l1", "linf")
        self.steps: list[Footstep] = reference_footsteps(gait)
        self.timeline = Timeline.build(gait, len(self.steps), tail_samples=lipm.N)
        self.timing = timing
        self.timing_choices: list[TimingChoice] = []
        self.objective = shared_objective(lipm, params)
        self._objectives: dict[float, Objective] = {lipm.T: self.objective}  # by first period
        self._objective_of: dict[float | None, Objective] = {}  # objective_for's answers, by the period asked for
        self.solver = solver or Solver()
        self.table = StepTable.build(self.steps, params)
        self.footholds = Footholds(self.steps, self.table.reference, self.timeline, lipm.T, origin_in_world)
        self._last_x: np.ndarray | None = None
        self._last_k = 0
        self._fused_static: dict = {}  # by first period: see mpc.fused.fused_inputs
        self._variable_static: dict = {}  # by first period: see mpc.fused_variable.variable_inputs

    @property
    def planned(self) -> np.ndarray:
        """(n_steps, 2) where the plan has each step now, in the plan frame [m] (``footholds``)."""
        return self.footholds.planned

    @property
    def touchdown(self) -> np.ndarray:
        """(n_steps,) sample of each landing, earlier than the timeline's after an early touch-down."""
        return self.footholds.touchdown

    @property
    def reference(self) -> np.ndarray:
        """(n_steps, 2) reference footstep positions in the world [m]."""
        return self.table.reference

    def prepare(self, first_periods) -> None:
        """Build the objectives of these first periods [s] now, with the matrices the Z-space QPs use
        (about 1 ms each), so that the first re-plan at each of them does not pay for it."""
        for first_period in first_periods:
            self.objective_for(first_period).prepare()

    def objective_for(self, first_period: float | None) -> Objective:
        """The objective of a window whose first period lasts ``first_period`` seconds (None: T)."""
        objective = self._objective_of.get(first_period)  # (the re-plans ask for a few periods, many times)
        if objective is None:
            T1 = self.lipm.T if first_period is None else round(float(first_period), 9)
            if T1 not in self._objectives:
                self._objectives[T1] = shared_objective(replace(self.lipm, first_period=T1), self.params)
            objective = self._objective_of[first_period] = self._objectives[T1]
        return objective

    def window(self, k: int, swing_interval: float | None = None, feet_fixed: bool = False,
               swing_reach: float | None = None) -> Window:
        """The preview window at sample k with the current footstep plan.

        ``swing_interval`` [s] is the time since the previous plan (None: T): the landing point of
        the foot in swing may move by ``max_swing_speed`` times it. ``feet_fixed``: every step is
        fixed where the plan has it now (the formulation's footstep variables are not used).
        ``swing_reach`` [m]: how far sideways from the stance sole the swing leg can land (see
        ``mpc.window.build_window``; None: only the safety zone bounds it).
        """
        return self.window_at(k, swing_interval, feet_fixed, self.planned, self.touchdown, swing_reach)

    def window_at(self, k, swing_interval, feet_fixed, planned, touchdown, swing_reach=None,
                  timeline: Timeline | None = None) -> Window:
        """The window at sample k (``window``'s arguments), over ``timeline`` (None: the present one)."""
        return build_window(
            k, self.lipm.N, self.timeline if timeline is None else timeline, self.table, planned, self.params,
            self.gains.formulation != "fixed" and not feet_fixed, self.gait.step_width,
            self.lipm.T if swing_interval is None else swing_interval, touchdown, swing_reach,
        )

    def _warm_start(self, qp: QP, k: int) -> np.ndarray | None:
        """The previous solution shifted to sample k (box solver only; it clips to the bounds)."""
        if self._last_x is None or len(qp.C):
            return None
        shifted, usable = shifted_start(self._last_x, k - self._last_k, self.lipm.N, qp.n)
        return shifted if usable else None

    def choose_timing(self, k: int, t: float, state: np.ndarray, first_period: float | None = None,
                      swing_interval: float | None = None, swing_reach: float | None = None) -> TimingChoice | None:
        """With ``timing`` bounds: choose the swing step's touch-down at time t [s] (sample k) from
        the CoM state (3, 2) of the formulation's QP and re-time the plan to it (``planning.timing``);
        the choice is kept in ``timing_choices``. None without bounds, outside a single support,
        or once the swing sole has landed."""
        if self.timing is None:
            return None
        choice = choose_timing(self, k, t, state, first_period, swing_interval, swing_reach, self.timing)
        if choice is not None:
            self.timing_choices.append(choice)
        return choice

    def retime(self, support: int, shift: int, t: float, s_now: float, keep_later: bool = False) -> None:
        """Move the touch-down of step support + 1 (in swing) and of every later step by ``shift``
        samples (``keep_later``: of that step alone, ``Timeline.retimed``), the swing going on from
        fraction ``s_now`` at time t [s]; ``keep_later`` is for ``shift`` < 0 only."""
        self._retime_timeline(support, shift, keep_later)
        self.footholds.retime(self.timeline, support + 1, shift, t, s_now, keep_later)

    def reset_phase(self, step: int, k: int) -> int:
        """Step ``step``, landed early in sample k (``Footholds.touch_down`` first, so that its record
        keeps the schedule it landed against): the single support before it ends with sample k
        and every later phase, the closing step's included, moves earlier by the samples removed
        (``Timeline.retimed``). An early landing of the closing step itself resets nothing.
        Returns the shift [samples, <= 0]."""
        shift = k + 1 - int(self.timeline.touchdown[step])
        if shift >= 0 or step >= len(self.steps) - 1:
            return 0
        self._retime_timeline(step - 1, shift)
        self.footholds.shift_later(self.timeline, step, shift)
        return shift

    def _retime_timeline(self, support: int, shift: int, keep_later: bool = False) -> None:
        """The timeline with the single support on step ``support`` ``shift`` samples longer
        (``Timeline.retimed``), and the compiled iteration's inputs built again from it."""
        self.timeline = self.timeline.retimed(support, shift, keep_later)
        self._fused_static = {}  # they hold the timeline's arrays

    def horizon_steps(self, k: int) -> list[int]:
        """The steps in contact at some sample of k..k+N (support polygons the horizon offers)."""
        return self.timeline.horizon_steps(k, self.lipm.N)

    def plan(self, k: int, state: np.ndarray, first_period: float | None = None,
             swing_interval: float | None = None, feet_fixed: bool = False,
             swing_reach: float | None = None) -> Plan:
        """Solve the window at sample k from the CoM state (3, 2) (columns x, y).

        ``first_period`` [s], in (0, T]: the state is that of time (k + 1) T - first_period, i.e.
        re-planning between two samples (None: at sample k). ``swing_interval``: see ``window``.
        ``feet_fixed``: the ZMP and CoM plan of the fixed-feet QP (16) with every step where the
        plan has it now (it moves no step), whatever the formulation. ``swing_reach``: see ``window``.
        """
        start = time.perf_counter()
        objective = self.objective_for(first_period)
        fused_failed = False
        # The fused iteration knows only the swept F-F box; the F-F polygons have general constraints.
        if (feet_fixed or self.gains.formulation == "fixed") and self.solver.box_solver \
                and self.params.double_support == "swept":
            plan = self._plan_fixed(k, state, objective, start)
            if plan is not None:
                return plan
            fused_failed = True
        # Likewise the variable-feet QPs with the dual active-set solver; a failed solve is redone below.
        if not feet_fixed and self.gains.formulation in FUSED_FORMULATIONS \
                and self.solver.backend == "activeset" and self.params.double_support == "swept":
            plan = self._plan_variable(k, state, objective, start, swing_interval, swing_reach)
            if plan is not None:
                return plan
        window = self.window(k, swing_interval, feet_fixed, swing_reach)
        qp = build_qp(window, objective, state, FIXED if feet_fixed else self.gains)
        build_us = (time.perf_counter() - start) * 1e6
        solution = None if feet_fixed else self._screened(window, objective, qp)
        if solution is None:
            solution = self.solver.solve(qp, self._warm_start(qp, k))
        solution.retried |= fused_failed  # the fused iteration's solver did not converge
        self._last_k = k
        if solution.found:
            zmp = (qp.Z_map.dot(solution.x) + qp.Z_offset).reshape(-1, 2)  # (ndarray.dot: @'s BLAS call, at less cost)
            jerks = objective.jerks_from_zmp(state, zmp)
            dF = qp.dF_map.dot(solution.x).reshape(-1, 2)
            self.footholds.move(window.variable_steps, self.table.reference[window.variable_steps] + dF)
            self._last_x = solution.x
        else:
            zmp = jerks = np.full((self.lipm.N, 2), np.nan)
            self._last_x = None
        bound, bound_us = None, 0.0
        if self.computes_xi_bound and not feet_fixed:
            bound_start = time.perf_counter()
            bound = xi_bound(window, objective, state, self.gains, self.solver)
            bound_us = (time.perf_counter() - bound_start) * 1e6
        return Plan(k, solution.found, zmp, jerks, solution, build_us, solution.solve_us, lambda: (window, qp),
                    bound, bound_us)

    def _screened(self, window: Window, objective: Objective, qp: QP) -> Solution | None:
        """The solution of ``qp`` (l1, linf) from ``mpc.screen`` where Sec. V-E's bound keeps every
        step on its reference, as the compiled iteration finds it (the dual active-set backend, the
        swept double support); else None."""
        if self.gains.formulation not in ("l1", "linf") or self.solver.backend != "activeset" or len(window.ff_rows):
            return None
        start = time.perf_counter()
        n2 = 2 * window.N
        _, S, weights = self._variable_inputs(objective)
        screened, x, y, z, iterations = _call_screen(
            np.ascontiguousarray(qp.H[:n2, :n2]), np.ascontiguousarray(qp.g[:n2]), objective.factor, window.samples,
            window.coef, window.ff, window.swing, window.swing_box, window.zone_table, S, weights)
        if not screened:
            return None
        return Solution(True, x, y, z, "SCREENED", int(iterations), False, (time.perf_counter() - start) * 1e6)

    def _variable_inputs(self, objective: Objective) -> tuple:
        """``mpc.fused_variable.variable_inputs`` of this objective's first period (kept)."""
        variable = self._variable_static.get(objective.lipm.first_period)
        if variable is None:
            variable = variable_inputs(objective, self.gains)
            self._variable_static[objective.lipm.first_period] = variable
        return variable

    def _static(self, objective: Objective) -> tuple:
        """``mpc.fused.fused_inputs`` of this objective's first period (kept until a re-timing)."""
        static = self._fused_static.get(objective.lipm.first_period)
        if static is None:
            static = fused_inputs(self.lipm.N, self.timeline, self.table, self.params, self.gait.step_width, objective)
            self._fused_static[objective.lipm.first_period] = static
        return static

    def _plan_variable(self, k: int, state: np.ndarray, objective: Objective, start: float,
                       swing_interval: float | None, swing_reach: float | None) -> Plan | None:
        """``plan`` of the formulation's QP (l2, l1, linf) in one compiled call
        (``mpc.fused_variable``); None if the dual active-set solver did not solve it (``plan`` then
        builds and solves it again with the solver, which falls back to proxsuite)."""
        variable = self._variable_inputs(objective)
        # Kept for the rebuilt window: footholds replaces its arrays, never writes them in place.
        planned, touchdown, timeline = self.footholds.planned, self.footholds.touchdown, self.timeline
        state = np.ascontiguousarray(state, dtype=np.float64)
        swing_step = self.params.max_swing_speed * (self.lipm.T if swing_interval is None else swing_interval)
        x, y, z, iterations, ok, zmp, jerks, dF_map, steps, screened = _call_solve_variable(
            *self._static(objective), *variable, touchdown, planned, state, k, swing_step,
            np.nan if swing_reach is None else float(swing_reach))
        if not ok:
            return None
        self._last_k, self._last_x = k, x
        if len(steps):  # the steps' reference + dF (Footholds.displace's sums, in one compiled call)
            moved, exact = _call_referenced(self.footholds.planned, self.table.reference, steps) if screened else (None, False)
            if not exact:  # (a screened dF is a signed zero: the reference itself, but where it is zero)
                dF = dF_map.dot(x).reshape(-1, 2)  # numpy's BLAS, as plan's
                moved = _call_displaced(self.footholds.planned, self.table.reference, steps, dF)
            self.footholds.planned = moved
        elapsed = (time.perf_counter() - start) * 1e6
        state = state.copy()

        def problem() -> tuple[Window, QP]:
            window = self.window_at(k, swing_interval, False, planned, touchdown, swing_reach, timeline)
            return window, build_qp(window, objective, state, self.gains)

        solution = Solution(True, x, y, z, "SCREENED" if screened else "SOLVED", int(iterations), False, elapsed)
        plan = Plan(k, True, zmp, jerks, solution, 0.0, elapsed, problem)
        if self.computes_xi_bound:
            bound_start = time.perf_counter()
            plan.xi_bound = xi_bound(plan.window, objective, state, self.gains, self.solver)
            plan.xi_bound_us = (time.perf_counter() - bound_start) * 1e6
        return plan

    def _plan_fixed(self, k: int, state: np.ndarray, objective: Objective, start: float) -> Plan | None:
        """``plan`` of the fixed-feet QP (16) in one compiled call (``mpc.fused``); None if the box
        solver did not converge (``plan`` then solves the QP with the solver, which falls back to
        proxsuite)."""
        static = self._static(objective)
        last_x = self._last_x if self._last_x is not None else _EMPTY
        # Kept for the window built later: the arrays are replaced, never written in place.
        planned, touchdown, timeline = self.footholds.planned, self.footholds.touchdown, self.timeline
        x, z, zmp, jerks, iterations, ok = _call_solve_fixed(*static, touchdown, planned, state, last_x, k - self._last_k, k)
        elapsed = (time.perf_counter() - start) * 1e6
        if not ok:
            return None
        self._last_k, self._last_x = k, x
        state = state.copy()

        def window() -> Window:
            return self.window_at(k, None, True, planned, touchdown, timeline=timeline)

        def problem() -> tuple[Window, QP]:
            return plan.window, build_fixed(plan.window, objective, state)

        solution = Solution(True, x, _EMPTY, z, "BOX_SOLVED", int(iterations), False, elapsed)
        plan = Plan(k, True, zmp, jerks, solution, 0.0, elapsed, problem, window_builder=window)
        return plan


_EMPTY = np.zeros(0)
