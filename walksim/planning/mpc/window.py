"""The constraints of one preview window, independent of the choice of decision variables.

For each sample k = 1..N of the window the ZMP must satisfy (7) or (11):

    lo_k <= R_k^T (z_k - p_k) <= hi_k,
    p_k = centre_k + sum_j coef[k, j] dF_j + ff_dir_k theta_k

where dF_j is the displacement of variable step j from its reference (8), coef holds the weights
of (17) (1 in single support, 1 - theta and theta in double support), and theta_k is the free
theta of an F-F double support (III-B.1: the window starts in double support on two landed feet).
The safety zones (13) bound R_m^T (F_{m+1} - F_m) in a box around the nominal offset O_L.

The arrays are computed by one compiled kernel (``window_arrays``): the pattern generator builds
a window every sample, and as numpy code this took longer than solving the QP.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from ..._aot import compiled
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


# Columns of Window.samples.
YAW, LO, HI, CENTRE, FF_DIR, HULL_LO, HULL_HI, SLAB_NORMAL, SLAB_LO, SLAB_HI, ZMP_REF = 0, 1, 3, 5, 7, 9, 11, 13, 15, 16, 17
N_COLUMNS = 19
# Columns of Window.zone_table.
Z_PREV_VAR, Z_NEXT_VAR, Z_PREV_FIXED, Z_NEXT_FIXED, Z_YAW, Z_LO, Z_HI = 0, 1, 2, 4, 6, 7, 9
N_ZONE_COLUMNS = 11


@dataclass
class Window:
    """One preview window (see the module docstring); world frame, metres, radians.

    The per-sample quantities are columns of one array ``samples`` (N, 19) (the kernels read it
    whole); the properties below name them.

    Attributes:
        k: global sample index of the current state (time k T).
        samples: (N, 19) per-sample columns, see the properties.
        coef: (N, m_v) weights of each variable step.
        ff: (N,) bool, samples of an F-F double support (free theta).
        theta_max: bound of a free theta.
        variable_steps: (m_v,) global indices of the variable steps.
        reference: (m_v, 2) reference positions of the variable steps.
        swing: index into variable_steps of the step in swing, or -1.
        swing_box: (2, 2) rows lo, hi: bounds on the swing step's displacement dF from its
            reference (infinite if there is none).
        zone_table: (n_z, 11) the safety zones (see ``zones``).
        ff_rows: (n_r, 4) rows (k, a_x, a_y, b): a^T z_k <= b in the world [m], the F-F region of
            sample k as half-planes when ``MpcParams.double_support`` is "hull" or "two_theta"
            (empty for "swept"); those samples then have no free theta (``ff`` False) and their
            box columns hold the region's bounding box.
    """

    k: int
    samples: np.ndarray
    coef: np.ndarray
    ff: np.ndarray
    theta_max: float
    variable_steps: np.ndarray
    reference: np.ndarray
    swing: int
    swing_box: np.ndarray
    zone_table: np.ndarray
    ff_rows: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))

    @property
    def N(self) -> int:
        return len(self.samples)

    @property
    def n_ff(self) -> int:
        return int(self.ff.sum())

    @property
    def yaw(self) -> np.ndarray:
        """(N,) yaw of each sample's box frame."""
        return self.samples[:, YAW]

    @property
    def lo(self) -> np.ndarray:
        """(N, 2) lower corner of the box around p_k, in that frame."""
        return self.samples[:, LO : LO + 2]

    @property
    def hi(self) -> np.ndarray:
        """(N, 2) upper corner of the box around p_k."""
        return self.samples[:, HI : HI + 2]

    @property
    def centre(self) -> np.ndarray:
        """(N, 2) fixed part of p_k."""
        return self.samples[:, CENTRE : CENTRE + 2]

    @property
    def ff_dir(self) -> np.ndarray:
        """(N, 2) F_{i+1} - F_i on F-F samples, zero elsewhere."""
        return self.samples[:, FF_DIR : FF_DIR + 2]

    @property
    def hull_lo(self) -> np.ndarray:
        """(N, 2) the box without theta: on F-F samples the bounding box of the swept box."""
        return self.samples[:, HULL_LO : HULL_LO + 2]

    @property
    def hull_hi(self) -> np.ndarray:
        """(N, 2) upper corner of the box without theta."""
        return self.samples[:, HULL_HI : HULL_HI + 2]

    @property
    def slab_normal(self) -> np.ndarray:
        """(N, 2) on F-F samples the unit normal of the sweep in the box frame (zero elsewhere).

        The swept box is hull_lo <= q <= hull_hi and slab_lo <= slab_normal^T q <= slab_hi,
        q = R_k^T (z_k - p_k): a box swept along a segment is a hexagon.
        """
        return self.samples[:, SLAB_NORMAL : SLAB_NORMAL + 2]

    @property
    def slab_lo(self) -> np.ndarray:
        return self.samples[:, SLAB_LO]

    @property
    def slab_hi(self) -> np.ndarray:
        return self.samples[:, SLAB_HI]

    @property
    def zmp_ref(self) -> np.ndarray:
        """(N, 2) ZMP reference in the world."""
        return self.samples[:, ZMP_REF : ZMP_REF + 2]

    @property
    def swing_lo(self) -> np.ndarray:
        return self.swing_box[0]

    @property
    def swing_hi(self) -> np.ndarray:
        return self.swing_box[1]

    @property
    def zones(self) -> list[SafetyZone]:
        """The safety-zone constraints, one object each."""
        t = self.zone_table
        return [
            SafetyZone(int(r[Z_PREV_VAR]), r[Z_PREV_FIXED : Z_PREV_FIXED + 2], int(r[Z_NEXT_VAR]),
                       r[Z_NEXT_FIXED : Z_NEXT_FIXED + 2], float(r[Z_YAW]), r[Z_LO : Z_LO + 2], r[Z_HI : Z_HI + 2])
            for r in t
        ]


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
    touchdown: np.ndarray | None = None,
    swing_reach: float | None = None,
) -> Window:
    """The window at sample k.

    Args:
        table: the per-step constants of the plan.
        planned: (n_steps, 2) where each step is: the landing point of a landed step, the latest
            plan of the others [m].
        variable_feet: whether the steps that have not landed are QP variables.
        T: the time since the previous plan [s] (the swing foot's landing point may move by
            ``max_swing_speed * T``).
        touchdown: (n_steps,) sample at which each step landed or will land (default: the
            timeline's; earlier where a foot touched down early).
        swing_reach: the largest sideways distance [m] from the stance sole (in its frame) at which
            the swing leg can put its sole down (``walksim.reach``), or None: the safety zone of the
            step in swing is tightened to it on the outward side, never by more than the landing
            point may move in this plan (``max_swing_speed * T``), so the QP stays feasible.
    """
    zone = params.safety_zone
    out = _call_window_arrays(
        k, N, timeline.kind, timeline.step, timeline.theta, timeline.touchdown if touchdown is None else touchdown,
        timeline.liftoff,
        table.reference, table.yaw, table.left, table.box, table.box_centre_offset, planned,
        params.ds_margin, params.theta_max, variable_feet, params.max_swing_speed * T, step_width,
        zone is not None, np.zeros(4) if zone is None else np.asarray(zone, dtype=np.float64),
    )
    samples, coef, ff, variable, swing, swing_box, zone_table = out
    ff_rows = np.zeros((0, 4))
    if params.double_support != "swept":
        ff_rows = _ff_polygons(k, N, timeline, table, planned, params.double_support,
                               timeline.touchdown if touchdown is None else touchdown, samples, ff)
    if swing_reach is not None and swing >= 0:
        _call_bound_swing_zone(zone_table, swing, int(variable[swing]), planned, table.left, float(swing_reach),
                               params.max_swing_speed * T)
    return Window(k, samples, coef, ff, params.theta_max, variable, table.reference[variable], swing, swing_box,
                  zone_table, ff_rows)


