"""The controller's tick in one compiled call (``WalkingController.fused_tick``, ``JointCommand.tick``):
the same commands, to the bit, as the tick computed in Python around ``JointCommand.solve``; and the
re-plan's compiled states (``tick_kernels.replan_states``) and displaced steps (``fused_variable.displaced``)
against the numpy and Python they replace."""

import numpy as np
import pytest

from walksim import Observer, simulate
from walksim.resources import scenarios_dir
from walksim.scenario import load_scenario
from walksim.simulate import make_controller, make_plant

SCENARIOS = scenarios_dir()


class _Commands(Observer):
    """Every tick's command, as bytes (joint targets, velocities, torques, the CoM and ZMP targets,
    the IK's residual)."""

    def __init__(self):
        self.ticks = []

    def tick(self, record):
        c, plan = record.command, record.command.plan
        self.ticks.append((c.joint_targets.tobytes(), c.joint_velocities.tobytes(),
                           None if c.joint_torques is None else c.joint_torques.tobytes(),
                           plan.com_in_world.tobytes(), plan.zmp_in_world.tobytes(), plan.ik_residual))


def _commands(scenario, formulation, fused):
    plant = make_plant(scenario)
    controller = make_controller(scenario, formulation, plant, plant.reset())
    assert controller.fused_tick
    controller.fused_tick = fused
    commands = _Commands()
    result = simulate(scenario, formulation, controller=controller, observers=[commands])
    return commands.ticks, result


@pytest.mark.parametrize("name, formulation, sets", [
    ("push_lateral", "l1", ["duration=4.0"]),  # single and double supports, a push, a moved step
    ("walk_forward", "fixed", ["duration=2.0", "sim.load_feedforward=false"]),  # no loads
    ("walk_forward", "l2", ["duration=2.0", "sim.com_feedback=0.0"]),
])
def test_the_fused_tick_gives_the_python_ticks_commands(name, formulation, sets):
    scenario = load_scenario(SCENARIOS / f"{name}.toml", sets)
    fused, fused_result = _commands(scenario, formulation, True)
    python, python_result = _commands(scenario, formulation, False)
    assert len(fused) == len(python) > 100
    for k, (a, b) in enumerate(zip(fused, python)):
        assert a == b, f"tick {k}"
    assert [s.actual for s in fused_result.footsteps] == [s.actual for s in python_result.footsteps]


def test_a_swing_correction_keeps_the_python_tick():
    """The swing corrections move the swing sole's SE3: the tick stays in Python."""
    scenario = load_scenario(SCENARIOS / "walk_forward.toml", ["duration=0.1", "sim.swing_trunk_correction=\"full\""])
    plant = make_plant(scenario)
    assert not make_controller(scenario, "l1", plant, plant.reset()).fused_tick


def test_the_kernels_two_vector_dot_is_numpys():
    """``tick_kernels._dot2`` (the double support's shares) against ``ndarray.dot`` of two
    contiguous 2-vectors, on random ones: equal to round-off (to the bit with OpenBLAS on a core
    with fused multiply-adds, as ``_blas_dot6``)."""
    from walksim.control.tick_kernels import _dot2

    rng = np.random.default_rng(5)
    for _ in range(2000):
        a, b = rng.normal(size=2), rng.normal(size=2)
        np.testing.assert_allclose(_dot2(a[0], a[1], b[0], b[1]), a.dot(b), rtol=1e-15, atol=1e-300)


def test_the_replans_states_are_the_python_blends():
    """``tick_kernels.replan_states`` against ``lipm.propagate``, the blends p + w (m - p) with the
    measurement (into the plan frame, on Python floats) and the swing reach's CoM offset (numpy's
    sums and its dot), on random states: equal to the bit."""
    from walksim.control.controller import WalkingController
    from walksim.control.tick_kernels import replan_states
    from walksim.planning.lipm import propagate

    scenario = load_scenario(SCENARIOS / "walk_forward.toml", ["duration=0.1"])
    plant = make_plant(scenario)
    controller = make_controller(scenario, "l1", plant, plant.reset())
    rng = np.random.default_rng(7)
    for _ in range(300):
        com, velocity, origin = rng.normal(size=3), rng.normal(size=3), rng.normal(size=2)
        plan_state, jerks = rng.normal(size=(3, 2)), rng.normal(size=(16, 2))
        first_period, T, tau = rng.uniform(0.02, 0.1), controller.lipm.T, rng.uniform(0.0, 0.1)
        weights = [controller._blend_weight(w, tau) for w in rng.uniform(0.0, 1.0, 2)]
        stance, yaw, feedback = rng.normal(size=3), rng.uniform(-np.pi, np.pi), rng.uniform(0.0, 3.0)
        lateral = np.array([-np.sin(yaw), np.cos(yaw)])
        predicted, a, b = np.empty((3, 2)), np.empty((3, 2)), np.empty((3, 2))
        offset = replan_states(com, velocity, origin, plan_state, jerks, first_period, T, tau, *weights, stance, lateral,
                               feedback, predicted, a, b)
        expected = propagate(plan_state, jerks, first_period, T, tau)
        assert predicted.tobytes() == expected.tobytes()
        (px, py), (cx, cy, _), (sx, sy, _) = (expected[0] + origin).tolist(), com.tolist(), stance.tolist()
        assert offset == float(lateral.dot(np.array([px + feedback * (px - cx) - sx, py + feedback * (py - cy) - sy])))
        assert np.isnan(replan_states(com, velocity, origin, plan_state, jerks, first_period, T, tau, *weights,
                                      np.zeros(0), np.zeros(0), feedback, predicted, a, b))
        measured = np.array([com[:2] - origin, velocity[:2]])
        for w, state in zip(weights, (a, b)):
            (p0, p1), (v0, v1), acceleration = expected.tolist()
            (m0, m1), (n0, n1) = measured.tolist()
            blend = np.array([[p0 + w * (m0 - p0), p1 + w * (m1 - p1)], [v0 + w * (n0 - v0), v1 + w * (n1 - v1)],
                              acceleration])
            assert state.tobytes() == blend.tobytes()


