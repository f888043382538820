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


def build_window(
    k: int,
    N: int,
    timeline: Timeline,
    steps: list[Footstep],
    planned: np.ndarray,
    params: MpcParams,
    variable_feet: bool,
    step_width: float,
    T: float,
) -> Window:
    """The window at sample k.

    Args:
        planned: (n_steps, 2) where each step is: the landing point of a landed step, the latest
            plan of the others [m].
        variable_feet: whether the steps that have not landed are QP variables.
    """
    touchdown = timeline.touchdown
    landed = touchdown <= k
    present: list[int] = []
    rows = []
    for j in range(k + 1, k + N + 1):
        kind, i, theta = timeline.phase(j)
        rows.append((kind, i, theta))
        for m in (i, i + 1) if kind == DS else (i,):
            if m not in present:
                present.append(m)
    variable = [m for m in sorted(present) if variable_feet and not landed[m]]
    var_index = {m: n for n, m in enumerate(variable)}

    def fixed_position(m: int) -> np.ndarray:
        return steps[m].position_in_world if m in var_index else planned[m]

    def ref_position(m: int) -> np.ndarray:
        # ZMP reference: landed feet where they are, the others on their reference (Sec. V).
        return planned[m] if landed[m] else steps[m].position_in_world

    boxes = {m: params.zmp_box(steps[m].side) for m in present}
    centres = {
        m: ref_position(m) + rotation(steps[m].yaw) @ np.array([(b[0] + b[1]) / 2, (b[2] + b[3]) / 2])
        for m, b in boxes.items()
    }
    yaw = np.zeros(N)
    lo = np.zeros((N, 2))
    hi = np.zeros((N, 2))
    centre = np.zeros((N, 2))
    coef = np.zeros((N, len(variable)))
    ff = np.zeros(N, dtype=bool)
    ff_box = np.zeros(N, dtype=bool)
    ff_dir = np.zeros((N, 2))
    zmp_ref = np.zeros((N, 2))
    for n, (kind, i, theta) in enumerate(rows):
        b = boxes[i]
        yaw[n] = steps[i].yaw
        if kind == SS:
            lo[n], hi[n] = b[[0, 2]], b[[1, 3]]
            centre[n] = fixed_position(i)
            if i in var_index:
                coef[n, var_index[i]] = 1.0
            zmp_ref[n] = centres[i]
            continue
        margin = params.ds_margin
        lo[n], hi[n] = b[[0, 2]] + margin, b[[1, 3]] - margin
        zmp_ref[n] = (1 - theta) * centres[i] + theta * centres[i + 1]
        if landed[i] and landed[i + 1] and (n == 0 or ff[n - 1] or ff_box[n - 1]):
            # F-F: the box of foot i swept towards foot i + 1 by a free theta in [0, theta_max].
            centre[n] = planned[i]
            sweep = planned[i + 1] - planned[i]
            sweep_local = rotation(yaw[n]).T @ sweep * params.theta_max
            if abs(sweep_local[0]) <= 1e-12:
                # Feet side by side: the swept box is a box, no theta needed.
                ff_box[n] = True
                lo[n, 1] += min(sweep_local[1], 0.0)
                hi[n, 1] += max(sweep_local[1], 0.0)
            else:
                ff[n] = True
                ff_dir[n] = sweep
            continue
        centre[n] = (1 - theta) * fixed_position(i) + theta * fixed_position(i + 1)
        if i in var_index:
            coef[n, var_index[i]] = 1 - theta
        if i + 1 in var_index:
            coef[n, var_index[i + 1]] = theta

    swing = -1
    swing_lo = np.full(2, -np.inf)
    swing_hi = np.full(2, np.inf)
    kind_now, i_now, _ = timeline.phase(k)
    if kind_now == SS and i_now + 1 in var_index and timeline.liftoff[i_now - 1] <= k:
        swing = var_index[i_now + 1]
        step = params.max_swing_speed * T
        offset = planned[i_now + 1] - steps[i_now + 1].position_in_world
        swing_lo, swing_hi = offset - step, offset + step

    zones = []
    if variable_feet and params.safety_zone is not None:
        x0, x1, in0, out1 = params.safety_zone
        for m in sorted(present):
            nxt = m + 1
            if nxt not in var_index or m not in present:
                continue
            left = steps[m].side == "left"
            nominal = np.array([0.0, -step_width if left else step_width])
            ylo, yhi = (-out1, -in0) if left else (in0, out1)
            zones.append(
                SafetyZone(
                    prev_var=var_index.get(m, -1),
                    prev_fixed=fixed_position(m),
                    next_var=var_index[nxt],
                    next_fixed=fixed_position(nxt),
                    yaw=steps[m].yaw,
                    lo=nominal + np.array([x0, ylo]),
                    hi=nominal + np.array([x1, yhi]),
                )
            )
    reference = np.array([steps[m].position_in_world for m in variable]).reshape(-1, 2)
    return Window(
        k, yaw, lo, hi, centre, coef, ff, ff_dir, params.theta_max, zmp_ref, variable,
        reference, swing, swing_lo, swing_hi, zones,
    )


def zmp_violation(window: Window, zmp: np.ndarray, dF: np.ndarray, theta: np.ndarray) -> float:
    """Largest violation [m] of the ZMP boxes of the window by a plan.

    Args:
        zmp: (N, 2) ZMP samples in the world; dF: (m_v, 2) step displacements; theta: (n_ff,).
    """
    p = window.centre + window.coef @ dF.reshape(-1, 2)
    ff_theta = np.zeros(window.N)
    ff_theta[window.ff] = theta
    p = p + window.ff_dir * ff_theta[:, None]
    c, s = np.cos(window.yaw), np.sin(window.yaw)
    d = zmp - p
    local = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])
    return float(max(np.max(window.lo - local), np.max(local - window.hi), 0.0))
