"""Scenario files: one TOML document, validated against one schema, into typed parameters.

The schema below is the single source of truth: the loader checks every key against it and
``scenarios/README.md`` documents it (``python -m walksim.scenario`` prints that table). Every
error is one line ``FILE: KEY: what is wrong (valid: ...)`` raised as ``ScenarioError``.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError, ScenarioError
from .planning.footsteps import Gait, Timeline, reference_footsteps
from .planning.lipm import Lipm
from .planning.mpc.params import DOUBLE_SUPPORTS, FORMULATIONS, TIMING_EARLIER, Gains, MpcParams
from .plants.base import FallCriteria
from .plants.pushes import Push
from .plants.gait_limits import gait_problem, leg_geometry, walk_command

INF = math.inf
SWING_PROFILES = ("min_jerk", "cubic", "auto")  # control.swing's two profiles, or auto: one of them chosen per step


@dataclass(frozen=True)
class Key:
    """One scenario key: its kind, default, valid range, unit and meaning."""

    kind: str  # "float", "int", "str", "bool", "floats" (a list of `size` floats), "choice", "directions"
    default: Any
    doc: str
    unit: str = ""
    lo: float = -INF
    hi: float = INF
    size: int = 0
    choices: tuple[str, ...] = ()
    optional: bool = False  # may be set to false to disable (safety_zone)

    def valid(self) -> str:
        """The valid range, as a user reads it."""
        if self.kind == "choice":
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.kind == "str":
            return "a string"
        if self.kind == "bool":
            return "true or false"
        if self.kind == "directions":
            how = "positively " if self.size >= 3 else ""
            return f"a list of at least {self.size} unit [x, y] directions spanning the plane {how}".rstrip()
        rng = f"[{_fmt(self.lo)}, {_fmt(self.hi)}]"
        what = "an integer" if self.kind == "int" else "a number"
        if self.kind == "floats":
            text = f"a list of {self.size} numbers in {rng}"
        else:
            text = f"{what} in {rng}"
        return text + (" or false" if self.optional else "")


def _fmt(v: float) -> str:
    return "inf" if v == INF else "-inf" if v == -INF else f"{v:g}"


_PAPER_BOX = [-0.02, 0.04, -0.015, 0.015]

SCHEMA: dict[str, dict[str, Key] | Key] = {
    "name": Key("str", "", "Short name of the scenario."),
    "description": Key("str", "", "One line: what the scenario shows."),
    "plant": Key("choice", "mujoco", "Plant the controller drives.", choices=("mujoco", "lipm")),
    "duration": Key("float", 10.0, "Simulated time.", "s", 0.1, 600.0),
    "model": Key("str", "nao_scale", "Robot model: a shipped one (nao_scale) or the path of a model folder, relative to the scenario file (models/README.md)."),
    "lipm": {
        "T": Key("float", 0.1, "MPC sampling period; with N, the Z-space Hessian of (14) must have a condition number below 1e15 (about N T sqrt(g / h) <= 17: N <= 27 at T = 0.1 s and the default h, g).", "s", 0.005, 1.0),
        "N": Key("int", 15, "Preview horizon in periods; see lipm.T for the limit on N T.", "", 2, 200),
        "com_height": Key("float", 0.26, "CoM height of the pendulum.", "m", 0.05, 3.0),
        "gravity": Key("float", 9.8, "Gravity.", "m/s^2", 0.1, 100.0),
        "mass": Key("float", 5.3, "Mass that turns push forces into accelerations (LIPM plant).", "kg", 0.1, 500.0),
    },
    "gait": {
        "step_length": Key("float", 0.04, "Forward advance per step.", "m", -0.3, 0.3),
        "step_lateral": Key("float", 0.0, "Sideways: the leading foot opens this much beyond step_width, the trailing one closes back (+ = left); the centre line moves this much every two steps.", "m", -0.2, 0.2),
        "step_width": Key("float", 0.10, "Lateral distance between the feet standing side by side.", "m", 0.02, 0.5),
        "yaw_per_step": Key("float", 0.0, "Turning: the turning-side foot opens this angle between the feet, the other closes it (+ = left); the heading turns this much every two steps.", "rad", -0.5, 0.5),
        "n_steps": Key("int", 8, "Walking steps before the closing step.", "", 0, 1000),
        "ss_samples": Key("int", 4, "Single support per step, in periods T.", "", 1, 100),
        "ds_samples": Key("int", 2, "Double support per step, in periods T.", "", 1, 100),
        "initial_ds_samples": Key("int", 4, "Double support before the first step, in periods T.", "", 1, 1000),
        "first_swing": Key("choice", "left", "Side of the first swinging foot.", choices=("left", "right")),
        "vx": Key("float", None, "Walk command, instead of step_length: forward velocity; clipped to the walk envelope (said on stderr).", "m/s", -2.0, 2.0),
        "vy": Key("float", None, "Walk command, instead of step_lateral: sideways velocity (+ = left); clipped to the walk envelope.", "m/s", -2.0, 2.0),
        "yaw_rate": Key("float", None, "Walk command, instead of yaw_per_step: turning rate (+ = left); clipped to the walk envelope.", "rad/s", -5.0, 5.0),
    },
    "mpc": {
        "alpha": Key("float", 150.0, "Weight of the CoM velocity term of (14).", "", 0.0, 1e9),
        "beta": Key("float", 2000.0, "Weight of the ZMP tracking term of (14).", "", 0.0, 1e9),
        "gamma": Key("float", 1.0, "Weight of the jerk term of (14).", "", 1e-9, 1e9),
        "zmp_box_left": Key("floats", _PAPER_BOX, "ZMP box of the left foot (x_min, x_max, y_min, y_max) around the ankle; right mirrored. Min < max; on the MuJoCo plant inside the model's sole outline (the l_sole geom).", "m", -0.5, 0.5, size=4),
        "ds_margin": Key("float", 0.003, "Double-support boxes are this much tighter on every side (11).", "m", 0.0, 0.1),
        "theta_max": Key("float", 0.85, "Bound of the free theta of an F-F double support.", "", 0.01, 1.0),
        "safety_zone": Key("floats", [-0.09, 0.09, -0.02, 0.06], "Safety zone (13): next foot relative to its nominal offset (x_min, x_max, inward_min, outward_max); min < max on both axes. The default holds NAO's longest step (0.08 m) with a centimetre to spare, so that a foot landing a few mm off does not push the next reference outside the zone (docs/gait_envelope.md).", "m", -0.5, 0.5, size=4, optional=True),
        "max_swing_speed": Key("float", 0.5, "Largest change of the swing foot's landing point per axis, per second.", "m/s", 1e-3, 100.0),
        "com_velocity_ref": Key("floats", [0.0, 0.0], "CoM velocity reference (Herdt et al. 2010).", "m/s", -2.0, 2.0, size=2),
        "step_timing": Key("bool", False, "The controller also chooses when the swing foot lands: at each re-plan in single support the formulation's QP is solved for the touch-down shifted by whole periods T, earlier and later, within min_single_support, max_timing_shift and the swing sole's speed that the hip servos allow (control/sole_speed.py; none on the lipm plant), and the plan of lowest cost is kept if it is cheap enough (timing_hysteresis); the later steps move with it, and the closing step keeps its time (planning/timing.py)."),
        "min_single_support": Key("float", 0.2, "With step_timing: the shortest single support.", "s", 0.001, 10.0),
        "max_timing_shift": Key("int", 2, "With step_timing: the largest shift of a single support from its nominal length, either way, in periods T.", "", 0, 100),
        "timing_hysteresis": Key("float", 0.5, "With step_timing: a new touch-down time is taken only if its plan costs less than (1 - this) times the present timing's (unpushed on push_lateral the best other timing is up to 37 % cheaper; a push that a re-timing absorbs makes the present timing's plan about 5e5 times dearer: planning/timing.py).", "", 0.0, 0.999),
        "timing_earlier": Key("choice", "shift", "With step_timing: a touch-down brought earlier moves every later phase earlier with it (shift), or lengthens the double support after it by as much, the later steps keeping their times (double_support), as they do after a sole that lands early by itself with sim.phase_reset off (planning/timing.py).", choices=TIMING_EARLIER),
        "double_support": Key("choice", "swept", "ZMP region of the F-F double support a window starts in (III-B.1): the first foot's box swept by a free theta in [0, theta_max], the convex hull of both feet's boxes, or the two-theta intersection.", choices=DOUBLE_SUPPORTS),
    },
    "formulations": {
        "l2": {"mu": Key("float", 2e6, "Weight of |dF|^2 in (18).", "", 1e-9, 1e15)},
        "l1": {
            "mu": Key("float", 1000.0, "Weight of |dV|^2 in (20).", "", 0.0, 1e15),
            "xi": Key("float", 4000.0, "Weight of 1^T dV in (20).", "", 0.0, 1e15),
            "directions": Key("directions", [[1, 0], [0, 1], [-1, 0], [0, -1]], "Columns of S in (20).", size=3),
        },
        "linf": {
            "mu": Key("float", 1000.0, "Weight of |dV|^2 in (21).", "", 0.0, 1e15),
            "xi": Key("float", 8000.0, "Weight of w in (21) (the paper's Fig. 5: 4000, as in scenarios/paper.toml). One w bounds every coordinate of the window, so the plan stays on the references while the l1 norm of the cost's gradient over them is below xi, against each coordinate's below xi for l1: with 4000 the unpushed gaits of the walk envelope move steps by up to 10 mm on the ideal plant, with 8000 by none (docs/gait_envelope.md).", "", 0.0, 1e15),
            "nu": Key("float", 0.001, "Weight of w^2 in (21).", "", 0.0, 1e15),
            "directions": Key("directions", [[1, 0], [0, 1]], "Columns of S in (21) (the paper: S = I; more directions shape other norms).", size=2),
            "per_direction": Key("bool", False, "One w per direction of S in (21) (the penalty is xi times the sum over the directions of the largest |dV| along each: for S = I, |dF_x|_inf + |dF_y|_inf over the window) instead of the paper's one w for the whole window, under which every coordinate below the largest costs only mu: docs/push_recovery.md, linf's free coordinates."),
        },
    },
    "sim": {
        "control_rate": Key("float", 100.0, "Rate of the controller (swing feet, IK, joint targets) on the MuJoCo plant: its period a whole number of the model's physics steps (0.002 s for nao_scale: 500, 250, 166.67, 125, 100, ... Hz), lipm.T a whole number of its periods.", "Hz", 20.0, 1000.0),
        "swing_height": Key("float", 0.02, "Apex height of the swing foot.", "m", 0.0, 0.2),
        "swing_profile": Key("choice", "auto", "Profile of the swing sole's horizontal motion and yaw from lift-off to its target: minimum jerk (10 s^3 - 15 s^4 + 6 s^5, peak speed 1.875 times the mean), cubic (3 s^2 - 2 s^3, 1.5 times the mean, with an acceleration step at lift-off and landing), or auto: per step the minimum jerk unless its reference swing would then peak above what the hip servos allow (control/sole_speed.py), then cubic (decided from the references: a push changes no step's profile): docs/gait_envelope.md.", choices=SWING_PROFILES),
        "landing_delay": Key("float", 0.005, "The swing sole's height profile runs this much behind the swing, so that at the scheduled touch-down its target is still landing_speed times this above the floor (its horizontal motion ends on schedule; the step then lands and its target goes down with the touch-down blend): a sole that the stance leg's give and the swing leg's lag carry down early lands nearer its schedule (0: the profile reaches the floor on the schedule; docs/gait_envelope.md).", "s", 0.0, 0.1),
        "landing_speed": Key("float", 0.05, "Vertical speed of the swing sole's target as it reaches the floor (0: a tangential landing, whose time a sole a millimetre low moves by tens of ms).", "m/s", 0.0, 1.0),
        "replan_rate": Key("float", 50.0, "Rate of the MPC re-planning; above 1 / lipm.T the first period of the window is shortened. A whole number of control periods per re-plan, a whole number of re-plans per lipm.T.", "Hz", 1.0, 1000.0),
        "state_feedback": Key("float", 0.3, "Weight of the measured CoM position and velocity against the plan's prediction in the MPC's initial state, per lipm.T (1: measured only); re-planning n times per T applies 1 - (1 - w)^(1/n) each time.", "", 0.0, 1.0),
        "footstep_feedback": Key("bool", True, "The footstep QP (l2, l1, linf) starts from the measured state (false: from the plan's prediction); the CoM plan then comes from the fixed-feet QP at those steps from the state of state_feedback."),
        "velocity_feedforward": Key("bool", True, "The servos lead the IK's joint targets by (damping / kp) times its joint velocity, which cancels the lag of a position servo on a damped joint (false: position targets only)."),
        "load_feedforward": Key("bool", True, "The servos also take the joint torques that carry the plan's contact force (the LIPM's, through the plan's ZMP, on the stance sole; shared in double support) and the links' weight in the IK's configuration, as a target offset torque / kp: a position servo under load deflects by that much (docs/gait_envelope.md)."),
        "command_ramp": Key("bool", True, "Between two control ticks the actuator commands move on at the IK's joint velocity, physics step by physics step (false: held for the whole control period)."),
        "com_feedback": Key("float", 2.0, "Gain of the CoM tracking-error correction added to the IK's CoM target.", "", 0.0, 20.0),
        "early_touchdown": Key("bool", True, "A swing sole carrying sim.touchdown_force of the weight in the second half of its swing has landed early: it is held there and fixed in the MPC (false: steps land at their scheduled time only)."),
        "phase_reset": Key("bool", False, "After an early touch-down (sim.early_touchdown) the single support ends with that MPC sample and every later phase of the gait moves earlier by the samples removed: the double support starts, and the next swing lifts off, that much sooner (false: the gait keeps its schedule; docs/push_recovery.md)."),
        "touchdown_force": Key("float", 0.2, "Fraction of the robot's weight on a sole that counts as carrying it (early touch-downs, re-localised supports).", "", 0.01, 1.0),
        "touchdown_blend": Key("float", 0.1, "Time over which a landed sole's IK target moves from its target at touch-down to the pose it landed in (0: at once).", "s", 0.0, 1.0),
        "landing_freeze": Key("float", 0.8, "Fraction of the swing after which the landing point stops changing.", "", 0.0, 1.0),
        "ik_lm_damping": Key("float", 0.0, "Levenberg-Marquardt damping of the whole-body IK's steps, times the weighted squared task error (as pink's and mink's lm_damping): an unreachable target (a swing sole whose flat landing needs an ankle beyond its joint range) then gives a compromise that moves smoothly from tick to tick rather than jumping (0: Gauss-Newton steps, damped by 1e-8 only).", "", 0.0, 1e6),
        "ik_line_search": Key("int", 0, "Halvings of a whole-body IK step that raises its cost (a backtracking line search; where none lowers it the tick's iterations stop): an unreachable target (a swing sole whose flat landing needs an ankle beyond its joint range) then gives a compromise that moves smoothly from tick to tick rather than jumping (0: every Gauss-Newton step whole).", "", 0, 30),
        "ik_max_iterations": Key("int", 8, "Largest number of Gauss-Newton iterations of the whole-body IK per control tick (warm-started from the last tick's solution; it stops once within 0.1 mm and 0.1 mrad of its targets).", "", 1, 1000),
        "relocalise_supports": Key("bool", True, "A landed sole that carries sim.touchdown_force of the weight and is measured farther than sim.support_relocalise from where the controller has it is re-localised there (MPC and IK) at the next re-plan."),
        "support_relocalise": Key("float", 0.002, "Distance beyond which a supporting sole is re-localised (sim.relocalise_supports).", "m", 0.0, 0.1),
        "xi_bound": Key("bool", False, "l1, linf: compute the least xi that keeps the steps on their reference (Sec. V-E) at every re-plan on the robot, for the result and the recording (one more fixed-feet QP per re-plan; the ideal plant always computes it)."),
        "swing_reach": Key("bool", True, "Bound the sideways distance of the swing step's landing point from the stance sole by what the swing leg can reach with a flat sole, measured with the IK at the start (control/reach.py) as a function of the IK's CoM target's offset from the stance ankle (variable feet only)."),
        "swing_trunk_correction": Key("choice", "off", "Move the swing sole's IK target against the measured trunk error (the stance leg gives under load, so the trunk is pitched, rolled and lower than the IK's): by the sole with the IK's configuration minus the sole with the joints at the IK's targets on the floating base moved by the measured error, all of it (full) or its pitch and forward and vertical displacement in the heading's sagittal plane (sagittal); off: none (docs/gait_envelope.md).", choices=("off", "sagittal", "full")),
        "swing_correction_gate": Key("float", 0.01, "The swing corrections (sim.swing_trunk_correction, sim.swing_leg_correction) fade out while the measured capture point is between this and twice this from the plan's, as after a push, and stay off for the rest of that swing (10: they never fade).", "m", 0.001, 10.0),
        "swing_leg_correction": Key("float", 0.0, "Fraction of the swing leg's own measured height error (the sole with the joints at their targets minus as measured, on the measured base) added to the swing sole's target height (0: none; 1, the whole error, is a delayed position feedback through the servos and oscillates).", "", 0.0, 1.0),
    },
    "fall": {
        "capture_point_margin": Key("float", 0.10, "LIPM plant: fall once the capture point is this far outside every foot box of the horizon.", "m", 0.001, 10.0),
        "tilt_max": Key("float", 45.0, "MuJoCo plant: fall once the torso tilts more than this.", "deg", 1.0, 90.0),
        "com_height_ratio": Key("float", 0.6, "MuJoCo plant: fall once the CoM is lower than this fraction of its nominal height.", "", 0.05, 0.99),
    },
    "expect": {f: Key("choice", None, f"Expected outcome with `{f}`.", choices=("fall", "no_fall")) for f in FORMULATIONS},
}

PUSH_SCHEMA: dict[str, Key] = {
    "force": Key("floats", [0.0, 0.0, 0.0], "Force in the world frame.", "N", -1e4, 1e4, size=3),
    "duration": Key("float", 0.1, "How long the push acts.", "s", 1e-3, 60.0),
    "body": Key("str", "torso", "Body it acts on (MuJoCo plant)."),
    "time": Key("float", None, "Start time (give either time, or step and phase); before the end of the run (duration).", "s", 0.0, 600.0),
    "step": Key("int", None, "Index of the support step whose single support times the push (1 = first); one the gait reaches before the end of the run.", "", 1, 10000),
    "phase": Key("float", 0.5, "Fraction of that single support at which the push starts.", "", 0.0, 1.0),
}


@dataclass(frozen=True)
class SimParams:
    """The closed loop on the robot (see the schema's ``sim`` keys for meaning and ranges).

    Rates [Hz]; ``swing_height`` [m]; ``touchdown_blend`` [s]; ``support_relocalise`` [m];
    ``touchdown_force`` a fraction of the weight; the feedbacks are weights per lipm.T or gains.
    """

    control_rate: float = 100.0
    swing_height: float = 0.02
    landing_speed: float = 0.05
    landing_delay: float = 0.005
    swing_profile: str = "auto"
    replan_rate: float = 50.0
    state_feedback: float = 0.3
    footstep_feedback: bool = True
    velocity_feedforward: bool = True
    load_feedforward: bool = True
    command_ramp: bool = True
    com_feedback: float = 2.0
    early_touchdown: bool = True
    phase_reset: bool = False
    touchdown_force: float = 0.2
    touchdown_blend: float = 0.1
    landing_freeze: float = 0.8
    ik_max_iterations: int = 8
    ik_lm_damping: float = 0.0
    ik_line_search: int = 0
    relocalise_supports: bool = True
    support_relocalise: float = 0.002
    xi_bound: bool = False
    swing_reach: bool = True
    swing_trunk_correction: str = "off"
    swing_correction_gate: float = 0.01
    swing_leg_correction: float = 0.0


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. ``raw`` is the merged document with every default filled in."""

    path: str
    name: str
    description: str
    plant: str
    duration: float
    model: str
    lipm: Lipm
    mass: float
    gait: Gait
    mpc: MpcParams
    gains: dict[str, Gains]
    pushes: list[Push]
    fall: FallCriteria
    expect: dict[str, str]
    sim: SimParams
    raw: dict = field(repr=False)
    notes: tuple[str, ...] = ()  # one line each: what the loader changed (a walk command clipped)

    def with_plant(self, plant: str) -> "Scenario":
        from dataclasses import replace

        return replace(self, plant=plant)


def _error(path: str, key: str, message: str) -> ScenarioError:
    return ScenarioError(f"{path}: {key}: {message}")


def _check_value(path: str, name: str, key: Key, value: Any) -> Any:
    def bad(what: str) -> ScenarioError:
        return _error(path, name, f"{what} (valid: {key.valid()})")

    if key.kind == "str":
        if not isinstance(value, str):
            raise bad(f"expected a string, got {value!r}")
        return value
    if key.kind == "choice":
        if value not in key.choices:
            raise bad(f"got {value!r}")
        return value
    if key.kind == "bool":
        if not isinstance(value, bool):
            raise bad(f"got {value!r}")
        return value
    if key.kind in ("float", "int"):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise bad(f"expected a number, got {value!r}")
        if key.kind == "int" and not isinstance(value, int):
            raise bad(f"expected an integer, got {value!r}")
        if not (key.lo <= value <= key.hi) or value != value:
            raise bad(f"{value!r} is out of range")
        return float(value) if key.kind == "float" else int(value)
    if key.kind == "floats":
        if key.optional and value is False:
            return None
        if not isinstance(value, list) or len(value) != key.size:
            raise bad(f"got {value!r}")
        out = []
        for v in value:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not key.lo <= v <= key.hi:
                raise bad(f"got {value!r}")
            out.append(float(v))
        return out
    if key.kind == "directions":
        try:
            S = np.array(value, dtype=float)
        except (TypeError, ValueError):
            raise bad(f"got {value!r}") from None
        if S.ndim != 2 or S.shape[1] != 2 or S.shape[0] < key.size:
            raise bad(f"got {value!r}")
        return S.tolist()
    raise AssertionError(key.kind)


def _merge(path: str, prefix: str, schema: dict, doc: dict) -> dict:
    """Check ``doc`` against ``schema`` and fill in the defaults."""
    if not isinstance(doc, dict):
        raise _error(path, prefix.rstrip("."), f"expected a table, got {doc!r}")
    for name in doc:
        if name not in schema and not (prefix == "" and name == "pushes"):
            valid = sorted(schema) + (["pushes"] if prefix == "" else [])
            close = difflib.get_close_matches(name, valid, n=1)
            hint = f"; did you mean '{prefix}{close[0]}'?" if close else ""
            raise _error(path, prefix + name, f"unknown key{hint} (valid: {', '.join(valid)})")
    out = {}
    for name, key in schema.items():
        if isinstance(key, dict):
            out[name] = _merge(path, f"{prefix}{name}.", key, doc.get(name, {}))
        elif name in doc:
            out[name] = _check_value(path, prefix + name, key, doc[name])
        else:
            out[name] = key.default
    return out


def parse_override(text: str) -> tuple[list[str], Any]:
    """``key.sub=value`` into (["key", "sub"], value); the value is read as TOML, else a string."""
    if "=" not in text:
        raise ScenarioError(f"--set {text}: expected key.sub=value")
    key, value = text.split("=", 1)
    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value
    parts = [p for p in key.strip().split(".") if p]
    if not parts:
        raise ScenarioError(f"--set {text}: empty key")
    return parts, parsed


def apply_overrides(doc: dict, overrides: list[str]) -> dict:
    """A copy of ``doc`` with each ``key.sub=value`` set (``pushes.0.force=[..]`` indexes a push)."""
    import copy

    doc = copy.deepcopy(doc)
    for text in overrides:
        parts, value = parse_override(text)
        node: Any = doc
        for i, part in enumerate(parts[:-1]):
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise ScenarioError(f"--set {text}: no push number {part} (there are {len(node)})")
                node = node[int(part)]
                continue
            nxt = node.setdefault(part, [] if part == "pushes" else {})
            if not isinstance(nxt, (dict, list)):
                raise ScenarioError(f"--set {text}: {'.'.join(parts[: i + 1])} is not a table")
            node = nxt
        if isinstance(node, list):
            raise ScenarioError(f"--set {text}: give a push number, e.g. pushes.0.force")
        node[parts[-1]] = value
    return doc


def load_scenario(path: str | Path, overrides: list[str] = (), body_names: list[str] | None = None,
                  pushes: bool = True) -> Scenario:
    """Read, override and validate a scenario file; raises ``ScenarioError`` with one line.
    ``pushes=False`` drops the pushes (they are then not checked against the run)."""
    path = str(path)
    try:
        text = Path(path).read_text()
    except FileNotFoundError:
        raise ScenarioError(f"{path}: no such file") from None
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not a text file: byte {exc.start} is not UTF-8 (valid: a TOML document)") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: TOML syntax error: {exc}") from None
    doc = apply_overrides(doc, list(overrides))
    if not pushes and isinstance(doc, dict):
        doc.pop("pushes", None)
    return scenario_from_dict(doc, path, body_names)