def _ff_polygons(k, N, timeline, table, planned, mode, touchdown, samples, ff) -> np.ndarray:
    """The ``ff_rows`` of a window (see ``Window``); rewrites the F-F samples' columns in place.

    "hull": the convex hull of the two feet's ZMP boxes (4 to 8 edges). "two_theta": z in
    (B_i + theta_1 d) and in (B_{i+1} - theta_2 d), d = F_{i+1} - F_i, theta_1, theta_2 in [0, 1]
    (III-B.1); the two thetas act on separate constraints, so they are eliminated exactly: z in
    the hull of B_i and B_i + d and in the hull of B_{i+1} and B_{i+1} - d.
    """
    last = len(timeline.kind) - 1
    rows = []
    for n in range(N):
        j = min(k + 1 + n, last)
        i = int(timeline.step[j])
        if timeline.kind[j] != DS or i + 1 >= len(planned) or touchdown[i] > k or touchdown[i + 1] > k:
            continue
        first = _box_corners(planned[i], table.yaw[i], table.box[i])
        second = _box_corners(planned[i + 1], table.yaw[i + 1], table.box[i + 1])
        if mode == "hull":
            polygons = [np.vstack([first, second])]
        else:
            d = planned[i + 1] - planned[i]
            polygons = [np.vstack([first, first + d]), np.vstack([second, second - d])]
        vertices = []
        for points in polygons:
            normals, offsets, hull = _half_planes(points)
            rows.extend([n, a[0], a[1], b] for a, b in zip(normals, offsets))
            vertices.append(hull)
        # The sample's box columns: the region's bounding box in the first foot's frame, centred on it.
        region = _intersection_vertices(vertices) if len(vertices) > 1 else vertices[0]
        local = (region - planned[i]) @ rotation(table.yaw[i])
        lo, hi = local.min(axis=0), local.max(axis=0)
        row = samples[n]
        row[YAW] = table.yaw[i]
        row[CENTRE : CENTRE + 2] = planned[i]
        row[LO : LO + 2], row[HI : HI + 2] = lo, hi
        row[HULL_LO : HULL_LO + 2], row[HULL_HI : HULL_HI + 2] = lo, hi
        row[FF_DIR : FF_DIR + 2] = 0.0
        row[SLAB_NORMAL : SLAB_NORMAL + 2] = 0.0
        row[SLAB_LO] = row[SLAB_HI] = 0.0
        ff[n] = False
    return np.array(rows, dtype=np.float64).reshape(-1, 4)


