"""The variable-feet iteration in one compiled call (``mpc.fused_variable``) against the separate
calls (window, QP, ``Solver.solve``) it replaces: the same numbers to the bit, and the same fallback."""

import numpy as np
import pytest

import walksim.planning.pattern_generator as module
import walksim.qp.solve as solve_module
from walksim.planning.footsteps import Gait
from walksim.planning.lipm import Lipm, transition
from walksim.planning.mpc.params import Gains, MpcParams
from walksim.planning.pattern_generator import PatternGenerator
from walksim.plants.lipm_plant import LipmPlant
from walksim.plants.pushes import Push
from walksim.qp.activeset import QpSolution

PUSH = 0.53  # [N s], +y at 0.5 s: the paper's, which moves steps in every formulation

EIGHT = np.vstack([np.cos(np.arange(8) * np.pi / 4), np.sin(np.arange(8) * np.pi / 4)])
GAINS = {
    "l2": Gains.paper("l2"),
    "l1": Gains.paper("l1"),
    "linf": Gains.paper("linf"),
    "linf_eight": Gains("linf", mu=1000.0, xi=4000.0, nu=0.001, directions=EIGHT),  # swing box as rows
    "l1_eight": Gains("l1", mu=1000.0, xi=4000.0, directions=EIGHT),  # dF sums several terms
    "linf_per_direction": Gains("linf", mu=1000.0, xi=4000.0, nu=0.001, per_direction=True),  # one w per axis
    "linf_eight_per_direction": Gains("linf", mu=1000.0, xi=4000.0, nu=0.001, directions=EIGHT, per_direction=True),
}


def _separate(pg: PatternGenerator) -> PatternGenerator:
    """``pg`` with the compiled variable-feet iteration switched off: ``plan`` takes the separate calls."""
    pg._plan_variable = lambda *args, **kwargs: None
    return pg


def _pair(gains, yaw_per_step, xi_bound=False):
    lipm = Lipm()
    gait = Gait(step_length=0.04, yaw_per_step=yaw_per_step, n_steps=8)
    make = lambda: PatternGenerator(lipm, MpcParams(), gains, gait, xi_bound=xi_bound)  # noqa: E731
    return lipm, make(), _separate(make())


def _assert_same(plan, reference, pg, ref):
    assert plan.found and reference.found
    for name in ("zmp", "jerks"):
        np.testing.assert_array_equal(getattr(plan, name), getattr(reference, name), err_msg=name)
    for name in ("x", "y", "z"):
        np.testing.assert_array_equal(getattr(plan.solution, name), getattr(reference.solution, name), err_msg=name)
    assert (plan.solution.status, plan.solution.iterations, plan.solution.retried) == \
        (reference.solution.status, reference.solution.iterations, reference.solution.retried)
    np.testing.assert_array_equal(pg.planned, ref.planned)
    assert pg._last_k == ref._last_k
    np.testing.assert_array_equal(pg._last_x, ref._last_x)


def _check_pair(pg, ref, k, state, first_period, interval, reach, seen):
    """The formulation's plan and then the fixed-feet one (warm-started from it) of both: equal."""
    planned, touchdown = ref.planned, ref.touchdown  # replaced by a plan, never written in place
    plan = pg.plan(k, state, first_period, interval, swing_reach=reach)
    reference = ref.plan(k, state, first_period, interval, swing_reach=reach)
    _assert_same(plan, reference, pg, ref)
    window = reference.window
    np.testing.assert_array_equal(plan.window.samples, window.samples)
    np.testing.assert_array_equal(plan.window.zone_table, window.zone_table)
    for name in ("H", "g", "C", "l", "u", "lb", "ub", "dF_map"):
        np.testing.assert_array_equal(getattr(plan.qp, name), getattr(reference.qp, name), err_msg=name)
    seen["swing"] += window.swing >= 0
    seen["ds"] += bool(((window.coef > 0) & (window.coef < 1)).any())
    seen["ff"] += bool(window.ff.any())
    if reach is not None:
        loose = ref.window_at(k, interval, False, planned, touchdown, None)
        seen["reach"] += not np.array_equal(loose.zone_table, window.zone_table)
    fixed = pg.plan(k, state, first_period, interval, feet_fixed=True)
    _assert_same(fixed, ref.plan(k, state, first_period, interval, feet_fixed=True), pg, ref)
    return fixed


