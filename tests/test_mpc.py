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
    real = module._call_solve_fixed  # what the pattern generator calls (walksim._aot)
    monkeypatch.setattr(module, "_call_solve_fixed", lambda *args: (*real(*args)[:5], False))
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


def _ff_windows(double_support, yaw_per_step):
    """The windows of a plan that start in an F-F double support (the timeline's double supports,
    both feet landed), with ``double_support``."""
    pg = PatternGenerator(Lipm(), MpcParams(double_support=double_support), Gains("fixed"),
                          Gait(step_length=0.04, yaw_per_step=yaw_per_step, n_steps=6))
    return [w for w in (pg.window(k) for k in range(pg.timeline.duration_samples)) if len(w.ff_rows) or w.ff.any()]


@pytest.mark.parametrize("yaw_per_step", [0.0, 0.2, -0.35])
def test_ff_hull_is_the_convex_hull_of_both_boxes_and_contains_the_swept_box(yaw_per_step):
    """double_support = "hull": every corner of both feet's ZMP boxes satisfies each row of the
    polygon, each row passes through two corners (so the polygon is their convex hull), and every
    vertex of the swept box (the first box, tightened, swept by theta in [0, theta_max]) of the
    same window lies in it (1e-12 m), straight and turning by 0.2 and 0.35 rad per step."""
    params = MpcParams()
    pg = PatternGenerator(Lipm(), params, Gains("fixed"), Gait(step_length=0.04, yaw_per_step=yaw_per_step, n_steps=6))
    hull_windows = _ff_windows("hull", yaw_per_step)
    assert hull_windows
    for w in hull_windows:
        swept = pg.window(w.k)  # side by side feet: ff False, the box itself swept
        for n in np.unique(w.ff_rows[:, 0]).astype(int):
            rows = w.ff_rows[w.ff_rows[:, 0] == n]
            _, i, _ = pg.timeline.phase(w.k + 1 + n)
            corners = np.vstack([_corners(pg.planned[m], pg.table.yaw[m], pg.table.box[m]) for m in (i, i + 1)])
            gap = rows[:, 1:3] @ corners.T - rows[:, 3:]  # (rows, corners), <= 0 inside
            assert gap.max() < 1e-12
            assert np.all(np.sum(np.abs(gap) < 1e-12, axis=1) >= 2)
            lo, hi = swept.lo[n], swept.hi[n]
            box = np.array([lo[0], hi[0], lo[1], hi[1]])
            vertices = np.vstack([_corners(swept.centre[n] + t * swept.ff_dir[n], swept.yaw[n], box)
                                  for t in (0.0, swept.theta_max)])
            assert (rows[:, 1:3] @ vertices.T - rows[:, 3:]).max() < 1e-12, (w.k, n)


def _corners(position, yaw, box):
    x0, x1, y0, y1 = box
    c, s = np.cos(yaw), np.sin(yaw)
    return position + np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]) @ np.array([[c, s], [-s, c]])