def _check_rates(path: str, sim: dict, T: float) -> None:
    """lipm.T a whole number of control periods, and of re-planning periods; these a whole number
    of control periods."""
    def whole(x: float) -> bool:
        return abs(x - round(x)) < 1e-6 and round(x) >= 1

    if not whole(T * sim["control_rate"]):
        raise _error(path, "sim.control_rate", f"{sim['control_rate']} Hz: lipm.T = {T} s must be a whole number of control periods")
    if not whole(T * sim["replan_rate"]) or not whole(sim["control_rate"] / sim["replan_rate"]):
        raise _error(path, "sim.replan_rate", f"{sim['replan_rate']} Hz: must divide sim.control_rate ({sim['control_rate']} Hz) "
                     f"and be a whole multiple of 1 / lipm.T ({1 / T:g} Hz)")


def scenario_from_dict(doc: dict, path: str = "<scenario>", body_names: list[str] | None = None) -> Scenario:
    """Validate a parsed document into a Scenario (see ``load_scenario``)."""
    raw = _merge(path, "", SCHEMA, doc)
    model = _model(path, raw["model"])
    if body_names is None and raw["plant"] == "mujoco" and doc.get("pushes"):
        body_names = _model_info(model)["bodies"]
    pushes_doc = doc.get("pushes", [])
    if not isinstance(pushes_doc, list):
        raise _error(path, "pushes", "expected an array of tables [[pushes]]")
    raw["pushes"] = [_merge(path, f"pushes.{i}.", PUSH_SCHEMA, p) for i, p in enumerate(pushes_doc)]
    try:
        lipm_raw = raw["lipm"]
        lipm = Lipm(T=lipm_raw["T"], N=lipm_raw["N"], com_height=lipm_raw["com_height"], gravity=lipm_raw["gravity"])
        gait_kwargs, notes, problem = walk_command(raw["gait"], doc.get("gait", {}), lipm.T)
        if problem:
            raise _error(path, *problem)
        gait = Gait(**gait_kwargs)
        raw["gait"].update(gait_kwargs)  # the steps a walk command turned into
        m = raw["mpc"]
        mpc = MpcParams(
            alpha=m["alpha"], beta=m["beta"], gamma=m["gamma"], zmp_box_left=tuple(m["zmp_box_left"]),
            ds_margin=m["ds_margin"], theta_max=m["theta_max"],
            safety_zone=None if m["safety_zone"] is None else tuple(m["safety_zone"]),
            max_swing_speed=m["max_swing_speed"], com_velocity_ref=tuple(m["com_velocity_ref"]),
            double_support=m["double_support"], step_timing=m["step_timing"],
            min_single_support=m["min_single_support"], max_timing_shift=m["max_timing_shift"],
            timing_hysteresis=m["timing_hysteresis"], timing_earlier=m["timing_earlier"],
        )
    except ConfigError as exc:
        raise ScenarioError(f"{path}: {exc}") from None
    _check_rates(path, raw["sim"], lipm.T)
    if m["safety_zone"] is not None:
        x0, x1, i0, o1 = m["safety_zone"]
        if not (x0 < x1 and i0 < o1):
            raise _error(path, "mpc.safety_zone", f"{m['safety_zone']}: min must be below max on both axes "
                         f"(valid: x_min < x_max and inward_min < outward_max, or false)")
    problem = gait_problem(reference_footsteps(gait), gait, mpc.safety_zone, lipm.com_height, leg_geometry(model))
    if problem:
        raise _error(path, *problem)
    _check_horizon(path, lipm, mpc)
    info = _model_info(model) if raw["plant"] == "mujoco" else None
    if info is not None:
        _check_physics_step(path, raw["sim"]["control_rate"], info["timestep"], raw["model"])
        _check_sole(path, mpc, info["soles"], raw["model"])
    f = raw["formulations"]
    gains = {"fixed": Gains("fixed")}
    try:
        gains["l2"] = Gains("l2", mu=f["l2"]["mu"])
        gains["l1"] = Gains("l1", mu=f["l1"]["mu"], xi=f["l1"]["xi"], directions=np.array(f["l1"]["directions"]).T)
        gains["linf"] = Gains("linf", mu=f["linf"]["mu"], xi=f["linf"]["xi"], nu=f["linf"]["nu"],
                              directions=np.array(f["linf"]["directions"]).T, per_direction=f["linf"]["per_direction"])
    except ConfigError as exc:
        raise ScenarioError(f"{path}: formulations: {exc}") from None
    timeline = Timeline.build(gait, len(reference_footsteps(gait)), tail_samples=1)
    pushes = []
    for i, p in enumerate(raw["pushes"]):
        key = f"pushes.{i}"
        if p["time"] is not None and p["step"] is not None:
            raise _error(path, key, "give either time, or step and phase, not both")
        if p["time"] is None and p["step"] is None:
            raise _error(path, key + ".time", "missing (valid: a start time in s, or step and phase)")
        if p["time"] is not None:
            start = p["time"]
        else:
            step = p["step"]
            n_ss = gait.n_steps + 1
            if step > n_ss:
                raise _error(path, key + ".step", f"{step} is out of range (valid: 1 to {n_ss}, the single supports of the gait)")
            first = int(np.flatnonzero((timeline.kind == 0) & (timeline.step == step))[0])
            start = (first + p["phase"] * gait.ss_samples) * lipm.T
        if body_names is not None and p["body"] not in body_names:
            close = difflib.get_close_matches(p["body"], body_names, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise _error(path, key + ".body", f"the model has no body {p['body']!r}{hint} (valid: {', '.join(body_names)})")
        if start >= raw["duration"]:
            where = key + (".time" if p["time"] is not None else ".step")
            when = "" if p["time"] is not None else f"step {p['step']} puts it at {start:g} s, "
            raise _error(path, where, f"{when}after the end of the run at duration = {raw['duration']:g} s, so it "
                         f"would never act (valid: a start before {raw['duration']:g} s)")
        pushes.append(Push(np.array(p["force"]), start, p["duration"], p["body"]))
    expect = {k: v for k, v in raw["expect"].items() if v is not None}
    return Scenario(
        path, raw["name"] or Path(path).stem, raw["description"], raw["plant"], raw["duration"], model,
        lipm, lipm_raw["mass"], gait, mpc, gains, pushes, FallCriteria(**raw["fall"]), expect, SimParams(**raw["sim"]), raw, tuple(notes),
    )


def _model(path: str, model: str) -> str:
    """A shipped model's name as it is; a model folder's path resolved (relative to the scenario
    file) and checked against the contract of ``resources``: one line naming what it lacks."""
    from .resources import check_model, model_folder, shipped_models

    if model in shipped_models():
        return model
    try:
        folder = model_folder(model, Path(path).parent)
    except ScenarioError as exc:
        raise _error(path, "model", str(exc)) from None
    missing = check_model(folder)
    if missing:
        raise _error(path, "model", f"{folder} lacks {'; '.join(missing)} (valid: a model folder as in models/README.md)")
    return str(folder.resolve())


MAX_CONDITION = 1e15  # of the Z-space Hessian of (14); see _check_horizon


def _check_horizon(path: str, lipm: Lipm, mpc: MpcParams) -> None:
    """The MPC works in the ZMP Z = P_zu U + ...: its Hessian holds P_zu^-1, whose entries grow
    like e^(omega N T) (the pendulum's unstable mode over the horizon), so a long horizon makes
    it numerically singular (its Cholesky fails at N = 35, T = 0.1 s) and the solvers run to
    their limits. Before that the plans go wrong: walk_turning on the LIPM plant, which walks
    with every formulation at N = 15, falls with ``fixed`` at N = 32 (condition 2e17) and at
    T = 0.2 s, N = 15 (1e17), and l1 moves its feet 6 mm off the reference at N = 30 (2e16);
    at N = 28 (condition 1.6e15) every run is as at N = 15. Hence the limit MAX_CONDITION."""
    from .planning.mpc.objective import Objective

    with np.errstate(all="ignore"):
        H = Objective(lipm, mpc).H_axis
        ev = np.linalg.eigvalsh(H) if np.isfinite(H).all() else np.array([0.0, 1.0])
    condition = ev[-1] / ev[0] if ev[0] > 0 else INF
    if not condition < MAX_CONDITION:
        raise _error(path, "lipm.N", f"N = {lipm.N} periods of T = {lipm.T:g} s ({lipm.N * lipm.T:g} s, "
                     f"{lipm.N * lipm.T * lipm.omega:.1f} pendulum time constants) makes the MPC's Hessian "
                     f"numerically singular (condition {condition:.1e}; valid: below {MAX_CONDITION:.0e}, "
                     f"about N T sqrt(g / h) <= 17)")


def _check_physics_step(path: str, rate: float, timestep: float, model: str) -> None:
    """The robot's controller acts every whole number of physics steps (``simulate.control_period``)."""
    steps = 1.0 / (rate * timestep)
    if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
        near = sorted({1.0 / (n * timestep) for n in (max(1, int(steps)), int(steps) + 1)}, reverse=True)
        raise _error(path, "sim.control_rate", f"{rate:g} Hz: its period must be a whole number of the physics "
                     f"steps of {model} ({timestep:g} s) (valid: 1 / ({timestep:g} n) Hz, e.g. "
                     f"{', '.join(f'{r:g}' for r in near)})")


def _check_sole(path: str, mpc: MpcParams, soles: dict, model: str) -> None:
    """The ZMP box is a subset of the sole: the ZMP cannot leave the sole's contact patch."""
    for side, outline in soles.items():
        box = mpc.zmp_box(side)
        x0, x1, y0, y1 = outline
        if box[0] < x0 - 1e-9 or box[1] > x1 + 1e-9 or box[2] < y0 - 1e-9 or box[3] > y1 + 1e-9:
            lx0, lx1, ly0, ly1 = soles["left"]
            raise _error(path, "mpc.zmp_box_left", f"{list(mpc.zmp_box_left)} reaches beyond the {side} sole of "
                         f"{model} (valid: inside [{lx0:.4g}, {lx1:.4g}, {ly0:.4g}, {ly1:.4g}] around the left ankle)")


_MODEL_INFO: dict[str, dict] = {}


def _model_info(model: str) -> dict:
    """What the loader checks against, read from the model's robot file (the model itself is
    loaded only when it runs): ``bodies`` (names), ``timestep`` [s] (the physics step), ``soles``
    {side: (x_min, x_max, y_min, y_max)} of each sole box geom around its sole site, in the foot
    frame [m] (a sole without a plain box geom is not checked)."""
    if model in _MODEL_INFO:
        return _MODEL_INFO[model]
    import xml.etree.ElementTree as ElementTree

    from .plants.robot import SOLE_FRAMES
    from .resources import model_folder, robot_file

    root = ElementTree.parse(robot_file(model_folder(model))).getroot()
    option = root.find("option")
    timestep = float(option.get("timestep", 0.002)) if option is not None else 0.002  # MuJoCo's default

    def vec(text, n):
        return [float(v) for v in text.split()][:n] if text else [0.0] * n

    soles = {}
    for side, name in SOLE_FRAMES.items():
        geom = root.find(f".//geom[@name='{name}']")
        site = root.find(f".//site[@name='{name}']")
        if geom is None or geom.get("size") is None or geom.get("type", "box") != "box" or \
                any(geom.get(k) for k in ("quat", "euler", "axisangle", "xyaxes", "zaxis")):
            continue
        gx, gy = vec(geom.get("pos"), 2)
        sx, sy = vec(geom.get("size"), 2)
        ox, oy = vec(site.get("pos"), 2) if site is not None else (0.0, 0.0)
        soles[side] = (gx - sx - ox, gx + sx - ox, gy - sy - oy, gy + sy - oy)
    info = {"bodies": [b.get("name") for b in root.iter("body") if b.get("name")], "timestep": timestep,
            "soles": soles if len(soles) == 2 else {}}
    _MODEL_INFO[model] = info
    return info


def schema_markdown() -> str:
    """The schema as a Markdown table (key, kind and valid range, unit, default, meaning)."""
    lines = ["| key | valid | unit | default | meaning |", "|---|---|---|---|---|"]

    def walk(prefix: str, schema: dict) -> None:
        for name, key in schema.items():
            if isinstance(key, dict):
                walk(f"{prefix}{name}.", key)
            else:
                default = "(none)" if key.default is None else repr(key.default).replace("|", "\\|")
                lines.append(f"| `{prefix}{name}` | {key.valid()} | {key.unit} | `{default}` | {key.doc} |")

    walk("", SCHEMA)
    walk("[[pushes]].", PUSH_SCHEMA)
    return "\n".join(lines)


if __name__ == "__main__":
    print(schema_markdown())
