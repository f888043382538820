"""The exact penalty of Sec. V-E as a first test (``mpc.screen``): where the bound keeps every step
on its reference, (20) and (21) are solved without their foot variables, and the answer is the
full QP's optimum with dV = 0 exactly; near the bound and below it the full QP decides."""

from dataclasses import replace

import numpy as np
import pytest

from walksim.planning.footsteps import Gait
from walksim.planning.lipm import Lipm
from walksim.planning.mpc.params import Gains, MpcParams
from walksim.planning.mpc.qp import build_qp
from walksim.planning.mpc.screen import MARGIN
from walksim.planning.pattern_generator import PatternGenerator
from walksim.plants.lipm_plant import LipmPlant
from walksim.plants.pushes import Push
from walksim.qp.solve import Solver, kkt_residual

EIGHT = np.vstack([np.cos(np.arange(8) * np.pi / 4), np.sin(np.arange(8) * np.pi / 4)])
GAINS = {
    "l1": Gains.paper("l1"),
    "linf": Gains.paper("linf"),
    "l1_eight": Gains("l1", mu=1000.0, xi=4000.0, directions=EIGHT),  # the swing box as rows
    "linf_per_direction": Gains("linf", mu=1000.0, xi=4000.0, nu=0.001, per_direction=True),
    "linf_eight": Gains("linf", mu=1000.0, xi=4000.0, nu=0.001, directions=EIGHT),
}


def _windows(gains, xi_bound=False):
    """(pattern generator, window, state, the full QP) at every sample of the paper's pushed walk
    on the ideal plant (turning a little, so that the boxes and zones are rotated)."""
    lipm = Lipm()
    pg = PatternGenerator(lipm, MpcParams(), gains, Gait(step_length=0.04, yaw_per_step=0.1, n_steps=8),
                          xi_bound=xi_bound)
    plant = LipmPlant(lipm, 5.3, [Push(np.array([0.0, 0.3 / 0.1, 0.0]), 0.5, 0.1)])
    for k in range(pg.timeline.duration_samples):
        plan = pg.plan(k, plant.state)
        window = plan.window
        yield pg, plan, window, plant.state.copy(), build_qp(window, pg.objective, plant.state, gains)
        plant.integrate(k * lipm.T, plan.jerks[0])


@pytest.mark.parametrize("name", list(GAINS))
def test_a_screened_window_is_the_full_qps_optimum_with_every_step_on_its_reference(name):
    """Each screened window: dF = 0 exactly, the full QP's KKT conditions hold (stationarity and
    complementarity to 1e-9 of the gradient's scale, feasibility to 1e-9), and the full QP solved
    by the dual active-set solver has the same ZMP (1e-9 relative) and moves no step by more than
    1e-8 m (its row tolerance leaves w and dV ~1e-9). Windows of both kinds occur (with eight
    directions and one w, (21)'s dual norm sums eight terms a step: few windows are screened)."""
    gains = GAINS[name]
    solver, screened, full = Solver(), 0, 0
    for pg, plan, window, state, qp in _windows(gains):
        solution = pg._screened(window, pg.objective, qp)
        if solution is None:
            full += 1
            continue
        screened += 1
        assert plan.solution.status == "SCREENED"  # the compiled iteration screened it too
        np.testing.assert_array_equal(plan.solution.x, solution.x)
        assert not (qp.dF_map @ solution.x).any()
        residual = kkt_residual(qp, solution)
        assert max(residual.values()) < 1e-9, residual
        reference = solver.solve(qp)
        n2 = 2 * window.N
        assert reference.found and reference.status == "SOLVED"
        scale = np.abs(reference.x[:n2]).max()
        assert np.abs(reference.x[:n2] - solution.x[:n2]).max() < 1e-9 * scale
        assert np.abs(qp.dF_map @ reference.x).max() < 1e-8
    assert screened >= 5 and full > 3, (screened, full)


@pytest.mark.parametrize("name", ["l1", "linf", "linf_per_direction"])
def test_the_full_qp_decides_near_and_below_the_bound(name):
    """At windows whose bound b (``xibound``, from the fixed-feet QP) is finite: with xi = 1.01 b,
    inside the screen's margin, and 0.99 b the window is not screened; with xi = 1.1 b it is."""
    gains, checked = GAINS[name], 0
    for pg, plan, window, state, qp in _windows(gains, xi_bound=True):
        bound = plan.xi_bound
        if not (0.0 < bound < np.inf):
            continue
        for factor, screened in ((0.99, False), (1.01, False), (1.1, True)):
            assert factor < MARGIN or factor > MARGIN * 1.01
            other = replace(gains, xi=factor * bound)
            probe = PatternGenerator(pg.lipm, pg.params, other, pg.gait)
            answer = probe._screened(window, pg.objective, build_qp(window, pg.objective, state, other))
            assert (answer is not None) == screened, (window.k, factor)
        checked += 1
    assert checked > 10


def test_l2_and_the_proxsuite_backend_are_never_screened():
    """l2 has no exact penalty; with the proxsuite backend every QP is proxsuite's."""
    for pg, plan, window, state, qp in _windows(Gains.paper("l2")):
        assert pg._screened(window, pg.objective, qp) is None and plan.solution.status != "SCREENED"
    for pg, plan, window, state, qp in _windows(Gains.paper("l1")):
        pg.solver = Solver(backend="proxsuite")
        assert pg._screened(window, pg.objective, qp) is None