def test_ff_two_theta_rows_are_the_intersection_of_the_two_moving_boxes():
    """double_support = "two_theta": a point satisfies the rows of an F-F sample exactly when some
    theta_1, theta_2 in [0, 1] put it in box i moved by theta_1 (F_{i+1} - F_i) and in box i + 1
    moved by -theta_2 (F_{i+1} - F_i) (III-B.1), checked on 4000 random points per sample against
    the intervals of theta each box allows (the points within 1e-12 m of the border skipped)."""
    rng = np.random.default_rng(0)
    pg = PatternGenerator(Lipm(), MpcParams(double_support="two_theta"), Gains("fixed"),
                          Gait(step_length=0.04, yaw_per_step=0.3, n_steps=6))
    checked = 0
    for w in _ff_windows("two_theta", 0.3):
        for n in np.unique(w.ff_rows[:, 0]).astype(int):
            rows = w.ff_rows[w.ff_rows[:, 0] == n]
            _, i, _ = pg.timeline.phase(w.k + 1 + n)
            d = pg.planned[i + 1] - pg.planned[i]
            points = pg.planned[i] + rng.uniform(-0.08, 0.08, (4000, 2)) + rng.uniform(0, 1, (4000, 1)) * d
            slack = (rows[:, 1:3] @ points.T - rows[:, 3:]).max(axis=0)
            inside_rows = slack <= 0
            inside = np.ones(len(points), dtype=bool)
            for m, sign in ((i, 1.0), (i + 1, -1.0)):  # z - F_m - sign theta d in box m, theta in [0, 1]
                c, s = np.cos(pg.table.yaw[m]), np.sin(pg.table.yaw[m])
                R_T = np.array([[c, s], [-s, c]])
                q = (points - pg.planned[m]) @ R_T.T
                dq = sign * (R_T @ d)
                lo_t, hi_t = np.zeros(len(points)), np.ones(len(points))
                box = pg.table.box[m]
                for a, (b0, b1) in enumerate(((box[0], box[1]), (box[2], box[3]))):
                    if abs(dq[a]) < 1e-15:
                        ok = (q[:, a] >= b0) & (q[:, a] <= b1)
                        hi_t = np.where(ok, hi_t, -1.0)
                        continue
                    t0, t1 = (q[:, a] - b1) / dq[a], (q[:, a] - b0) / dq[a]
                    lo_t, hi_t = np.maximum(lo_t, np.minimum(t0, t1)), np.minimum(hi_t, np.maximum(t0, t1))
                inside &= lo_t <= hi_t
            clear = np.abs(slack) > 1e-12
            assert np.array_equal(inside_rows[clear], inside[clear])
            assert inside[clear].any() and not inside[clear].all()
            checked += 1
    assert checked > 0


@pytest.mark.parametrize("double_support", ["hull", "two_theta"])
@pytest.mark.parametrize("formulation", ["fixed", "l2", "l1", "linf"])
def test_ff_polygons_give_kkt_exact_feasible_plans(double_support, formulation):
    """double_support "hull" and "two_theta": every solve of a pushed, turning walk satisfies the
    KKT conditions of its QP (1e-6, scaled) and its ZMP stays in its regions (F-F polygons
    included) at every sample of the window (1e-9 m); ``fixed`` is then solved with general
    constraints wherever a window has an F-F polygon."""
    lipm = Lipm()
    pg = PatternGenerator(lipm, MpcParams(double_support=double_support), Gains.paper(formulation),
                          Gait(n_steps=8, yaw_per_step=0.2))
    impulse = PAPER_PUSH if formulation != "fixed" else 0.1
    plant = LipmPlant(lipm, 5.3, [Push(np.array([0.0, impulse / 0.1, 0.0]), 0.5, 0.1)])
    polygons = 0
    for k in range(pg.timeline.duration_samples + 10):
        plan = pg.plan(k, plant.state)
        assert plan.found and not plan.solution.retried, (k, plan.solution.status)
        res = kkt_residual(plan.qp, plan.solution)
        assert res["stationarity"] < 1e-6 and res["primal"] < 1e-9 and res["complementarity"] < 1e-6, (k, res)
        dF = (plan.qp.dF_map @ plan.solution.x).reshape(-1, 2)
        assert zmp_violation(plan.window, plan.zmp, dF) < 1e-9, k
        if len(plan.window.ff_rows):
            polygons += 1
            assert len(plan.qp.C) > 0 and plan.solution.status == "SOLVED"
        plant.integrate(k * lipm.T, plan.jerks[0])
    assert polygons > 0


