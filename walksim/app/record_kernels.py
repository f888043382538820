"""The recorder's per-tick copy, compiled: one call instead of a dozen numpy assignments."""

from __future__ import annotations

import math

import numba

# Columns of the per-tick float buffer (``Recorder._values``, one row per tick; NaN: not there).
COM, COM_VEL, COM_PLANNED = slice(0, 3), slice(3, 6), slice(6, 9)  # (3,) each, world [m], [m/s]
ZMP_PLANNED, ZMP_MEASURED = slice(9, 11), slice(11, 13)  # (2,) each, world [m]
MARGIN, TILT, IK_US, N_VALUES = 13, 14, 15, 16  # [m], [deg], [us]
RAD_TO_DEG = 180.0 / math.pi  # (math.degrees' factor: the same product)


@numba.njit(cache=True)
def buffer_tick(i, t, xpos, xquat, xmat, subtree_com, subtree_linvel, torso, com_planned, zmp_planned, ik_us,
                zmp_measured, margin, times, pos, quat, values):
    """Row i of the recorder's buffers at time t [s]: the poses of bodies 1.. (MuJoCo's ``xpos``
    (nbody, 3) and ``xquat`` (nbody, 4) w, x, y, z, in the world), and into ``values`` (see the
    columns above) the CoM and its velocity (``subtree_com[1]``, ``subtree_linvel[1]``), the
    torso's tilt from ``xmat[torso]`` (its z axis' world z), the planned CoM (3,) and ZMP (2,), the
    IK's time [us], the measured ZMP (2,) and its margin [m] (NaN where a tick has none)."""
    times[i] = t
    pos[i] = xpos[1:]
    quat[i] = xquat[1:]
    v = values[i]
    for j in range(3):
        v[j] = subtree_com[1, j]
        v[3 + j] = subtree_linvel[1, j]
        v[6 + j] = com_planned[j]
    for j in range(2):
        v[9 + j] = zmp_planned[j]
        v[11 + j] = zmp_measured[j]
    v[13] = margin
    v[14] = math.acos(min(max(xmat[torso, 8], -1.0), 1.0)) * RAD_TO_DEG
    v[15] = ik_us