def test_displaced_steps_are_numpys_sums():
    """The compiled ``fused_variable.displaced`` (the pattern generator's) against ``move`` of
    ``reference[steps] + dF`` (the separate path's), on random displacements."""
    from walksim.planning.footholds import Footholds
    from walksim.planning.mpc.fused_variable import displaced

    scenario = load_scenario(SCENARIOS / "walk_forward.toml", ["duration=0.1"])
    plant = make_plant(scenario)
    footholds = make_controller(scenario, "l1", plant, plant.reset()).footholds
    other = Footholds(footholds.steps, footholds.reference, footholds.timeline, footholds.T, footholds.origin_in_world)
    rng = np.random.default_rng(8)
    for _ in range(200):
        steps = np.sort(rng.choice(len(footholds.steps), size=rng.integers(0, 4), replace=False)).astype(np.int64)
        dF = rng.normal(size=(len(steps), 2)) * 0.01
        before = other.planned = footholds.planned
        compiled = displaced(before, footholds.reference, steps, dF)
        other.move(steps, footholds.reference[steps] + dF)
        assert other.planned.tobytes() == compiled.tobytes()
        assert compiled is not before and before.tobytes() == footholds.planned.tobytes()  # (a copy: planned unchanged)
        footholds.planned = compiled
        for m in range(len(footholds.steps)):
            if m in footholds.landed_pose:  # (where it landed)
                continue
            p = footholds.planned[m]
            expected = np.array([p[0] + footholds.origin_in_world[0], p[1] + footholds.origin_in_world[1],
                                 footholds.steps[m].yaw])
            assert footholds.pose_in_world(m).tobytes() == expected.tobytes()


def test_a_screened_plan_puts_its_steps_on_their_reference_without_the_dot(monkeypatch):
    """Along push_lateral with l1: for each screened footstep plan, numpy's dF = dF_map x is a signed
    zero and ``fused_variable.referenced`` gives ``displaced``'s steps to the bit (the pattern
    generator's path without the dot); a zero reference coordinate is refused."""
    import walksim.planning.pattern_generator as module
    from walksim.planning.mpc.fused_variable import displaced, referenced

    real, checked = module._call_solve_variable, []

    def checking(*args):
        out = real(*args)
        x, dF_map, steps, screened = out[0], out[7], out[8], out[9]
        planned, reference = args[10], checking.reference
        if screened and len(steps):
            dF = dF_map.dot(x).reshape(-1, 2)
            assert not dF.any()
            moved, exact = referenced(planned, reference, steps)
            assert exact and moved.tobytes() == displaced(planned, reference, steps, dF).tobytes()
            checked.append(len(steps))
        return out

    scenario = load_scenario(SCENARIOS / "push_lateral.toml", ["duration=4.0"])
    plant = make_plant(scenario)
    controller = make_controller(scenario, "l1", plant, plant.reset())
    checking.reference = controller.pg.table.reference
    monkeypatch.setattr(module, "_call_solve_variable", checking)
    simulate(scenario, "l1", controller=controller)
    assert len(checked) > 100
    reference = controller.pg.table.reference.copy()
    reference[3, 1] = -0.0
    assert not referenced(controller.footholds.planned, reference, np.array([2, 3]))[1]


def test_the_iks_tree_with_its_first_frames_is_the_soles_tree():
    """``KinematicTree.first_frames`` of the IK's tree (the soles, then the torso), which the
    estimate and the loads take: the arrays ``from_model`` reads for the soles alone."""
    from walksim.control.tree import KinematicTree
    from walksim.plants.robot import SOLE_FRAMES, Robot

    model = Robot.load("nao_scale").pin_model
    ids = [model.getFrameId(f) for f in SOLE_FRAMES.values()]
    a = KinematicTree.from_model(model, [*ids, model.getFrameId("torso")]).first_frames(len(ids))
    b = KinematicTree.from_model(model, ids)
    for name in ("joints", "placements", "inertias", "frame_joints", "frame_placements"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes() and x.flags.c_contiguous, name
