"""The compiled kernel of ``MujocoPlant.step``: the actuator commands of each physics step of a
control tick (it runs at every tick; numpy's broadcast ramp and its temporaries cost several
microseconds). numpy and numba only, so that the wheel's build compiles it ahead of time
(``walksim._aot``) without MuJoCo."""

from __future__ import annotations

import numba


@numba.njit(cache=True)
def actuator_commands(out, joint_targets, joint_velocities, joint_torques, servo_lead, compliance, h, ramp):
    """Write the actuator commands [rad] of a tick's physics steps into ``out`` (rows, nu).

    Row s is ``joint_targets + servo_lead * joint_velocities`` (+ ``compliance * joint_torques``
    unless ``joint_torques`` is empty), plus ``(s * h) * joint_velocities`` if ``ramp``: each
    element rounded as numpy rounds that expression (a product, then the sums left to right; no
    fused multiply-add), so that the commands equal numpy's to the bit.

    Args:
        out: (rows, nu) the commands, one row per physics step (one row if not ``ramp``).
        joint_targets, joint_velocities: (nu,) [rad, rad/s]; joint_torques: (nu,) [N m] or (0,).
        servo_lead: (nu,) [s] the servos' damping over their gain; compliance: (nu,) [rad / (N m)].
        h: [s] the physics step.
        ramp: whether the targets move on at the velocities from step to step.
    """
    nu = joint_targets.shape[0]
    torques = joint_torques.shape[0] > 0
    for j in range(nu):
        target = joint_targets[j] + servo_lead[j] * joint_velocities[j]
        if torques:
            target += compliance[j] * joint_torques[j]
        if ramp:  # row 0 too: + 0 * velocities turns -0 into +0 and an infinite velocity into NaN, as numpy's
            for s in range(out.shape[0]):
                out[s, j] = target + (s * h) * joint_velocities[j]
        else:
            out[0, j] = target
