"""The pattern generator's QPs: equivalence of formulations, KKT conditions, constraints."""

import numpy as np
import pytest

from walksim.planning.footsteps import Gait
from walksim.planning.lipm import Lipm
from walksim.plants.lipm_plant import LipmPlant
from walksim.plants.pushes import Push
from walksim.planning.mpc.params import Gains, MpcParams
from walksim.planning.mpc.qp import build_fixed, build_general
from walksim.qp.solve import Solver, kkt_residual
from walksim.planning.mpc.window import zmp_violation
from walksim.planning.pattern_generator import PatternGenerator

# Z-space and jerk-space optima agree to ~1e-7 m (cond(H) ~ 1e8); 1e-6 m leaves room.
Z_TOL = 1e-6


def _zmp(qp, sol):
    return (qp.Z_map @ sol.x + qp.Z_offset).reshape(-1, 2)


@pytest.mark.parametrize("seed", range(8))
def test_fixed_box_general_and_jerk_agree(seed):
    """With fixed feet, (16) in Q (own box solver, proxsuite, and the fused iteration with its
    dedicated solver), (15) in Z and the jerk
    reference (own active-set solver and proxsuite) reach the same ZMP optimum, on random states
    and yawed plans with double support (F-F: free theta in (16), the swept box in the others)."""
    rng = np.random.default_rng(seed)
    gait = Gait(step_length=0.04, yaw_per_step=float(rng.uniform(-0.25, 0.25)), n_steps=12)
    pg = PatternGenerator(Lipm(), MpcParams(), Gains("fixed"), gait)
    state = rng.normal(scale=[[0.01, 0.01], [0.05, 0.05], [0.3, 0.3]])
    k = int(rng.integers(0, pg.timeline.duration_samples))
    window = pg.window(k)
    own, proxsuite = Solver(), Solver(box_solver=False, backend="proxsuite")
    general = build_general(window, pg.objective, state, Gains("fixed"))
    jerk = build_general(window, pg.objective, state, Gains("fixed"), jerk=True)
    problems = {
        "box": (build_fixed(window, pg.objective, state), own),
        "box_proxsuite": (build_fixed(window, pg.objective, state), proxsuite),
        "general": (general, own),
        "general_proxsuite": (general, proxsuite),
        "jerk": (jerk, own),
        "jerk_proxsuite": (jerk, proxsuite),
    }
    zmps = {}
    for name, (qp, solver) in problems.items():
        sol = solver.solve(qp)
        assert sol.found and not sol.retried, name
        zmps[name] = _zmp(qp, sol)
    plan = pg.plan(k, state)  # (16) with the dedicated solver of mpc.fixedqp, in one compiled call
    assert plan.found
    zmps["fused"] = plan.zmp
    for name, z in zmps.items():
        np.testing.assert_allclose(z, zmps["jerk"], atol=Z_TOL, rtol=0, err_msg=name)


# The Z-space solvers resolve the ZMP to ~1e-8 m (Objective.cost_scale: a dual tolerance of
# 1e-12 at cond(H) ~ 1e8); two exact active-set solutions differ by round-off amplified by cond(H)
# (eps 2e-16 x 1e8 x |Z| ~ 0.1 m: ~2e-9 m).
EXACT_TOL = 1e-8


@pytest.mark.parametrize("yaw_per_step", [0.0, 0.2])
def test_fused_fixed_iteration_equals_the_three_calls(yaw_per_step):
    """A ``fixed`` plan is one compiled call (``mpc.fused``, with the solver of ``mpc.fixedqp``);
    along a pushed walk, straight and turning (F-F samples with a free theta included, some
    re-plans between two samples), its ZMP and jerks equal those of the window, (16) and the
    generic box solver called one by one and of the same problem in Z with general constraints
    (15) (1e-8 m; the generic box solver only to Z_TOL on F-F samples, where its Levenberg term on
    the singular Hessian costs it ~1e-7 m), its
    solution satisfies the KKT conditions of the rebuilt QP, and the rebuilt window and QP are
    those of the three calls."""
    lipm = Lipm()
    gait = Gait(step_length=0.04, yaw_per_step=yaw_per_step, n_steps=8)
    pg = PatternGenerator(lipm, MpcParams(), Gains("fixed"), gait)
    plant = LipmPlant(lipm, 5.3, [Push(np.array([0.0, 1.0, 0.0]), 0.5, 0.1)])
    solver, n_ff = Solver(), 0

    def check(k, first_period):
        objective = pg.objective_for(first_period)
        window = pg.window(k)
        qp = build_fixed(window, objective, plant.state)
        box = solver.solve(qp)
        general = build_general(window, objective, plant.state, Gains("fixed"))
        reference = solver.solve(general)
        plan = pg.plan(k, plant.state, first_period)
        assert plan.found and box.found and reference.found and plan.solution.status == "BOX_SOLVED", k
        np.testing.assert_allclose(plan.zmp, _zmp(general, reference), atol=EXACT_TOL, rtol=0, err_msg=str(k))
        np.testing.assert_allclose(plan.zmp, _zmp(qp, box), atol=Z_TOL if window.n_ff else EXACT_TOL, rtol=0)
        jerks = objective.jerks_from_zmp(plant.state, plan.zmp)
        # round-off amplified by P_zu^-1 (entries ~1 / T^3): 1e-9 of the largest jerk
        np.testing.assert_allclose(plan.jerks, jerks, atol=1e-9 * max(1.0, np.abs(jerks).max()), rtol=0)
        res = kkt_residual(plan.qp, plan.solution)
        assert res["stationarity"] < 1e-6 and res["primal"] < 1e-12 and res["complementarity"] < 1e-6, (k, res)
        np.testing.assert_array_equal(plan.qp.H, qp.H)  # the lazily rebuilt problem is the same
        np.testing.assert_array_equal(plan.window.samples, window.samples)
        return plan, window.n_ff

    for k in range(pg.timeline.duration_samples + 5):
        if k % 3 == 0:  # a re-plan 40 ms before the next sample
            check(k, 0.06)
        plan, ff = check(k, None)
        n_ff += ff
        plant.integrate(k * lipm.T, plan.jerks[0])
    assert n_ff > 0


