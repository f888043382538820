"""The recorder's per-tick copy, compiled: one call instead of a dozen numpy assignments."""

from __future__ import annotations

import numba

from ..plants.contact_kernels import tilt_degrees

# Columns of the per-tick float buffer (``Recorder._values``, one row per tick; NaN: not there).
COM, COM_VEL, COM_PLANNED = slice(0, 3), slice(3, 6), slice(6, 9)  # (3,) each, world [m], [m/s]
ZMP_PLANNED, ZMP_MEASURED = slice(9, 11), slice(11, 13)  # (2,) each, world [m]
MARGIN, TILT, IK_US, N_VALUES = 13, 14, 15, 16  # [m], [deg], [us]


@numba.njit(cache=True)
def buffer_tick(i, t, xpos, xquat, xmat, subtree_com, subtree_linvel, torso, com_planned, zmp_planned, ik_us,
                zmp_measured, margin, times, pos, quat, values):
    """Row i of the recorder's buffers at time t [s]: the poses of bodies 1.. (MuJoCo's ``xpos``
    (nbody, 3) and ``xquat`` (nbody, 4) w, x, y, z, in the world), and into ``values`` (see the
    columns above) the CoM and its velocity (``subtree_com[1]``, ``subtree_linvel[1]``), the
    torso's tilt from ``xmat[torso]`` (its z axis' world z), the planned CoM (3,) and ZMP (2,), the
    IK's time [us], the measured ZMP (2,) and its margin [m] (NaN where a tick has none).
    Raises ValueError for a planned CoM or a ZMP of another length (numba does not check bounds)."""
    if com_planned.shape[0] != 3 or zmp_planned.shape[0] != 2 or zmp_measured.shape[0] != 2:
        raise ValueError("buffer_tick: the planned CoM must be (3,), the ZMPs (2,)")
    times[i] = t
    pos[i] = xpos[1:]
    quat[i] = xquat[1:]
    v = values[i]
    v[COM] = subtree_com[1]
    v[COM_VEL] = subtree_linvel[1]
    v[COM_PLANNED] = com_planned
    v[ZMP_PLANNED] = zmp_planned
    v[ZMP_MEASURED] = zmp_measured
    v[MARGIN] = margin
    v[TILT] = tilt_degrees(xmat[torso, 8])
    v[IK_US] = ik_us