def _kkt_exact_pushed_walk(gains):
    """The paper's pushed walk (8 steps, ``PAPER_PUSH`` in the first right single support) on the
    LIPM plant with ``gains``: yields (pattern generator, plan) at every sample, each plan found
    and satisfying the KKT conditions (1e-6, scaled; primal 1e-9)."""
    lipm = Lipm()
    pg = PatternGenerator(lipm, MpcParams(), gains, Gait(n_steps=8))
    plant = LipmPlant(lipm, 5.3, [Push(np.array([0.0, PAPER_PUSH / 0.1, 0.0]), 0.5, 0.1)])
    for k in range(pg.timeline.duration_samples + 10):
        plan = pg.plan(k, plant.state)
        assert plan.found, k
        res = kkt_residual(plan.qp, plan.solution)
        assert res["stationarity"] < 1e-6 and res["primal"] < 1e-9 and res["complementarity"] < 1e-6, (k, res)
        yield pg, plan
        plant.integrate(k * lipm.T, plan.jerks[0])


def test_linf_with_more_directions_is_kkt_exact_and_moves_feet_along_them():
    """(21) with eight directions in S: every solve of the paper's pushed walk satisfies the KKT
    conditions (1e-6, scaled), dF_j = S dV_j, the ZMP stays in its boxes (1e-9 m), and the push
    moves steps. (They need not return to their reference at the paper's xi = 4000: the penalty
    min max |dV| over S dV = dF is weaker with more directions, its dual norm larger, and so is
    the xi that makes it exact; see ``xi_bound``.)"""
    angles = np.arange(8) * np.pi / 4
    gains = Gains("linf", mu=1000.0, xi=4000.0, nu=0.001, directions=np.vstack([np.cos(angles), np.sin(angles)]))
    for pg, plan in _kkt_exact_pushed_walk(gains):
        N, m_v = pg.lipm.N, len(plan.window.variable_steps)
        dV = plan.solution.x[2 * N : 2 * N + 8 * m_v].reshape(-1, 8)
        dF = (plan.qp.dF_map @ plan.solution.x).reshape(-1, 2)
        np.testing.assert_allclose(dF, dV @ gains.directions.T, atol=1e-15)
        assert zmp_violation(plan.window, plan.zmp, dF) < 1e-9, plan.k
    assert np.linalg.norm(pg.planned - pg.reference, axis=1).max() > 0.01


def test_linf_per_direction_bounds_each_direction_by_its_own_w():
    """(21) with one w per direction of S (``Gains.per_direction``): every solve of the paper's
    pushed walk satisfies the KKT conditions (1e-6, scaled) and keeps the ZMP in its boxes (1e-9 m);
    each w_b is the largest |dV_jb| along its direction (to the solver's row tolerance, 1e-9 m:
    xi > 0 prices any slack), and the push moves steps."""
    for pg, plan in _kkt_exact_pushed_walk(Gains("linf", mu=1000.0, xi=4000.0, nu=0.001, per_direction=True)):
        N, m_v = pg.lipm.N, len(plan.window.variable_steps)
        if m_v:
            assert plan.qp.n == 2 * N + 2 * m_v + 2
            dV = plan.solution.x[2 * N : 2 * N + 2 * m_v].reshape(-1, 2)
            np.testing.assert_allclose(plan.solution.x[2 * N + 2 * m_v :], np.abs(dV).max(axis=0), atol=1e-9)
            dF = (plan.qp.dF_map @ plan.solution.x).reshape(-1, 2)
            assert zmp_violation(plan.window, plan.zmp, dF) < 1e-9, plan.k
    assert np.linalg.norm(pg.planned - pg.reference, axis=1).max() > 0.01


def test_linf_directions_must_span_the_plane():
    """Gains("linf") takes S = I by default and refuses fewer than two directions, non-unit ones,
    or directions that do not span the plane."""
    from walksim.errors import ConfigError

    np.testing.assert_array_equal(Gains("linf").directions, np.eye(2))
    for bad in (np.array([[1.0], [0.0]]), np.array([[1.0, -1.0], [0.0, 0.0]]), np.array([[2.0, 0.0], [0.0, 1.0]])):
        with pytest.raises(ConfigError, match="linf"):
            Gains("linf", directions=bad)


def _eight():
    angles = np.arange(8) * np.pi / 4
    return np.vstack([np.cos(angles), np.sin(angles)])


