"""Figures: one run at a glance (``walksim run --plot``) and the recovery frontier of a sweep.

``FigureRecorder`` is an observer that keeps, per tick, what the run figure plots; like the
paper's figures 3-5 its top view has the reference feet in black and the feet where the
controller put them in red, the ZMP in blue and the CoM as a line, here with the landed feet
(green), the measured ZMP and the push; under it, over time, the ZMP margin, the CoM height,
the torso tilt and the footsteps' deviation from the reference. matplotlib is imported only
when a figure is drawn.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import WalksimError
from ..simulate import Observer, TickRecord
from .search import GRID_NOTE

PUSH_ARROW_M_PER_N = 0.004  # top view: arrow length per newton [m/N]
COLOURS = {"reference": "black", "planned": "tab:red", "actual": "tab:green", "com": "tab:blue",
           "zmp": "tab:cyan", "zmp_planned": "tab:blue", "push": "tab:orange", "fall": "tab:red"}


def check_figure_path(path: str, option: str = "--plot") -> None:
    """Raise a one-line error unless ``path`` is a .png, .svg or .pdf that ``walksim.outputs`` can
    write (a new or regular file in a writable directory)."""
    from ..outputs import check_output

    p = Path(path)
    if p.suffix.lower() not in (".png", ".svg", ".pdf"):
        raise WalksimError(f"{option} {path}: unknown figure format {p.suffix or '(none)'} (valid: .png, .svg, .pdf)")
    check_output(path, option)


def can_draw(path: str) -> bool:
    """Whether matplotlib is installed; if not, say on stderr that ``path`` is not written and
    which extra gives it (the batch commands still write their tables)."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        import sys

        print(f"walksim: {path} not written: figures need matplotlib (pip install 'walksim[figures]')", file=sys.stderr)
        return False
    return True


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: str) -> None:
    """Save through ``walksim.outputs`` (a temporary file renamed into place) and close."""
    from ..outputs import atomic_write

    try:
        with atomic_write(path, "figure") as tmp:
            fig.savefig(tmp, dpi=110, format=Path(path).suffix.lstrip(".") or "png")
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)