def polygon_vertices(rows: np.ndarray, reach: float = 10.0) -> np.ndarray:
    """Vertices (v, 2) [m] of the polygon {z: a^T z <= b} of rows (r, 3) (a_x, a_y, b), for
    instance ``Window.ff_rows[:, 1:]`` of one sample (bounded within ``reach`` of the origin)."""
    region = np.array([[-reach, -reach], [reach, -reach], [reach, reach], [-reach, reach]])
    for a0, a1, b in rows:
        a = np.array([a0, a1])
        out = []
        for p, q in zip(region, np.roll(region, -1, axis=0)):
            fp, fq = a @ p - b, a @ q - b
            if fp <= 0:
                out.append(p)
            if fp * fq < 0:
                out.append(p + (q - p) * fp / (fp - fq))
        region = np.array(out).reshape(-1, 2)
    return region


def _box_corners(position: np.ndarray, yaw: float, box: np.ndarray) -> np.ndarray:
    """(4, 2) corners in the world [m] of a ZMP box (x_min, x_max, y_min, y_max) of a foot."""
    x0, x1, y0, y1 = box
    return position + np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]) @ rotation(yaw).T


def _half_planes(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(normals (e, 2), offsets (e,), vertices (e, 2)) of the convex hull of points (p, 2):
    the hull is {z: normals @ z <= offsets}, unit outward normals, vertices counter-clockwise."""
    pts = sorted(map(tuple, np.round(points, 15)))
    if len(pts) < 3:
        raise ValueError("a hull needs three points")

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:  # Andrew's monotone chain; collinear points are dropped
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-15:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-15:
            upper.pop()
        upper.append(p)
    hull = np.array(lower[:-1] + upper[:-1])
    edges = np.roll(hull, -1, axis=0) - hull
    normals = np.column_stack([edges[:, 1], -edges[:, 0]]) / np.linalg.norm(edges, axis=1)[:, None]
    return normals, np.einsum("ij,ij->i", normals, hull), hull


def _intersection_vertices(polygons: list[np.ndarray]) -> np.ndarray:
    """Vertices (v, 2) of the intersection of convex polygons given by their vertices (CCW)."""
    region = polygons[0]
    for clip in polygons[1:]:
        normals, offsets, _ = _half_planes(clip)
        for a, b in zip(normals, offsets):  # Sutherland-Hodgman against each half-plane
            out = []
            for p, q in zip(region, np.roll(region, -1, axis=0)):
                fp, fq = a @ p - b, a @ q - b
                if fp <= 0:
                    out.append(p)
                if fp * fq < 0:
                    out.append(p + (q - p) * fp / (fp - fq))
            region = np.array(out)
    return region


@numba.njit(cache=True)
def _py_max(a, b):
    """Python's ``max(a, b)``: a unless b > a (the same zero's sign on a tie)."""
    return b if b > a else a


@numba.njit(cache=True)
def _py_min(a, b):
    """Python's ``min(a, b)``: a unless b < a."""
    return b if b < a else a