@pytest.mark.parametrize("yaw_per_step", [0.0, 0.2])
@pytest.mark.parametrize("name", list(GAINS))
def test_fused_variable_plan_equals_the_separate_calls(name, yaw_per_step):
    """Along a pushed walk (steps moved), straight and turning, with other swing intervals, a swing
    reach that binds and re-plans between samples (first periods 0.06 and 0.013 s, from the
    state of that time): the compiled iteration's ZMP, jerks, solution, multipliers and moved
    steps equal the separate calls' to the bit, and so do the fixed-feet plans that follow each
    (warm-started from it); the lazily rebuilt window and QP are those of the separate calls. The
    walk covers windows with a swing step, double supports, F-F starts and a tightened swing zone."""
    lipm, pg, ref = _pair(GAINS[name], yaw_per_step)
    plant = LipmPlant(lipm, 5.3, [Push(np.array([0.0, PUSH / 0.1, 0.0]), 0.5, 0.1)])
    seen = dict(swing=0, ds=0, ff=0, reach=0, between=0)
    for k in range(pg.timeline.duration_samples + 5):
        interval = (None, 0.05, 0.02)[k % 3]
        reach = (None, 0.11, 0.125, None)[k % 4]
        jerk = _check_pair(pg, ref, k, plant.state, None, interval, reach, seen).jerks[0]
        first_period = (None, 0.06, 0.013)[k % 3]
        if first_period is not None:  # the state at (k + 1) T - first_period, under this sample's jerk
            A, B = transition(lipm.T - first_period)
            _check_pair(pg, ref, k, A @ plant.state + np.outer(B, jerk), first_period, interval, reach, seen)
            seen["between"] += 1
        plant.integrate(k * lipm.T, jerk)
    assert np.abs(pg.planned - pg.reference).max() > 0.005
    assert min(seen.values()) > 0, seen


def test_fused_variable_plan_with_the_xi_bound_equals_the_separate_calls():
    """With ``xi_bound=True`` the bound is computed on the rebuilt window: the same as the separate calls'."""
    lipm, pg, ref = _pair(Gains.paper("l1"), 0.0, xi_bound=True)
    plant = LipmPlant(lipm, 5.3, [Push(np.array([0.0, PUSH / 0.1, 0.0]), 0.5, 0.1)])
    for k in range(40):
        plan, reference = pg.plan(k, plant.state), ref.plan(k, plant.state)
        _assert_same(plan, reference, pg, ref)
        assert plan.xi_bound == reference.xi_bound
        plant.integrate(k * lipm.T, plan.jerks[0])


def test_a_fused_variable_solve_that_fails_is_redone_by_the_separate_calls(monkeypatch):
    """If the compiled iteration's solve fails, ``plan`` builds and solves the QP again with the
    solver: its result is the separate calls' (not retried when the active-set solver then solves
    it). If that fails too, proxsuite solves it and the solution says retried, as before."""
    lipm, pg, ref = _pair(Gains.paper("l1"), 0.0)
    state = np.array([[0.0, 0.01], [0.05, 0.02], [0.0, 0.3]])
    real = module._call_solve_variable
    calls = []

    def failing(*args):
        calls.append(1)
        out = real(*args)
        return (*out[:4], False, *out[5:])

    monkeypatch.setattr(module, "_call_solve_variable", failing)
    plan, reference = pg.plan(10, state), ref.plan(10, state)
    assert calls and not plan.solution.retried
    _assert_same(plan, reference, pg, ref)

    def own_fails(H, g, *args, **kwargs):
        return QpSolution(np.full(len(g), np.nan), np.zeros(0), np.zeros(len(g)), 3, "MAX_ITER_REACHED")

    monkeypatch.setattr(solve_module, "solve_qp", own_fails)
    plan, reference = pg.plan(11, state), ref.plan(11, state)
    assert plan.solution.retried and plan.solution.status == "PROXQP_SOLVED"
    _assert_same(plan, reference, pg, ref)
