"""The MuJoCo plant's tick: the commands it writes at each physics step, and its measurement,
sensing and fall criteria (read in one compiled call, ``contact_kernels.plant_state``) equal to
the bit to what the same quantities read apart from MuJoCo's state give."""

import math

import mujoco
import numpy as np
import pytest

from walksim import Observer, simulate
from walksim.plants.base import Command
from walksim.plants.mujoco_plant import MujocoPlant
from walksim.plants.pushes import Push
from walksim.plants.robot import Robot
from walksim.plants.sensing import sense_soles
from walksim.resources import scenarios_dir
from walksim.scenario import load_scenario

PERIOD = 0.01  # [s] five physics steps


@pytest.fixture(scope="module")
def robot():
    return Robot.load("nao_scale")


def _fallen_apart(plant: MujocoPlant) -> str | None:
    """The fall criteria read from MuJoCo's state now, each on its own (the plant's former way)."""
    model, data = plant.model, plant.data
    if not np.isfinite(data.qpos).all():
        return "non-finite state"
    for i in range(data.ncon):
        a, b = data.contact.geom[i]
        other = b if a == plant.floor else (a if b == plant.floor else -1)
        if other >= 0 and not plant.is_sole[other]:
            name = model.geom(other).name or f"#{other}"
            return f"geom {name} of body '{model.body(model.geom_bodyid[other]).name}' touched the floor"
    tilt = math.degrees(math.acos(min(max(float(data.xmat[plant.torso, 8]), -1.0), 1.0)))
    if tilt > plant.fall.tilt_max:
        return f"torso tilt {tilt:.0f} deg over {plant.fall.tilt_max:.0f} deg"
    com_z = float(data.subtree_com[1][2])
    if com_z < plant.fall.com_height_ratio * plant.nominal_com_height:
        return (f"CoM height {com_z:.3f} m under {plant.fall.com_height_ratio:.2f} of its nominal "
                f"{plant.nominal_com_height:.3f} m")
    return None


def _assert_read_apart(plant: MujocoPlant, measurement) -> None:
    """``measurement``, ``plant.contact()`` and ``plant.fallen()`` equal to the bit to MuJoCo's
    state read apart now."""
    data, robot = plant.data, plant.robot
    expected = {
        "base_position_in_world": data.qpos[:3], "base_quaternion_in_world": data.qpos[3:7],
        "base_linear_velocity_in_world": data.qvel[:3], "base_angular_velocity_in_base": data.qvel[3:6],
        "joint_positions": data.qpos[robot.mj_qpos_index], "joint_velocities": data.qvel[robot.mj_qvel_index],
    }
    for name, value in expected.items():
        got = getattr(measurement, name)
        assert got.dtype == np.float64 and got.shape == value.shape and got.flags.c_contiguous, name
        assert np.array_equal(got, value, equal_nan=True), name
        assert not np.shares_memory(got, data.qpos) and not np.shares_memory(got, data.qvel), name
    assert np.array_equal(plant._contact.geom, data.contact.geom) and len(plant._contact.geom) == data.ncon  # kept, live
    sensed = sense_soles(plant.model, data, plant.sole_geoms)
    contact = plant.contact()
    assert measurement.sole_force == sensed.force_by_side == contact.force_by_side
    assert measurement.sole_force is not contact.force_by_side
    assert np.array_equal(contact.hull, sensed.hull)
    if sensed.zmp is None:
        assert contact.zmp is None and contact.margin is None
    else:
        assert np.array_equal(contact.zmp, sensed.zmp) and contact.margin == sensed.margin
    assert plant.fallen() == _fallen_apart(plant)


def test_the_measurement_sensing_and_falls_equal_those_read_apart(robot):
    """Standing, then pushed over: every tick's measurement, contact state and fall criterion
    equal to the bit to the state read apart (through single and double support, a foot off the
    floor, the falls' criteria as they come); a non-finite state is one."""
    push = Push(force_in_world=np.array([0.0, 40.0, 0.0]), start=0.3, duration=0.2)
    plant = MujocoPlant(robot, [push])
    assert plant.fallen() is None  # before the first reset
    measurement = plant.reset()
    _assert_read_apart(plant, measurement)
    command = Command(joint_targets=measurement.joint_positions.copy(), joint_velocities=np.zeros(robot.mj_model.nu))
    reasons = set()
    for tick in range(150):
        measurement = plant.step(command, (tick + 1) * PERIOD)
        assert measurement.time == (tick + 1) * PERIOD
        _assert_read_apart(plant, measurement)
        reasons.add(plant.fallen())
    assert None in reasons, reasons  # it stood, then fell: tilted, its arms on the floor
    assert any(r and r.startswith("torso tilt") for r in reasons) and any(r and "touched" in r for r in reasons)
    plant.data.qpos[2] = np.nan
    _assert_read_apart(plant, plant._measure())
    assert plant.fallen() == "non-finite state"


class _Steps:
    """``mujoco`` as the plant uses it, keeping ``ctrl`` and ``xfrc_applied`` at each physics step."""

    def __init__(self):
        self.ctrl, self.xfrc = [], []

    def __getattr__(self, name):
        return getattr(mujoco, name)

    def mj_step(self, model, data, nstep=1):
        for _ in range(nstep):
            self.ctrl.append(data.ctrl.copy())
            self.xfrc.append(data.xfrc_applied.copy())
            mujoco.mj_step(model, data)