@numba.njit(cache=True)
def bound_swing_zone(zone_table, swing, step, planned, left, reach, swing_step):
    """Tighten, in place, the outward sideways bound of the safety zone between the stance step
    (step - 1) and the step in swing (``step``, variable ``swing``), rows of zone_table (n_z, 11),
    to ``reach`` [m], but not below the landing point's present distance less ``swing_step`` [m]
    (how far it may move now). One kernel for ``build_window`` and ``fused_variable``, so that the
    two paths bound the zone with the same operations."""
    for z in range(zone_table.shape[0]):
        if int(zone_table[z, Z_NEXT_VAR]) != swing or int(zone_table[z, Z_PREV_VAR]) >= 0:
            continue
        c, s = np.cos(zone_table[z, Z_YAW]), np.sin(zone_table[z, Z_YAW])
        d0 = planned[step, 0] - planned[step - 1, 0]
        d1 = planned[step, 1] - planned[step - 1, 1]
        now = abs(-s * d0 + c * d1)
        bound = _py_max(reach, now - swing_step)
        if left[step - 1]:
            zone_table[z, Z_LO + 1] = _py_min(_py_max(zone_table[z, Z_LO + 1], -bound), zone_table[z, Z_HI + 1])
        else:
            zone_table[z, Z_HI + 1] = _py_max(_py_min(zone_table[z, Z_HI + 1], bound), zone_table[z, Z_LO + 1])