def test_a_fused_iteration_that_does_not_converge_falls_back_and_says_so(monkeypatch):
    """If the fused iteration's solver reports no convergence, the plan comes from the generic
    solvers (the same optimum) and its solution is marked as retried, not passed off as first-try."""
    import walksim.planning.pattern_generator as module

    lipm = Lipm()
    pg = PatternGenerator(lipm, MpcParams(), Gains("fixed"), Gait(n_steps=4))
    state = np.array([[0.0, 0.01], [0.05, 0.0], [0.0, 0.0]])
    expected = pg.plan(10, state)
    real = module.solve_fixed
    monkeypatch.setattr(module, "solve_fixed", lambda *args: (*real(*args)[:5], False))
    pg2 = PatternGenerator(lipm, MpcParams(), Gains("fixed"), Gait(n_steps=4))
    plan = pg2.plan(10, state)
    assert plan.found and plan.solution.retried and not expected.solution.retried
    np.testing.assert_allclose(plan.zmp, expected.zmp, atol=EXACT_TOL, rtol=0)


PAPER_PUSH = 0.53  # [N s]: 5.3 N for 0.1 s on 5.3 kg, +y in the first right single support


def _walk(formulation, impulse=0.0, n_steps=8):
    """Receding horizon on the LIPM plant with the paper's gains and a +y push at t = 0.5 s."""
    lipm = Lipm()
    pg = PatternGenerator(lipm, MpcParams(), Gains.paper(formulation), Gait(n_steps=n_steps))
    plant = LipmPlant(lipm, 5.3, [Push(np.array([0.0, impulse / 0.1, 0.0]), 0.5, 0.1)])
    plans = []
    for k in range(pg.timeline.duration_samples + 10):
        plan = pg.plan(k, plant.state)
        assert plan.found, (formulation, k, plan.solution.status)
        plans.append(plan)
        plant.integrate(k * lipm.T, plan.jerks[0])
    return pg, plans


@pytest.mark.parametrize("formulation", ["fixed", "l2", "l1", "linf"])
def test_kkt_and_constraints_at_every_solve(formulation):
    """Every solve of a pushed walk satisfies the KKT conditions (1e-6, scaled) and its ZMP stays
    in its boxes at every sample of the window (1e-9 m)."""
    pg, plans = _walk(formulation, impulse=PAPER_PUSH if formulation != "fixed" else 0.1)
    for plan in plans:
        res = kkt_residual(plan.qp, plan.solution)
        assert res["stationarity"] < 1e-6 and res["primal"] < 1e-9 and res["complementarity"] < 1e-6, (plan.k, res)
        dF = (plan.qp.dF_map @ plan.solution.x).reshape(-1, 2)
        assert zmp_violation(plan.window, plan.zmp, dF) < 1e-9, plan.k


@pytest.mark.parametrize("formulation", ["l1", "linf"])
def test_exact_penalty_no_displacement_without_push(formulation):
    """l1 and linf: without a push the feet never leave their reference (1e-9 m)."""
    pg, _ = _walk(formulation)
    assert np.abs(pg.planned - pg.reference).max() < 1e-9


@pytest.mark.parametrize("formulation", ["l1", "linf"])
def test_exact_penalty_returns_to_reference_after_push(formulation):
    """l1 and linf: the paper's push displaces some steps, and the steps that land after the
    recovery are back on their reference (1e-6 m)."""
    pg, _ = _walk(formulation, impulse=PAPER_PUSH)
    dev = np.linalg.norm(pg.planned - pg.reference, axis=1)
    assert dev.max() > 0.01
    displaced = np.flatnonzero(dev > 1e-6)
    assert displaced.max() < len(dev) - 3  # the last steps are exact again
    assert np.all(dev[displaced.max() + 1 :] < 1e-6)


def test_l2_moves_feet_inwards_without_push():
    """l2 with mu = 2e6: even without a push the feet creep towards the inside (Sec. V-A)."""
    pg, _ = _walk("l2")
    dev = pg.planned - pg.reference
    lateral_in = [-np.sign(pg.reference[m, 1]) * dev[m, 1] for m in range(2, len(dev))]
    assert min(lateral_in) > 1e-5  # every later step moved inwards by more than 10 um