@pytest.mark.parametrize("ramp", [True, False])
@pytest.mark.parametrize("torques", [True, False])
def test_the_commands_and_the_push_forces_at_each_physics_step(robot, monkeypatch, ramp, torques):
    """The commands at physics step sub of a tick are the targets plus the servo lead and the
    torques over kp, plus (sub h) times the velocities if ramped, to the bit as numpy computes
    them; a push's force acts on its body at the steps it is active and is gone after it."""
    import walksim.plants.mujoco_plant as mujoco_plant

    steps = _Steps()
    monkeypatch.setattr(mujoco_plant, "mujoco", steps)
    push = Push(force_in_world=np.array([0.0, 5.0, 1.0]), start=0.052, duration=0.015)
    plant = MujocoPlant(robot, [push], command_ramp=ramp)
    home = plant.reset().joint_positions
    nu, h = robot.mj_model.nu, plant.timestep
    body = robot.mj_model.body("torso").id
    rng = np.random.default_rng(3)
    for tick in range(10):
        command = Command(joint_targets=home + rng.uniform(-0.01, 0.01, nu),
                          joint_velocities=rng.uniform(-0.5, 0.5, nu),
                          joint_torques=rng.uniform(-1.0, 1.0, nu) if torques else None)
        plant.step(command, (tick + 1) * PERIOD)
        targets = command.joint_targets + plant.servo_lead * command.joint_velocities
        if torques:
            targets += plant.compliance * command.joint_torques
        for sub in range(5):
            step = 5 * tick + sub
            expected = targets + (sub * h) * command.joint_velocities if ramp else targets
            assert np.array_equal(steps.ctrl[step], expected), (tick, sub)
            force = np.zeros((robot.mj_model.nbody, 6))
            if push.active(step * h):
                force[body, :3] = push.force_in_world
            assert np.array_equal(steps.xfrc[step], force), (tick, sub)
    assert len(steps.ctrl) == 50 and 0 < sum(bool(f.any()) for f in steps.xfrc) < 50
    assert not plant.data.xfrc_applied.any()


@pytest.mark.parametrize("ramp", [True, False])
def test_the_compiled_commands_equal_numpys_and_other_inputs_take_numpys_path(robot, ramp):
    """``servo_kernels.actuator_commands`` equals numpy's expression to the bit, signed zeros,
    infinities and NaN included; lists and float32 arrays (which it does not take) give what
    numpy gives them, and a wrong length numpy's error."""
    from walksim.plants.mujoco_plant import _call_actuator_commands

    plant = MujocoPlant(robot, [], command_ramp=ramp)
    nu, h = robot.mj_model.nu, plant.timestep
    rng = np.random.default_rng(5)
    targets, velocities, torques = rng.normal(size=nu), rng.normal(size=nu), rng.normal(size=nu)
    targets[:4] = -0.0
    velocities[1:3] = 0.0
    velocities[4], velocities[5], torques[6], targets[7] = np.inf, np.nan, -np.inf, np.nan
    rows = 5 if ramp else 1
    for tau in (torques, None):
        with np.errstate(invalid="ignore"):
            expected = targets + plant.servo_lead * velocities
            if tau is not None:
                expected += plant.compliance * tau
            if ramp:
                expected = expected + (np.arange(rows) * h)[:, None] * velocities
        out = np.empty((rows, nu))
        _call_actuator_commands(out, targets, velocities, np.empty(0) if tau is None else tau, plant.servo_lead,
                                plant.compliance, h, ramp)
        assert np.array_equal(out.view(np.int64), np.broadcast_to(expected, (rows, nu)).view(np.int64))  # bits
        for convert in (list, lambda a: a.astype(np.float32), lambda a: a[::-1].copy()[::-1]):
            command = Command(joint_targets=convert(targets), joint_velocities=convert(velocities),
                              joint_torques=None if tau is None else convert(tau))
            with np.errstate(invalid="ignore"):
                got = np.array(plant._actuator_commands(command, 5))
                reference = command.joint_targets + plant.servo_lead * command.joint_velocities
                if tau is not None:
                    reference += plant.compliance * command.joint_torques
                if ramp:
                    reference = reference + (np.arange(rows) * h)[:, None] * command.joint_velocities
            assert np.array_equal(got.view(np.int64), np.broadcast_to(reference, (rows, nu)).view(np.int64))
    with pytest.raises(ValueError):
        plant._actuator_commands(Command(joint_targets=targets[:-1], joint_velocities=velocities), 5)


class _Nothing(Observer):
    pass


def test_a_run_is_the_same_with_and_without_observers():
    """The tick records are built for observers alone: a run without any equals one with an
    observer that does nothing (push_lateral with l1, 2.5 s: a push, a displaced step)."""
    scenario = load_scenario(scenarios_dir() / "push_lateral.toml", ["duration=2.5"])
    plain, observed = simulate(scenario, "l1").to_dict(), simulate(scenario, "l1", observers=[_Nothing()]).to_dict()
    for key in ("fell", "fall_time", "fall_reason", "sim_time", "zmp_margin_min", "footsteps", "distance"):
        assert plain[key] == observed[key], key