@numba.njit(cache=True)
def window_arrays(k, N, kinds, steps, thetas, touchdown, liftoff, reference, step_yaw, left, box,
                   box_offset, planned, ds_margin, theta_max, variable_feet, swing_step, step_width,
                   has_zone, zone):
    """(samples, coef, ff, variable_steps, swing, swing_box, zone_table) of ``Window``."""
    last = kinds.shape[0] - 1
    n_steps = reference.shape[0]
    first = np.empty(N, dtype=np.int64)
    second = np.empty(N, dtype=np.int64)
    ds = np.empty(N, dtype=np.bool_)
    theta = np.empty(N)
    for n in range(N):
        j = min(k + 1 + n, last)
        first[n] = steps[j]
        ds[n] = kinds[j] == DS
        second[n] = first[n] + 1 if ds[n] else first[n]
        theta[n] = thetas[j]
    # The steps the window touches (the timeline is monotone: a contiguous range) and which of
    # them are variables: those that have not landed.
    var_index = -np.ones(n_steps, dtype=np.int64)
    m_v = 0
    variable = np.empty(second[N - 1] - first[0] + 1, dtype=np.int64)
    if variable_feet:
        for i in range(first[0], second[N - 1] + 1):
            if touchdown[i] > k:
                var_index[i] = m_v
                variable[m_v] = i
                m_v += 1
    variable = variable[:m_v].copy()
    fixed_pos = planned.copy()  # fixed part of each step: its reference if variable
    ref_pos = np.empty((n_steps, 2))  # ZMP reference: landed feet where they are (Sec. V)
    for i in range(n_steps):
        if var_index[i] >= 0:
            fixed_pos[i] = reference[i]
        src = planned[i] if touchdown[i] <= k else reference[i]
        ref_pos[i, 0] = src[0] + box_offset[i, 0]
        ref_pos[i, 1] = src[1] + box_offset[i, 1]

    # The per-sample columns are written in place, through views of ``samples``.
    samples = np.zeros((N, N_COLUMNS))
    yaw = samples[:, YAW]
    lo, hi = samples[:, LO : LO + 2], samples[:, HI : HI + 2]
    centre, zmp_ref = samples[:, CENTRE : CENTRE + 2], samples[:, ZMP_REF : ZMP_REF + 2]
    ff_dir, slab_normal = samples[:, FF_DIR : FF_DIR + 2], samples[:, SLAB_NORMAL : SLAB_NORMAL + 2]
    slab_lo, slab_hi = samples[:, SLAB_LO], samples[:, SLAB_HI]
    hull_lo, hull_hi = samples[:, HULL_LO : HULL_LO + 2], samples[:, HULL_HI : HULL_HI + 2]
    coef = np.zeros((N, m_v))
    ff = np.zeros(N, dtype=np.bool_)
    for n in range(N):
        i, i2 = first[n], second[n]
        yaw[n] = step_yaw[i]
        margin = ds_margin if ds[n] else 0.0
        lo[n, 0], hi[n, 0] = box[i, 0] + margin, box[i, 1] - margin
        lo[n, 1], hi[n, 1] = box[i, 2] + margin, box[i, 3] - margin
        w1 = 1.0 - theta[n] if ds[n] else 1.0
        w2 = theta[n] if ds[n] else 0.0
        for a in range(2):
            centre[n, a] = w1 * fixed_pos[i, a] + w2 * fixed_pos[i2, a]
            zmp_ref[n, a] = w1 * ref_pos[i, a] + w2 * ref_pos[i2, a]
        if var_index[i] >= 0:
            coef[n, var_index[i]] += w1
        if ds[n] and var_index[i2] >= 0:
            coef[n, var_index[i2]] += w2
        # F-F (III-B.1): double support on two landed feet, i.e. the one the window starts in.
        # The box of foot i is swept towards foot i + 1 by a free theta in [0, theta_max]; when
        # the feet stand side by side the swept box is itself a box and no theta is needed.
        if ds[n] and touchdown[i] <= k and touchdown[min(i2, n_steps - 1)] <= k:
            centre[n] = planned[i]
            coef[n, :] = 0.0
            dx, dy = planned[i + 1, 0] - planned[i, 0], planned[i + 1, 1] - planned[i, 1]
            c, s = np.cos(yaw[n]), np.sin(yaw[n])
            sx, sy = (c * dx + s * dy) * theta_max, (-s * dx + c * dy) * theta_max
            if abs(sx) <= 1e-12:
                lo[n, 1] += min(sy, 0.0)
                hi[n, 1] += max(sy, 0.0)
            else:
                ff[n] = True
                ff_dir[n, 0], ff_dir[n, 1] = dx, dy
                norm = np.hypot(sx, sy)
                nx, ny = -sy / norm, sx / norm
                slab_normal[n, 0], slab_normal[n, 1] = nx, ny
                a, b = nx * lo[n, 0], nx * hi[n, 0]
                slab_lo[n] = min(a, b) + min(ny * lo[n, 1], ny * hi[n, 1])
                slab_hi[n] = max(a, b) + max(ny * lo[n, 1], ny * hi[n, 1])
        for a in range(2):
            hull_lo[n, a], hull_hi[n, a] = lo[n, a], hi[n, a]
        if ff[n]:  # the bounding box of the swept box
            hull_lo[n, 0] += min(sx, 0.0)
            hull_hi[n, 0] += max(sx, 0.0)
            hull_lo[n, 1] += min(sy, 0.0)
            hull_hi[n, 1] += max(sy, 0.0)

    # The foot in swing: its landing point moves by at most swing_step per axis per sample.
    swing = -1
    swing_lo = np.full(2, -np.inf)
    swing_hi = np.full(2, np.inf)
    j = min(k, last)
    i_now = steps[j]
    nxt = min(i_now + 1, n_steps - 1)
    if kinds[j] != DS and var_index[nxt] >= 0 and liftoff[i_now - 1] <= k:
        swing = var_index[i_now + 1]
        for a in range(2):
            offset = planned[i_now + 1, a] - reference[i_now + 1, a]
            swing_lo[a], swing_hi[a] = offset - swing_step, offset + swing_step

    # Safety zones (13), for every variable step whose predecessor is in the window.
    n_z = 0
    zone_var = np.empty((m_v, 2), dtype=np.int64)
    zone_fixed = np.empty((m_v, 2, 2))
    zone_yaw = np.empty(m_v)
    zone_lo = np.empty((m_v, 2))
    zone_hi = np.empty((m_v, 2))
    if has_zone:
        x0, x1, in0, out1 = zone[0], zone[1], zone[2], zone[3]
        for v in range(m_v):
            m = variable[v] - 1
            if m < first[0]:
                continue
            nominal = -step_width if left[m] else step_width
            ylo, yhi = (-out1, -in0) if left[m] else (in0, out1)
            zone_var[n_z, 0], zone_var[n_z, 1] = var_index[m], v
            zone_fixed[n_z, 0] = fixed_pos[m]
            zone_fixed[n_z, 1] = fixed_pos[variable[v]]
            zone_yaw[n_z] = step_yaw[m]
            zone_lo[n_z, 0], zone_lo[n_z, 1] = x0, nominal + ylo
            zone_hi[n_z, 0], zone_hi[n_z, 1] = x1, nominal + yhi
            n_z += 1
    zone_table = np.empty((n_z, N_ZONE_COLUMNS))
    for z in range(n_z):
        zone_table[z, Z_PREV_VAR], zone_table[z, Z_NEXT_VAR] = zone_var[z, 0], zone_var[z, 1]
        zone_table[z, Z_PREV_FIXED : Z_PREV_FIXED + 2] = zone_fixed[z, 0]
        zone_table[z, Z_NEXT_FIXED : Z_NEXT_FIXED + 2] = zone_fixed[z, 1]
        zone_table[z, Z_YAW] = zone_yaw[z]
        zone_table[z, Z_LO : Z_LO + 2] = zone_lo[z]
        zone_table[z, Z_HI : Z_HI + 2] = zone_hi[z]
    swing_box = np.empty((2, 2))
    swing_box[0], swing_box[1] = swing_lo, swing_hi
    return samples, coef, ff, variable, swing, swing_box, zone_table


def zmp_violation(window: Window, zmp: np.ndarray, dF: np.ndarray) -> float:
    """Largest violation [m] of the ZMP regions of the window by a plan (F-F: the swept box, or
    the polygon of ``ff_rows``).

    Args:
        zmp: (N, 2) ZMP samples in the world; dF: (m_v, 2) step displacements.
    """
    p = window.centre + window.coef @ dF.reshape(-1, 2)
    c, s = np.cos(window.yaw), np.sin(window.yaw)
    d = zmp - p
    local = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])
    across = np.sum(local * window.slab_normal, axis=1)
    slab = np.where(window.ff, np.maximum(window.slab_lo - across, across - window.slab_hi), 0.0)
    rows = window.ff_rows
    polygon = np.max(np.einsum("ij,ij->i", rows[:, 1:3], zmp[rows[:, 0].astype(int)]) - rows[:, 3], initial=0.0)
    return float(max(np.max(window.hull_lo - local), np.max(local - window.hull_hi), slab.max(), polygon, 0.0))


# What Python calls: the ahead-of-time compiled kernels where built (``walksim._aot``).
_call_window_arrays = compiled(window_arrays)
_call_bound_swing_zone = compiled(bound_swing_zone)
