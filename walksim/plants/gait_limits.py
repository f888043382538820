"""What a reference gait may ask of the robot: safety zone, sole overlap, leg reach.

The loader calls :func:`gait_problem` on the reference footsteps of a scenario and refuses the
gait if it returns a problem. Three checks, on every pair of consecutive steps (m, m + 1) of the
reference plan (the two feet that share a double support), turning included:

1. **Safety zone (13).** R(yaw_m)^T (F_{m+1} - F_m), the next foot in the previous foot's frame,
   must lie in ``mpc.safety_zone`` around the nominal offset O_L = (0, +-step_width): a
   reference outside it forces the footstep QP to move every step (the fixed formulation cannot
   move them at all and walks a plan the MPC itself calls unreachable).
2. **Sole overlap.** The two sole outlines (rectangles from the model's sole geoms, placed at each
   step's position and yaw) must not intersect: the MuJoCo soles would otherwise be asked to
   stand inside each other.
3. **Leg reach.** Both ankles must be reachable from one pelvis at the pendulum's height. From
   the MJCF: leg length L = thigh + tibia (hip pitch axis to ankle pitch axis, knee straight:
   the kinematic bound, a walking IK keeps the knee bent below it); the hip axes' height above
   the ankle axes when the CoM is at ``lipm.com_height`` is h = com_height - (CoM above the hip
   axes in the ``home`` keyframe) - foot height (ankle axis to sole). A foot can then be placed
   anywhere within r = sqrt(L^2 - h^2) of its hip's projection on the floor; two feet can share
   one pelvis (its yaw the mean of theirs, hips +-HipOffsetY apart) iff
   |F_left - F_right - R(yaw_pelvis) (0, 2 HipOffsetY)| <= 2 r.

The walk envelope of :data:`ENVELOPE` is the grid that ``walksim envelope`` walks; a walk
command given as velocities is clipped to it (:func:`clip_to_envelope`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..planning.footsteps import Footstep, Gait, rotation

#: The walk envelope [m, m, rad, s]: reference steps that ``walksim envelope`` walks (NAO's walk
#: engine allows 0.08 m forward, 0.16 m between the feet, 0.52 rad a step).
ENVELOPE = {
    "step_length": (-0.04, 0.08),  # [m] forward advance per step
    "step_lateral": (-0.04, 0.04),  # [m] opening of the leading foot beyond step_width
    "yaw_per_step": (-0.4, 0.4),  # [rad] opening angle of the turning-side foot
}


@dataclass(frozen=True)
class LegGeometry:
    """Lengths of the model that bound a step, read from its MJCF (see the module docstring).

    Attributes:
        hip_offset_y: lateral distance of each hip axis from the pelvis centre [m].
        leg_length: hip pitch axis to ankle pitch axis with the knee straight [m].
        foot_height: ankle pitch axis to the sole plane [m].
        com_above_hip: CoM height above the hip axes in the ``home`` keyframe [m].
        sole_left: (x_min, x_max, y_min, y_max) of the left sole around its site (the ankle's
            projection), in the foot frame [m]; the right one is ``sole_right``.
        sole_right: the same for the right sole [m].
    """

    hip_offset_y: float
    leg_length: float
    foot_height: float
    com_above_hip: float
    sole_left: tuple[float, float, float, float]
    sole_right: tuple[float, float, float, float]

    def hip_height_above_ankle(self, com_height: float) -> float:
        """h [m]: height of the hip axes above the ankle axes with the CoM at ``com_height`` [m]."""
        return com_height - self.com_above_hip - self.foot_height

    def reach(self, com_height: float) -> float:
        """r [m]: horizontal reach of one ankle from its hip at ``com_height``; NaN if h > L."""
        h = self.hip_height_above_ankle(com_height)
        return math.sqrt(self.leg_length**2 - h * h) if h <= self.leg_length else math.nan

    def sole(self, side: str) -> tuple[float, float, float, float]:
        """The sole outline of a side, in its foot frame [m]."""
        return self.sole_left if side == "left" else self.sole_right


@lru_cache(maxsize=4)
def leg_geometry(model: str = "nao_scale") -> LegGeometry:
    """The :class:`LegGeometry` of a model (a shipped one's name or a model folder; MuJoCo reads its robot file once)."""
    import mujoco

    from ..resources import model_folder, robot_file

    m = mujoco.MjModel.from_xml_path(str(robot_file(model_folder(model))))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    mujoco.mj_forward(m, d)

    def body_pos(name: str) -> np.ndarray:
        return m.body_pos[m.body(name).id]

    thigh = float(np.linalg.norm(body_pos("l_tibia")))  # hip pitch (l_thigh origin) to knee
    tibia = float(np.linalg.norm(body_pos("l_ankle")))  # knee to ankle pitch
    foot_height = float(-m.site_pos[m.site("l_sole").id][2])
    hip_z = float(d.xpos[m.body("l_thigh").id][2])
    com_z = float(d.subtree_com[m.body("torso").id][2])

    def outline(side: str) -> tuple[float, float, float, float]:
        g, s = m.geom(f"{side[0]}_sole"), m.site(f"{side[0]}_sole")
        centre = m.geom_pos[g.id][:2] - m.site_pos[s.id][:2]
        half = m.geom_size[g.id][:2]
        return (float(centre[0] - half[0]), float(centre[0] + half[0]), float(centre[1] - half[1]),
                float(centre[1] + half[1]))

    return LegGeometry(
        hip_offset_y=float(abs(body_pos("l_pelvis")[1])), leg_length=thigh + tibia, foot_height=foot_height,
        com_above_hip=com_z - hip_z, sole_left=outline("left"), sole_right=outline("right"),
    )


def _corners(step: Footstep, outline: tuple[float, float, float, float]) -> np.ndarray:
    """(4, 2) corners of a sole outline placed at a step, in the world [m]."""
    x0, x1, y0, y1 = outline
    local = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    return step.position_in_world + local @ rotation(step.yaw).T


def sole_penetration(a: np.ndarray, b: np.ndarray) -> float:
    """How deep two convex polygons (k, 2) overlap [m] (separating axes); <= 0 when apart."""
    depth = math.inf
    for poly in (a, b):
        edges = np.roll(poly, -1, axis=0) - poly
        for e in edges:
            n = np.array([-e[1], e[0]]) / np.hypot(*e)
            pa, pb = a @ n, b @ n
            depth = min(depth, min(pa.max(), pb.max()) - max(pa.min(), pb.min()))
    return float(depth)


def _turning_or(gait: Gait, key: str) -> str:
    return "gait.yaw_per_step" if gait.yaw_per_step != 0.0 else key


def gait_problem(steps: list[Footstep], gait: Gait, safety_zone: tuple[float, float, float, float] | None,
                 com_height: float, geometry: LegGeometry) -> tuple[str, str] | None:
    """The first thing the robot cannot do in a reference plan, as (key, message), or None.

    Args:
        steps: the reference footsteps (``reference_footsteps(gait)``), in the world.
        gait: the gait they come from (named in the message).
        safety_zone: ``mpc.safety_zone`` (x_min, x_max, inward_min, outward_max) [m], or None.
        com_height: the pendulum's CoM height [m].
        geometry: the model's :class:`LegGeometry`.
    """
    h = geometry.hip_height_above_ankle(com_height)
    r = geometry.reach(com_height)
    if not r > 0:
        return ("lipm.com_height", f"{com_height:g} m puts the hip axes {h:.4f} m above the ankles, beyond the legs' "
                f"length {geometry.leg_length:.4f} m (valid: at most {geometry.leg_length + geometry.com_above_hip + geometry.foot_height:.4f} m)")
    for prev, nxt in zip(steps, steps[1:]):
        pair = f"steps {prev.index} ({prev.side}) and {nxt.index} ({nxt.side})"
        rel = rotation(prev.yaw).T @ (nxt.position_in_world - prev.position_in_world)
        if safety_zone is not None:
            x0, x1, in0, out1 = safety_zone
            sign = 1.0 if nxt.side == "left" else -1.0  # outward is +y for a left foot
            outward = sign * rel[1] - gait.step_width
            if not x0 - 1e-9 <= rel[0] <= x1 + 1e-9:
                limit = f"x_max {x1:g}" if rel[0] > x1 else f"x_min {x0:g}"
                key = "gait.step_length" if not x0 <= gait.step_length <= x1 else _turning_or(gait, "gait.step_length")
                return (key, f"{getattr(gait, key.split('.')[1]):g}: step {nxt.index} lands {rel[0]:.4f} m ahead of "
                        f"step {prev.index} in its frame, outside mpc.safety_zone {limit} m (valid: a reference step "
                        f"inside the safety zone)")
            if not in0 - 1e-9 <= outward <= out1 + 1e-9:
                limit = f"outward_max {out1:g}" if outward > out1 else f"inward_min {in0:g}"
                key = "gait.step_lateral" if gait.step_lateral != 0.0 else _turning_or(gait, "gait.step_width")
                return (key, f"{getattr(gait, key.split('.')[1]):g}: step {nxt.index} lands {outward:+.4f} m outward of "
                        f"its nominal offset step_width = {gait.step_width:g} m from step {prev.index}, outside "
                        f"mpc.safety_zone {limit} m (valid: a reference step inside the safety zone)")
        depth = sole_penetration(_corners(prev, geometry.sole(prev.side)), _corners(nxt, geometry.sole(nxt.side)))
        if depth > 0:
            key = _turning_or(gait, "gait.step_width")
            return (key, f"{getattr(gait, key.split('.')[1]):g}: the soles of {pair} overlap by {depth * 1e3:.1f} mm "
                    f"(valid: sole outlines apart; widen gait.step_width or turn less per step)")
        left, right = (prev, nxt) if prev.side == "left" else (nxt, prev)
        yaw_pelvis = (left.yaw + right.yaw) / 2
        gap = left.position_in_world - right.position_in_world - rotation(yaw_pelvis) @ np.array([0.0, 2 * geometry.hip_offset_y])
        if float(np.hypot(*gap)) > 2 * r:
            key = "gait.step_length" if abs(gap[0]) >= abs(gap[1]) else ("gait.step_lateral" if gait.step_lateral else "gait.step_width")
            return (key, f"{getattr(gait, key.split('.')[1]):g}: {pair} are {np.hypot(*gap):.4f} m apart hip to hip, beyond "
                    f"the legs' reach 2 r = {2 * r:.4f} m (r = sqrt(L^2 - h^2), L = {geometry.leg_length:.4f} m thigh + "
                    f"tibia, h = {h:.4f} m hip above ankle at lipm.com_height {com_height:g} m)")
    return None


def clip_to_envelope(name: str, value: float) -> float:
    """``value`` of a gait key of :data:`ENVELOPE` clipped to the envelope."""
    lo, hi = ENVELOPE[name]
    return min(max(value, lo), hi)


#: The walk-command keys of ``[gait]`` and the step key each one sets.
COMMAND_KEYS = {"vx": "step_length", "vy": "step_lateral", "yaw_rate": "yaw_per_step"}
_UNITS = {"vx": "m/s", "vy": "m/s", "yaw_rate": "rad/s", "step_length": "m", "step_lateral": "m", "yaw_per_step": "rad"}


def walk_command(gait_raw: dict, given: dict, T: float) -> tuple[dict, list[str], tuple[str, str] | None]:
    """The ``Gait`` keyword arguments of a ``[gait]`` table, a walk command turned into steps.

    Args:
        gait_raw: the validated ``[gait]`` table with its defaults (``vx``, ``vy``, ``yaw_rate``
            None when not given).
        given: the keys the scenario itself set in ``[gait]`` (to refuse a velocity and the step
            it would set given together).
        T: the MPC sampling period [s]; one step lasts (ss_samples + ds_samples) T.

    Returns (keyword arguments of ``Gait``, notes: one line per velocity clipped to
    :data:`ENVELOPE`, problem: (key, message) or None).
    """
    kwargs = {k: v for k, v in gait_raw.items() if k not in COMMAND_KEYS}
    command = {k: gait_raw.get(k) for k in COMMAND_KEYS if gait_raw.get(k) is not None}
    if not command:
        return kwargs, [], None
    for k in command:
        if COMMAND_KEYS[k] in given:
            return kwargs, [], (f"gait.{k}", f"given with gait.{COMMAND_KEYS[k]} (valid: one of the two)")
    from ..planning.footsteps import gait_from_command

    period = (gait_raw["ss_samples"] + gait_raw["ds_samples"]) * T
    steps = gait_from_command(command.get("vx", 0.0), command.get("vy", 0.0), command.get("yaw_rate", 0.0), period)
    notes = []
    for k, v in command.items():
        name = COMMAND_KEYS[k]
        clipped = clip_to_envelope(name, steps[name])
        if clipped != steps[name]:
            factor = 1.0 if name == "step_length" else 2.0  # lateral and yaw: every two steps
            notes.append(f"gait.{k}: {v:g} {_UNITS[k]} asks {name} = {steps[name]:.4g} {_UNITS[name]}, clipped to the walk "
                         f"envelope's {clipped:g} {_UNITS[name]} ({clipped / (factor * period):.4g} {_UNITS[k]})")
        kwargs[name] = clipped
    return kwargs, notes, None
