"""The interface between a controller and the plant it drives.

A plant turns a ``Command`` into motion and reports a ``Measurement``: only what a robot could
measure. What it knows beyond that (the push schedule, contact geometry, fall criteria, the body
poses a viewer draws) stays with the plant and reaches observers, never the controller.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np


@dataclass(frozen=True)
class FallCriteria:
    """When a plant has fallen (a scenario's ``fall`` section).

    Attributes:
        capture_point_margin: [m] the ideal plant falls once its capture point is this far
            outside every foot of the horizon.
        tilt_max: [deg] the robot falls once its torso tilts more than this.
        com_height_ratio: the robot falls once its CoM is lower than this fraction of its height
            at the start.
    """

    capture_point_margin: float = 0.10
    tilt_max: float = 45.0
    com_height_ratio: float = 0.6


@dataclass
class Measurement:
    """What the plant's sensors give at one instant. A plant fills the fields it has.

    Attributes:
        time: [s] since the start.
        base_position_in_world: (3,) [m] of the floating base (the robot's root body).
        base_quaternion_in_world: (4,) w, x, y, z of the base's orientation.
        base_linear_velocity_in_world: (3,) [m/s].
        base_angular_velocity_in_base: (3,) [rad/s], as a gyroscope on the base measures it.
        joint_positions, joint_velocities: (nu,) [rad, rad/s] of the actuated joints, in actuator
            order.
        sole_force: side -> normal force carried by that sole [N] (force sensors in the soles).
        com_state_in_world: (3, 2) position, velocity, acceleration of the CoM in x and y
            [m, m/s, m/s^2]: the ideal LIPM plant's whole state.
    """

    time: float
    base_position_in_world: np.ndarray | None = None
    base_quaternion_in_world: np.ndarray | None = None
    base_linear_velocity_in_world: np.ndarray | None = None
    base_angular_velocity_in_base: np.ndarray | None = None
    joint_positions: np.ndarray | None = None
    joint_velocities: np.ndarray | None = None
    sole_force: dict[str, float] = field(default_factory=dict)
    com_state_in_world: np.ndarray | None = None


@dataclass
class PlanSummary:
    """What a controller planned at one tick, for observers (recordings, probes, the result).

    Attributes:
        replanned: whether the MPC re-planned at this tick.
        found: whether that re-plan's QP was solved (True when it did not re-plan).
        status: the solver's status of that re-plan ("" when it did not re-plan).
        mpc_us: wall time of that re-plan [us] (0 when it did not re-plan).
        failures: QPs of that re-plan that failed (a formulation's footstep QP and its CoM plan).
        com_in_world: (3,) the planned CoM now [m].
        zmp_in_world: (2,) the planned ZMP now [m].
        ik_us, ik_residual: the IK's solve time [us] and residual [m] (robot only).
        xi_bound, xi_bound_us: the least xi of l1 or linf that keeps every step of that re-plan's
            window on its reference (Sec. V-E, ``planning.mpc.xibound``; None when not computed)
            and the time it took [us].
        plan: the pattern generator's latest solved ``Plan`` (or None).
        footholds: the ``Footholds`` of the run (or None).
    """

    replanned: bool = False
    found: bool = True
    status: str = ""
    mpc_us: float = 0.0
    failures: int = 0
    com_in_world: np.ndarray | None = None
    zmp_in_world: np.ndarray | None = None
    ik_us: float | None = None
    ik_residual: float | None = None
    xi_bound: float | None = None
    xi_bound_us: float = 0.0
    plan: Any = None
    footholds: Any = None


@dataclass
class Command:
    """What a controller asks of the plant until its next tick. A plant reads the fields it uses.

    Attributes:
        joint_targets: (nu,) position targets [rad] of the actuated joints, in actuator order.
        joint_velocities: (nu,) [rad/s] the targets' rate of change: the servos lead by it (their
            damping over their gain) and, between two ticks, the targets move on at it.
        joint_torques: (nu,) [N m] feed-forward torques of the actuated joints (None: none); a
            position servo takes them as a target offset torque / kp.
        com_jerk: (2,) [m/s^3] the CoM jerk over the period (ideal LIPM plant).
        footholds_in_world: the feet the plan puts on the floor over its horizon, as
            (centre (2,) [m], yaw [rad], ZMP box (x_min, x_max, y_min, y_max) [m]) (ideal plant:
            it has no feet of its own, its fall criterion is the capture point against these).
        plan: what the controller planned, for observers (None for a controller without a plan).
    """

    joint_targets: np.ndarray | None = None
    joint_velocities: np.ndarray | None = None
    joint_torques: np.ndarray | None = None
    com_jerk: np.ndarray | None = None
    footholds_in_world: list[tuple[np.ndarray, float, np.ndarray]] = field(default_factory=list)
    plan: PlanSummary | None = None


class Plant(Protocol):
    """What ``walksim.simulate`` drives. ``timestep`` [s] is the plant's own integration step (a
    controller's period is a whole number of them); ``pushes`` its push schedule."""

    timestep: float
    pushes: list

    def reset(self) -> Measurement:
        """Back to the initial state; its measurement at time 0."""

    def step(self, command: Command, until: float) -> Measurement:
        """Apply ``command`` from the current time until ``until`` [s]; the measurement then."""

    def fallen(self) -> str | None:
        """Why the robot has fallen (one phrase), or None."""

    def contact(self) -> Any:
        """What the plant senses of its contacts now (for observers), or None."""

    def com_in_world(self) -> np.ndarray:
        """The CoM now as the plant has it, (2,) or (3,) [m] (for observers and the result)."""
