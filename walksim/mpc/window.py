"""The constraints of one preview window, independent of the choice of decision variables.

For each sample k = 1..N of the window the ZMP must satisfy (7) or (11):

    lo_k <= R_k^T (z_k - p_k) <= hi_k,
    p_k = centre_k + sum_j coef[k, j] dF_j + ff_dir_k theta_k

where dF_j is the displacement of variable step j from its reference (8), coef holds the weights
of (17) (1 in single support, 1 - theta and theta in double support), and theta_k is the free
theta of an F-F double support (III-B.1: the window starts in double support on two landed feet).
The safety zones (13) bound R_m^T (F_{m+1} - F_m) in a box around the nominal offset O_L.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..footsteps import DS, SS, Footstep, Timeline, rotation
from .params import MpcParams


@dataclass
class SafetyZone:
    """lo <= R(yaw)^T (F_next - F_prev) <= hi, each foot fixed (var = -1) or variable.

    ``*_fixed`` is the fixed position, or the reference of a variable step, in the world [m].
    """

    prev_var: int
    prev_fixed: np.ndarray
    next_var: int
    next_fixed: np.ndarray
    yaw: float
    lo: np.ndarray
    hi: np.ndarray


@dataclass
class Window:
    """One preview window (see the module docstring); world frame, metres, radians.

    Attributes:
        k: global sample index of the current state (time k T).
        yaw: (N,) yaw of each sample's box frame.
        lo, hi: (N, 2) box around p_k in that frame.
        centre: (N, 2) fixed part of p_k.
        coef: (N, m_v) weights of each variable step.
        ff: (N,) bool, samples of an F-F double support (free theta).
        ff_dir: (N, 2) F_{i+1} - F_i on F-F samples, zero elsewhere.
        theta_max: bound of a free theta.
        zmp_ref: (N, 2) ZMP reference.
        variable_steps: global indices of the m_v variable steps.
        reference: (m_v, 2) reference positions of the variable steps.
        swing: index into variable_steps of the step in swing, or -1.
        swing_lo, swing_hi: (2,) bounds on the swing step's displacement dF from its reference.
        zones: the safety-zone constraints.
    """

    k: int
    yaw: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    centre: np.ndarray
    coef: np.ndarray
    ff: np.ndarray
    ff_dir: np.ndarray
    theta_max: float
    zmp_ref: np.ndarray
    variable_steps: list[int]
    reference: np.ndarray
    swing: int
    swing_lo: np.ndarray
    swing_hi: np.ndarray
    zones: list[SafetyZone]

    @property
    def N(self) -> int:
        return len(self.yaw)

    @property
    def n_ff(self) -> int:
        return int(self.ff.sum())


@dataclass(frozen=True)
class StepTable:
    """Per-step constants of a footstep plan, as arrays over the steps (n_steps, ...)."""

    reference: np.ndarray  # (n, 2) reference positions in the world [m]
    yaw: np.ndarray  # (n,) [rad]
    left: np.ndarray  # (n,) bool
    box: np.ndarray  # (n, 4) ZMP box (x_min, x_max, y_min, y_max) in the foot frame [m]
    box_centre_offset: np.ndarray  # (n, 2) box centre minus foot point, in the world [m]

    @classmethod
    def build(cls, steps: list[Footstep], params: MpcParams) -> "StepTable":
        box = np.array([params.zmp_box(s.side) for s in steps])
        offset = np.array(
            [rotation(s.yaw) @ np.array([(b[0] + b[1]) / 2, (b[2] + b[3]) / 2]) for s, b in zip(steps, box)]
        )
        return cls(
            np.array([s.position_in_world for s in steps]),
            np.array([s.yaw for s in steps]),
            np.array([s.side == "left" for s in steps]),
            box,
            offset,
        )


def build_window(
    k: int,
    N: int,
    timeline: Timeline,
    table: StepTable,
    planned: np.ndarray,
    params: MpcParams,
    variable_feet: bool,
    step_width: float,
    T: float,
) -> Window:
    """The window at sample k.

    Args:
        table: the per-step constants of the plan.
        planned: (n_steps, 2) where each step is: the landing point of a landed step, the latest
            plan of the others [m].
        variable_feet: whether the steps that have not landed are QP variables.
    """
    last = len(timeline.kind) - 1
    idx = np.minimum(np.arange(k + 1, k + N + 1), last)
    kind = timeline.kind[idx]
    first = timeline.step[idx]
    theta = timeline.theta[idx]
    ds = kind == DS
    second = np.where(ds, first + 1, first)
    landed = timeline.touchdown <= k
    present = np.arange(first[0], second[-1] + 1)  # the timeline is monotone: a contiguous range
    variable = present[~landed[present]] if variable_feet else present[:0]
    var_index = -np.ones(len(landed), dtype=int)
    var_index[variable] = np.arange(len(variable))

    # Fixed part of each step's position: its reference if variable, else where it is.
    fixed_pos = planned.copy()
    fixed_pos[variable] = table.reference[variable]
    # ZMP reference: landed feet where they are, the others on their reference (Sec. V).
    ref_pos = np.where(landed[:, None], planned, table.reference) + table.box_centre_offset

    yaw = table.yaw[first]
    box = table.box[first]
    lo = box[:, [0, 2]].copy()
    hi = box[:, [1, 3]].copy()
    lo[ds] += params.ds_margin
    hi[ds] -= params.ds_margin
    w1 = np.where(ds, 1.0 - theta, 1.0)
    w2 = np.where(ds, theta, 0.0)
    centre = w1[:, None] * fixed_pos[first] + w2[:, None] * fixed_pos[second]
    zmp_ref = w1[:, None] * ref_pos[first] + w2[:, None] * ref_pos[second]
    coef = np.zeros((N, len(variable)))
    rows = np.arange(N)
    v1, v2 = var_index[first], var_index[second]
    coef[rows[v1 >= 0], v1[v1 >= 0]] += w1[v1 >= 0]
    m2 = ds & (v2 >= 0)
    coef[rows[m2], v2[m2]] += w2[m2]

    # F-F (III-B.1): double support on two landed feet, i.e. the one the window starts in.
    # The box of foot i is swept towards foot i + 1 by a free theta in [0, theta_max]; when the
    # feet stand side by side the swept box is itself a box and no theta is needed.
    ff = np.zeros(N, dtype=bool)
    ff_dir = np.zeros((N, 2))
    for n in np.flatnonzero(ds & landed[first] & landed[np.minimum(second, len(landed) - 1)]):
        i = first[n]
        centre[n] = planned[i]
        coef[n] = 0.0
        sweep = planned[i + 1] - planned[i]
        sweep_local = rotation(yaw[n]).T @ sweep * params.theta_max
        if abs(sweep_local[0]) <= 1e-12:
            lo[n, 1] += min(sweep_local[1], 0.0)
            hi[n, 1] += max(sweep_local[1], 0.0)
        else:
            ff[n] = True
            ff_dir[n] = sweep

    swing = -1
    swing_lo = np.full(2, -np.inf)
    swing_hi = np.full(2, np.inf)
    kind_now, i_now, _ = timeline.phase(k)
    if kind_now == SS and var_index[min(i_now + 1, len(landed) - 1)] >= 0 and timeline.liftoff[i_now - 1] <= k:
        swing = int(var_index[i_now + 1])
        step = params.max_swing_speed * T
        offset = planned[i_now + 1] - table.reference[i_now + 1]
        swing_lo, swing_hi = offset - step, offset + step

    zones = []
    if params.safety_zone is not None and len(variable):
        x0, x1, in0, out1 = params.safety_zone
        for nxt in variable:
            m = nxt - 1
            if m not in present:
                continue
            left = bool(table.left[m])
            nominal = np.array([0.0, -step_width if left else step_width])
            ylo, yhi = (-out1, -in0) if left else (in0, out1)
            zones.append(
                SafetyZone(
                    prev_var=int(var_index[m]),
                    prev_fixed=fixed_pos[m],
                    next_var=int(var_index[nxt]),
                    next_fixed=fixed_pos[nxt],
                    yaw=float(table.yaw[m]),
                    lo=nominal + np.array([x0, ylo]),
                    hi=nominal + np.array([x1, yhi]),
                )
            )
    return Window(
        k, yaw, lo, hi, centre, coef, ff, ff_dir, params.theta_max, zmp_ref, variable.tolist(),
        table.reference[variable], swing, swing_lo, swing_hi, zones,
    )


@dataclass
class FfHull:
    """The exact region of an F-F sample without theta: its box swept by theta in [0, theta_max].

    In the box frame, relative to the sample's centre: the bounding box ``lo <= q <= hi`` (2,) of
    the swept box and the slab ``slab_lo <= normal^T q <= slab_hi`` across the sweep; their
    intersection is the swept box itself (a hexagon: the Minkowski sum of a box and a segment).
    """

    sample: int
    lo: np.ndarray
    hi: np.ndarray
    normal: np.ndarray
    slab_lo: float
    slab_hi: float


def ff_hulls(window: Window) -> list[FfHull]:
    """The theta-free form of every F-F sample of the window (for the Z-space formulations)."""
    hulls = []
    for n in np.flatnonzero(window.ff):
        sweep = rotation(window.yaw[n]).T @ window.ff_dir[n] * window.theta_max
        lo, hi = window.lo[n], window.hi[n]
        normal = np.array([-sweep[1], sweep[0]]) / np.hypot(*sweep)
        corners = np.array([[lo[0], lo[1]], [lo[0], hi[1]], [hi[0], lo[1]], [hi[0], hi[1]]]) @ normal
        hulls.append(FfHull(int(n), lo + np.minimum(sweep, 0.0), hi + np.maximum(sweep, 0.0), normal,
                            float(corners.min()), float(corners.max())))
    return hulls


def zmp_violation(window: Window, zmp: np.ndarray, dF: np.ndarray) -> float:
    """Largest violation [m] of the ZMP regions of the window by a plan (F-F: the swept box).

    Args:
        zmp: (N, 2) ZMP samples in the world; dF: (m_v, 2) step displacements.
    """
    p = window.centre + window.coef @ dF.reshape(-1, 2)
    c, s = np.cos(window.yaw), np.sin(window.yaw)
    d = zmp - p
    local = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])
    lo, hi = window.lo.copy(), window.hi.copy()
    worst = 0.0
    for hull in ff_hulls(window):
        lo[hull.sample], hi[hull.sample] = hull.lo, hull.hi
        across = local[hull.sample] @ hull.normal
        worst = max(worst, hull.slab_lo - across, across - hull.slab_hi)
    return float(max(np.max(lo - local), np.max(local - hi), worst))