def sole_corners(position: np.ndarray, yaw: float, half: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """(5, 2) closed outline of a sole [m]: its site at ``position`` (2,) with ``yaw`` [rad], the
    sole rectangle of half sizes ``half`` (2,) centred at ``offset`` (2,) in the foot frame."""
    c, s = np.cos(yaw), np.sin(yaw)
    local = offset + np.array([[1, 1], [-1, 1], [-1, -1], [1, -1], [1, 1]]) * half
    return np.asarray(position[:2]) + local @ np.array([[c, s], [-s, c]])


class FigureRecorder(Observer):
    """Keeps what the run figure needs; writes it at ``finish`` if ``path`` (else call ``write``)."""

    def __init__(self, path: str | None = None):
        self.path = path
        self.t: list[float] = []
        self.series: dict[str, list] = {k: [] for k in (
            "com", "com_planned", "zmp", "zmp_planned", "zmp_margin", "torso_tilt", "foot_deviation")}
        self.zmp_samples: list[np.ndarray] = []  # planned ZMP at each MPC sample (the paper's squares)
        self.push_arrows: list[tuple[float, float, np.ndarray, np.ndarray]] = []  # start, end [s], at (2,), force (3,)
        self.result = None
        self.reference = None

    def start(self, scenario, plant, controller) -> None:
        """The scenario's reference feet, the sole's shape and the fall threshold."""
        self.scenario = scenario
        self.T = scenario.lipm.T
        self.tilt_max = scenario.fall.tilt_max
        model = getattr(plant, "model", None)
        self.half = self.offset = None
        if model is not None:
            sole = model.geom("l_sole")
            self.half = np.array(sole.size[:2])
            self.offset = {"left": sole.pos[:2].copy(), "right": sole.pos[:2] * np.array([1.0, -1.0])}
        footholds = getattr(controller, "footholds", None)
        if footholds is not None:
            self.reference = [(footholds.to_world(footholds.reference[m]), s.yaw, s.side)
                              for m, s in enumerate(footholds.steps)]
        self._deviation = 0.0
        self._sample = -1
        self._nominal_height = float(np.asarray(plant.com_in_world())[2]) if len(plant.com_in_world()) > 2 else None

    def tick(self, record: TickRecord) -> None:
        """One tick's CoM, ZMP, margin, tilt, deviation, and the pushes that act."""
        plant, plan, contact = record.plant, record.plan, record.contact
        s = self.series
        self.t.append(record.time)
        com = np.asarray(plant.com_in_world(), dtype=float)
        s["com"].append(np.pad(com, (0, 3 - len(com)), constant_values=np.nan))
        nan3 = np.full(3, np.nan)
        s["com_planned"].append(plan.com_in_world if plan is not None and plan.com_in_world is not None else nan3)
        zmp_planned = plan.zmp_in_world if plan is not None and plan.zmp_in_world is not None else nan3[:2]
        s["zmp_planned"].append(zmp_planned)
        measured = getattr(contact, "zmp", None)
        s["zmp"].append(measured if measured is not None else nan3[:2])
        margin = getattr(contact, "margin", None)
        s["zmp_margin"].append(np.nan if margin is None else margin)
        tilt = getattr(plant, "torso_tilt", None)
        s["torso_tilt"].append(tilt() if tilt is not None else np.nan)
        if plan is not None and plan.footholds is not None and plan.replanned:
            self._deviation = plan.footholds.deviation()
        s["foot_deviation"].append(self._deviation)
        k = int(np.floor(record.start / self.T + 1e-9))
        if k != self._sample:
            self._sample = k
            self.zmp_samples.append(np.asarray(zmp_planned, dtype=float))
        active = getattr(plant, "active_pushes", None)
        for push, position in (active(record.start) if active is not None else []):
            if not any(abs(a[0] - push.start) < 1e-9 for a in self.push_arrows):
                self.push_arrows.append((push.start, push.end, np.asarray(position)[:2], np.asarray(push.force_in_world)))

    def finish(self, result) -> None:
        """Write the figure if this recorder has a path."""
        self.result = result
        if self.path is not None:
            self.write(self.path)

    def title(self) -> str:
        r = self.result
        outcome = f"fell at {r.fall_time:.2f} s ({r.fall_reason})" if r.fell else f"walked {r.sim_time:.1f} s without a fall"
        return f"{r.scenario} | {r.formulation} | {r.plant} plant: {outcome}"

    def write(self, path: str) -> None:
        """Draw the run's figure to ``path`` (.png, .svg or .pdf)."""
        plt = _pyplot()
        from matplotlib.patches import Patch

        s = {k: np.array(v, dtype=float) for k, v in self.series.items()}
        t = np.array(self.t)
        fig = plt.figure(figsize=(11, 8.5), layout="constrained")
        grid = fig.add_gridspec(3, 2, height_ratios=[1.5, 1, 1])
        top = fig.add_subplot(grid[0, :])
        self._top_view(top, s)
        axes = [fig.add_subplot(grid[1 + i // 2, i % 2]) for i in range(4)]
        for ax in axes[1:]:
            ax.sharex(axes[0])
        margin, height, tilt, deviation = axes
        margin.plot(t, s["zmp_margin"] * 1e3, color=COLOURS["zmp"], lw=1)
        margin.axhline(0.0, color="grey", lw=0.8)
        margin.set_ylabel("ZMP margin [mm]")
        margin.set_title("measured ZMP's distance inside the support polygon", fontsize=9)
        height.plot(t, s["com"][:, 2], color=COLOURS["com"], lw=1.2, label="measured")
        height.plot(t, s["com_planned"][:, 2], color=COLOURS["com"], lw=1, ls="--", label="planned")
        height.set_ylabel("CoM height [m]")
        height.set_title("CoM height", fontsize=9)
        height.legend(fontsize=8, loc="lower left")
        tilt.plot(t, s["torso_tilt"], color="tab:purple", lw=1.2)
        tilt.axhline(self.tilt_max, color=COLOURS["fall"], lw=0.8, ls=":", label=f"fall at {self.tilt_max:.0f} deg")
        tilt.set_ylabel("torso tilt [deg]")
        tilt.set_title("torso tilt from the vertical", fontsize=9)
        tilt.legend(fontsize=8, loc="upper left")
        deviation.plot(t, s["foot_deviation"] * 1e3, color=COLOURS["planned"], lw=1.2, drawstyle="steps-post")
        deviation.set_ylabel("foot deviation [mm]")
        deviation.set_title("largest distance of a step (planned, or landed) from its reference", fontsize=9)
        for ax in axes:
            for start, end, _, _ in self.push_arrows:
                ax.axvspan(start, end, color=COLOURS["push"], alpha=0.3, lw=0)
            if self.result is not None and self.result.fell:
                ax.axvline(self.result.fall_time, color=COLOURS["fall"], lw=1, ls="--")
            ax.grid(alpha=0.3)
        for ax in axes[2:]:
            ax.set_xlabel("time [s]")
        handles = [Patch(color=COLOURS["push"], alpha=0.3, label="push")]
        if self.result is not None and self.result.fell:
            handles.append(plt.Line2D([], [], color=COLOURS["fall"], ls="--", label="fall"))
        margin.legend(handles=handles, fontsize=8, loc="lower left")
        if self.result is not None:
            fig.suptitle(self.title(), fontsize=11)
        _save(fig, path)

    def _top_view(self, ax, s) -> None:
        result = self.result

        def outline(position, yaw, side, **kw):
            if self.half is None:
                ax.plot(*position[:2], marker="s", ms=4, ls="", **kw)
            else:
                ax.plot(*sole_corners(np.asarray(position), yaw, self.half, self.offset[side]).T, **kw)

        if self.reference is not None:
            for n, (position, yaw, side) in enumerate(self.reference):
                outline(position, yaw, side, color=COLOURS["reference"], lw=0.8, label="reference feet" if n == 0 else None)
        for n, step in enumerate(result.footsteps if result is not None else []):
            outline(step.planned, step.planned[2], step.side, color=COLOURS["planned"], lw=1.2, ls="--",
                    label="planned at touch-down" if n == 0 else None)
            if step.actual is not None:
                outline(step.actual, step.actual[2], step.side, color=COLOURS["actual"], lw=1.4,
                        label="landed" if n == 0 else None)
        ax.plot(s["zmp"][:, 0], s["zmp"][:, 1], color=COLOURS["zmp"], lw=0.6, alpha=0.8, label="ZMP measured")
        samples = np.array(self.zmp_samples).reshape(-1, 2)
        ax.plot(samples[:, 0], samples[:, 1], ls="", marker="s", ms=3, mfc="none", color=COLOURS["zmp_planned"],
                label="ZMP planned (each MPC sample)")
        ax.plot(s["com"][:, 0], s["com"][:, 1], color=COLOURS["com"], lw=1.6, label="CoM")
        for n, (start, end, at, force) in enumerate(self.push_arrows):
            impulse = float(np.linalg.norm(force)) * (end - start)
            ax.annotate("", xy=at, xytext=at - force[:2] * PUSH_ARROW_M_PER_N,
                        arrowprops=dict(arrowstyle="-|>", color=COLOURS["push"], lw=2))
            ax.plot([], [], color=COLOURS["push"], lw=2, label=f"push {impulse:.2f} N s at {start:.2f} s" if n == 0 else None)
        if result is not None and result.fell:
            i = len(s["com"]) - 1
            ax.plot(*s["com"][i, :2], marker="x", color=COLOURS["fall"], ms=9, mew=2, ls="", label="fall")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [m] (world)")
        ax.set_ylabel("y [m]")
        ax.set_title("top view", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7.5, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)


def write_sweep_figure(cells, path: str) -> None:
    """The recovery frontier: one panel per phase (by push direction, one colour per
    formulation: solid, the impulse [N s] below which every tried impulse survived; dotted, where
    it differs, the largest survived one) and, with ``fixed`` in the sweep, one panel of each
    other formulation's gain over it [%] by direction (a line style per phase, of the first
    number). ``cells``: ``walksim.app.sweep.SweepCell``."""
    plt = _pyplot()
    phases = sorted({c.phase for c in cells})
    formulations = list(dict.fromkeys(c.formulation for c in cells))
    gains = "fixed" in formulations and len(formulations) > 1
    n = len(phases) + gains
    fig, axes = plt.subplots(1, n, figsize=(3.6 * n + 1.8, 3.6), squeeze=False, layout="constrained")
    axes = axes[0]
    colours = {f: f"C{i}" for i, f in enumerate(formulations)}
    styles = ["-", "--", ":", "-."]

    def series(form, phase, key="impulse_max"):
        """Directions [deg] and impulses [N s], the first direction repeated at +360 deg (a closed curve)."""
        sel = sorted((c for c in cells if c.formulation == form and c.phase == phase), key=lambda c: c.direction_deg)
        sel = sel + sel[:1]
        directions = np.array([c.direction_deg for c in sel])
        directions[-1] += 360.0
        return directions, np.array([getattr(c, key) for c in sel], dtype=float)

    values = [v for c in cells for v in (c.impulse_max, c.impulse_survived_max) if np.isfinite(v)]
    top = 1.08 * max(values, default=1.0) or 1.0  # timed-out cells: NaN
    dotted = False
    for ax, phase in zip(axes, phases):
        for form in formulations:
            d, v = series(form, phase)
            ax.plot(d, v, marker="o", ms=4, color=colours[form], label=form)
            d, best = series(form, phase, "impulse_survived_max")
            if np.any(best > v):  # only where a survived impulse lies above a fall
                ax.plot(d, best, ls=":", lw=1.2, marker=".", ms=3, color=colours[form])
                dotted = True
        ax.set_title(f"push at {phase:g} of the single support", fontsize=9)
        ax.set_ylabel("survival area of the grid [N s]" if all(GRID_NOTE in c.note for c in cells)
                      else "every tried impulse survived below [N s]")
        ax.set_ylim(0.0, top)  # the same scale in every phase panel
    if gains:
        ax = axes[-1]
        for i, phase in enumerate(phases):
            d0, fixed = series("fixed", phase)
            for form in formulations:
                if form == "fixed":
                    continue
                d, v = series(form, phase)
                with np.errstate(divide="ignore", invalid="ignore"):
                    gain = np.where(fixed > 0, (v / fixed - 1.0) * 100.0, np.nan)
                ax.plot(d, gain, marker="o", ms=3, color=colours[form], ls=styles[i % len(styles)],
                        label=f"{form}, phase {phase:g}" if len(phases) > 1 else form)
        ax.axhline(0.0, color="grey", lw=0.8)
        ax.set_title("gain over fixed footsteps", fontsize=9)
        ax.set_ylabel("impulse / fixed's - 1 [%]")
    for ax in axes:
        ax.set_xticks(range(0, 361, 45))
        ax.set_xlim(-10, 370)
        ax.set_xlabel("push direction in the world [deg]\n(0: +x forward, 90: +y left)", fontsize=8)
        ax.grid(alpha=0.3)
    handles, labels = axes[-1].get_legend_handles_labels() if gains else axes[0].get_legend_handles_labels()
    if gains:  # the formulation colours, then the gain panel's styles
        first = axes[0].get_legend_handles_labels()
        handles, labels = first[0] + handles, first[1] + labels
        labels = labels[: len(formulations)] + [f"gain: {x}" for x in labels[len(formulations):]]
    if dotted:
        handles = [*handles, matplotlib_line(ls=":", color="grey")]
        labels = [*labels, "largest survived"]
    fig.legend(handles, labels, loc="outside right upper", fontsize=8)
    _save(fig, path)


def matplotlib_line(**style):
    """A legend handle: a line of ``style``."""
    from matplotlib.lines import Line2D

    return Line2D([], [], **style)


def read_sweep_csv(path: str) -> list:
    """The cells of a sweep's CSV (``walksim sweep --out STEM`` writes STEM.csv)."""
    import csv

    from .sweep import SweepCell

    def number(text):
        return float(text) if text not in (None, "") else float("nan")  # a CSV of before impulse_survived_max

    with open(path, newline="") as f:
        return [SweepCell(row["formulation"], float(row["direction_deg"]), float(row["phase"]), float(row["impulse_max_Ns"]),
                          int(row["runs"]), [int(m) for m in row["steps"].split()],
                          [float(x) for x in row["impulse_by_step_Ns"].split()], row.get("status") or "ok",
                          number(row.get("impulse_survived_max_Ns")),
                          [float(x) for x in (row.get("survived_max_by_step_Ns") or "").split()])
                for row in csv.DictReader(f)]


if __name__ == "__main__":  # redraw a sweep's figure from its CSV: python -m walksim.app.figures IN.csv OUT.png
    import sys

    write_sweep_figure(read_sweep_csv(sys.argv[1]), sys.argv[2])