@pytest.mark.parametrize("gains", [Gains.paper("l1"), Gains.paper("linf"), Gains("l1", mu=1000.0, xi=4000.0, directions=_eight()),
                                   Gains("linf", mu=1000.0, xi=4000.0, nu=0.001, directions=_eight()),
                                   Gains("linf", mu=1000.0, xi=4000.0, nu=0.001, per_direction=True),
                                   Gains("linf", mu=1000.0, xi=4000.0, nu=0.001, directions=_eight(), per_direction=True)],
                         ids=["l1", "linf", "l1_eight", "linf_eight", "linf_per_direction", "linf_eight_per_direction"])
def test_xi_bound_is_where_the_penalty_becomes_exact(gains):
    """Sec. V-E: at windows of a pushed walk, (20) or (21) with xi 1 % above the bound computed
    from the fixed-feet QP's multipliers keeps every step on its reference (1e-8 m: with eight
    directions (21) is degenerate at dV = 0, every row -w <= dV_e <= w active, and the active-set
    solver stops with w ~ 1e-9, its row tolerance, and dF a few times that), and 1 % below it
    moves some step by more than 1e-6 m (the bound is exact, not only sufficient)."""
    from dataclasses import replace

    from walksim.planning.mpc.qp import build_qp

    lipm = Lipm()
    pg = PatternGenerator(lipm, MpcParams(), gains, Gait(n_steps=8), xi_bound=True)
    plant = LipmPlant(lipm, 5.3, [Push(np.array([0.0, 0.3 / 0.1, 0.0]), 0.5, 0.1)])
    solver, checked = Solver(), 0
    for k in range(pg.timeline.duration_samples):
        plan = pg.plan(k, plant.state)
        bound = plan.xi_bound
        if k % 3 == 0 and 0 < bound < np.inf:
            for factor, moves in ((1.01, False), (0.99, True)):
                qp = build_qp(plan.window, pg.objective, plant.state, replace(gains, xi=factor * bound))
                sol = solver.solve(qp)
                assert sol.found
                moved = np.abs(qp.dF_map @ sol.x).max()
                assert (moved > 1e-6) if moves else (moved < 1e-8), (k, factor, moved)
            checked += 1
        plant.integrate(k * lipm.T, plan.jerks[0])
    assert checked > 10


def test_equal_parameters_share_one_objective_per_process():
    """Pattern generators of equal parameters (to the bit) use the same ``Objective`` objects, so
    its matrices are computed once per process; other parameters, or a -0.0 where 0.0 was, get
    their own, and a plan from a shared objective equals one from a fresh ``Objective``."""
    from dataclasses import replace

    from walksim.planning.mpc.objective import Objective, shared_objective

    lipm, params = Lipm(), MpcParams()
    a = PatternGenerator(lipm, params, Gains("fixed"), Gait())
    b = PatternGenerator(Lipm(), MpcParams(), Gains("l1"), Gait())
    assert a.objective is b.objective and a.objective_for(0.06) is b.objective_for(0.06)
    assert shared_objective(replace(lipm, com_height=lipm.com_height * 1.01), params) is not a.objective
    assert shared_objective(lipm, replace(params, com_velocity_ref=(-0.0, 0.0))) is not a.objective
    state = np.array([[0.0, 0.01], [0.1, 0.0], [0.0, 0.0]])
    shared = a.plan(0, state, 0.06, feet_fixed=True)
    fresh = PatternGenerator(lipm, params, Gains("fixed"), Gait())
    fresh._objectives = {lipm.T: Objective(lipm, params)}  # (the objective of a process that never shared one)
    fresh._objective_of = {0.06: Objective(replace(lipm, first_period=0.06), params)}
    alone = fresh.plan(0, state, 0.06, feet_fixed=True)
    assert shared.zmp.tobytes() == alone.zmp.tobytes() and shared.jerks.tobytes() == alone.jerks.tobytes()
