"""``walksim envelope``: every formulation walks a grid of gaits, unpushed; CSV, JSON and a figure.

Each cell is one gait (step_length, step_lateral, yaw_per_step, single support) walked with one
formulation for ``n_steps`` steps without a push, on the scenario's plant (default: the schema's
defaults, the MuJoCo robot). It reports whether the robot fell, the touch-down timing error (the
measured touch-down minus the scheduled one, over the landed steps: median and largest magnitude)
and the landing error (planar distance from where the step was planned at touch-down to where the
sole landed: median and largest), how far the formulation moved a step from its reference, and
how long the robot was airborne (neither sole on the floor: a walk is never; on the robot only).

The measured touch-down is the first control tick, from the second half of the swing on, at which
the landing sole carries 5 % of the weight (``FootstepRecord.contact_time``), before its schedule
or after it: a sole still in the air at its schedule reads late, and one that met no floor before
its next swing reads an infinite error. On the ideal plant the steps land on
their schedule.
A gait the loader refuses is a cell too, with the loader's message.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import sys
from dataclasses import asdict, dataclass
from statistics import median

from ..errors import ScenarioError
from ..outputs import atomic_write, check_output, write_text
from ..result import json_safe
from .sweep import output_paths
from ..planning.mpc.params import FORMULATIONS


@dataclass(frozen=True)
class EnvelopeGait:
    """One gait of the grid [m, m, rad, samples of T]."""

    step_length: float
    step_lateral: float
    yaw_per_step: float
    ss_samples: int

    @property
    def label(self) -> str:
        return (f"x{self.step_length * 100:+.0f} y{self.step_lateral * 100:+.0f} "
                f"yaw{self.yaw_per_step:+.1f} ss{self.ss_samples}")

    def overrides(self, n_steps: int) -> list[str]:
        return [f"gait.step_length={self.step_length!r}", f"gait.step_lateral={self.step_lateral!r}",
                f"gait.yaw_per_step={self.yaw_per_step!r}", f"gait.ss_samples={self.ss_samples}",
                f"gait.n_steps={n_steps}"]


#: The default grid: each limit of the envelope alone, and forward with turning and with sideways,
#: at the middle single support (0.4 s with T = 0.1 s); the fastest and slowest single supports at
#: the corners that load the legs most. At 0.5 s the sideways step is 0.02 m: with 0.04 m the swing
#: ankle roll sits at its joint bound and the robot hops (docs/gait_envelope.md, "The sideways
#: corner at 0.5 s").
def default_grid() -> list[EnvelopeGait]:
    axes = [(-0.04, 0.0, 0.0), (0.0, 0.0, 0.0), (0.08, 0.0, 0.0), (0.0, 0.04, 0.0), (0.0, -0.04, 0.0),
            (0.0, 0.0, 0.4), (0.0, 0.0, -0.4), (0.08, 0.0, 0.4), (0.08, 0.0, -0.4), (0.08, 0.04, 0.0),
            (0.04, 0.0, 0.2), (0.04, 0.02, 0.0)]
    grid = [EnvelopeGait(x, y, t, 4) for x, y, t in axes]
    grid += [EnvelopeGait(x, y, t, ss) for ss, sideways in ((3, 0.04), (5, 0.02))
             for x, y, t in [(0.08, 0.0, 0.0), (0.0, 0.0, 0.4), (0.08, sideways, 0.0)]]
    return grid


def full_grid() -> list[EnvelopeGait]:
    """Forward x turning and forward x sideways over the whole envelope, at every single support."""
    grid = []
    for ss in (3, 4, 5):
        for x in (-0.04, 0.0, 0.04, 0.08):
            for t in (-0.4, -0.2, 0.0, 0.2, 0.4):
                grid.append(EnvelopeGait(x, 0.0, t, ss))
            for y in (-0.04, -0.02, 0.02, 0.04):
                grid.append(EnvelopeGait(x, y, 0.0, ss))
    return grid


@dataclass
class EnvelopeCell:
    """One (gait, formulation) run; times [s], distances [m]. ``outcome``: "fall", "no_fall",
    "refused" (the loader's message in ``detail``) or "error"."""

    step_length: float
    step_lateral: float
    yaw_per_step: float
    single_support: float
    formulation: str
    outcome: str
    fall_time: float | None
    steps_landed: int
    touchdown_error_median: float | None  # measured - scheduled (negative: early)
    touchdown_error_max: float | None  # largest magnitude, signed
    landing_error_median: float | None
    landing_error_max: float | None
    step_moved_max: float | None  # largest |planned - reference| over the landed steps
    detail: str
    wall_time: float
    cpu_time: float
    airborne_time: float | None = None  # control periods with neither sole touching the floor (a hop), unpushed


def cell_scenario(gait: EnvelopeGait, base: str | None, overrides: list[str], n_steps: int):
    """The scenario of one gait of the grid: ``base`` (a scenario file; None: the schema's
    defaults) with ``overrides`` and the gait's keys, lasting its ``n_steps`` steps and 1 s more.
    Raises ScenarioError when the loader refuses the gait."""
    from dataclasses import replace

    from ..scenario import load_scenario, scenario_from_dict

    every = [*overrides, *gait.overrides(n_steps)]
    scenario = load_scenario(base, every) if base else scenario_from_dict(_apply(every), "<envelope>")
    g = scenario.gait
    period = (g.ss_samples + g.ds_samples) * scenario.lipm.T
    return replace(scenario, duration=(g.initial_ds_samples + 1) * scenario.lipm.T + (n_steps + 1) * period + 1.0)


def _cell(job) -> EnvelopeCell:
    import time

    from ..simulate import simulate

    gait, formulation, base, overrides, n_steps, T = job
    start, start_cpu = time.perf_counter(), time.process_time()
    ss_time = gait.ss_samples * T
    try:
        scenario = cell_scenario(gait, base, overrides, n_steps)
    except ScenarioError as exc:
        return EnvelopeCell(gait.step_length, gait.step_lateral, gait.yaw_per_step, ss_time, formulation,
                            "refused", None, 0, None, None, None, None, None, str(exc), 0.0, 0.0)
    try:
        r = simulate(scenario, formulation, push=False)
    except Exception as exc:  # a crashing run is a cell of the map, not a crash of the map
        return EnvelopeCell(gait.step_length, gait.step_lateral, gait.yaw_per_step, ss_time, formulation, "error", None,
                            0, None, None, None, None, None, f"{type(exc).__name__}: {exc}",
                            time.perf_counter() - start, time.process_time() - start_cpu)
    measured = scenario.plant != "lipm"
    timing = [_touchdown_error(s, measured) for s in r.footsteps]
    landing = [((s.actual[0] - s.planned[0]) ** 2 + (s.actual[1] - s.planned[1]) ** 2) ** 0.5
               for s in r.footsteps if s.actual is not None]
    moved = [((s.planned[0] - s.reference[0]) ** 2 + (s.planned[1] - s.reference[1]) ** 2) ** 0.5 for s in r.footsteps]
    return EnvelopeCell(
        gait.step_length, gait.step_lateral, gait.yaw_per_step, ss_time, formulation, r.outcome, r.fall_time,
        len(r.footsteps), median(timing) if timing else None, max(timing, key=abs) if timing else None,
        median(landing) if landing else None, max(landing) if landing else None, max(moved) if moved else None,
        r.fall_reason or "", time.perf_counter() - start, time.process_time() - start_cpu,
        r.airborne_time,
    )


def _touchdown_error(step, measured: bool) -> float:
    """Measured minus scheduled touch-down [s] of a ``FootstepRecord`` (see the module docstring)."""
    if not measured:
        return step.touchdown_time - step.scheduled_time
    return math.inf if step.contact_time is None else step.contact_time - step.scheduled_time


def _apply(overrides: list[str]) -> dict:
    from ..scenario import apply_overrides

    return apply_overrides({}, overrides)


def run_envelope(grid: list[EnvelopeGait], formulations: list[str], base: str | None = None,
                 overrides: list[str] = (), n_steps: int = 20, jobs: int | None = None,
                 progress=sys.stderr, backend: str = "local", address: str | None = None) -> list[EnvelopeCell]:
    """Every (gait, formulation) of the grid, in parallel; the cells in grid order.

    ``base``: a scenario file whose other keys the gaits override (None: the schema's defaults);
    it is validated first, so that bad input fails before any run. ``backend``, ``jobs``,
    ``address``: where the runs happen (``backend.opened``); a run whose worker died (after
    its retries) is a cell ``error``. An interrupt stops every run and propagates.
    """
    from tqdm import tqdm

    from .backend import opened, run_all

    from ..scenario import load_scenario, scenario_from_dict

    bad = [f for f in formulations if f not in FORMULATIONS]
    if bad:
        raise ScenarioError(f"--formulations: unknown {', '.join(bad)} (valid: {', '.join(FORMULATIONS)})")
    scenario = load_scenario(base, list(overrides)) if base else scenario_from_dict(_apply(list(overrides)), "--set")
    base = os.path.abspath(base) if base else None
    work = [(g, f, base, list(overrides), n_steps, scenario.lipm.T) for g in grid for f in formulations]
    bar = tqdm(total=len(work), desc="envelope", unit="run", file=progress, disable=progress is None, dynamic_ncols=True)
    with opened(backend, jobs, address) as pool:
        try:
            results = run_all(pool, _cell, work, lambda done: bar.update(1))
        finally:
            bar.close()
    ss = [g.ss_samples * scenario.lipm.T for g, *_ in work]
    return [r if isinstance(r, EnvelopeCell) else
            EnvelopeCell(g.step_length, g.step_lateral, g.yaw_per_step, t, f, "error", None, 0, None, None, None, None,
                         None, f"{type(r).__name__}: {r}", 0.0, 0.0)
            for (g, f, *_), t, r in zip(work, ss, results)]


def read_cells(path: str) -> list[EnvelopeCell]:
    """The cells of an OUT.json written by ``write_outputs``."""
    with open(path) as f:
        return [EnvelopeCell(**row) for row in json.load(f)]


def write_outputs(cells: list[EnvelopeCell], out: str) -> list[str]:
    """OUT.csv, OUT.json and OUT.png (fall / no-fall, touch-down and landing errors per gait and
    formulation); each written to a temporary file and renamed into place."""
    paths = output_paths(out)
    for p in paths:
        check_output(p, "--out")
    rows = [asdict(c) for c in cells]
    table = io.StringIO()
    w = csv.DictWriter(table, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    write_text(paths[0], table.getvalue(), "--out")
    write_text(paths[1], json.dumps(json_safe(rows), indent=2), "--out")
    from .figures import can_draw

    if not can_draw(paths[2]):
        return paths[:2]
    _figure(cells, paths[2])
    return paths


def _figure(cells: list[EnvelopeCell], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    gaits = list(dict.fromkeys((c.step_length, c.step_lateral, c.yaw_per_step, c.single_support) for c in cells))
    forms = list(dict.fromkeys(c.formulation for c in cells))
    index = {(c.step_length, c.step_lateral, c.yaw_per_step, c.single_support, c.formulation): c for c in cells}
    labels = [f"x {x * 100:+.0f} cm, y {y * 100:+.0f} cm, yaw {t:+.1f}, ss {s:.1f} s" for x, y, t, s in gaits]
    panels = [("touch-down error, median [ms]", lambda c: c.touchdown_error_median, 1e3, "RdBu", (-50, 50)),
              ("landing error, max [mm]", lambda c: c.landing_error_max, 1e3, "viridis", (0, 10)),
              ("step moved from reference, max [mm]", lambda c: c.step_moved_max, 1e3, "viridis", (0, 10))]
    fig, axes = plt.subplots(1, len(panels), figsize=(3.5 + 1.2 * len(panels) * len(forms), 0.3 * len(gaits) + 1.6),
                             sharey=True)
    for ax, (title, get, scale, cmap, (lo, hi)) in zip(axes, panels):
        values = np.full((len(gaits), len(forms)), np.nan)
        for i, g in enumerate(gaits):
            for j, f in enumerate(forms):
                v = get(index[(*g, f)])
                values[i, j] = np.nan if v is None else v * scale
        im = ax.imshow(values, cmap=cmap, vmin=lo, vmax=hi, aspect="auto")
        for i, g in enumerate(gaits):
            for j, f in enumerate(forms):
                c = index[(*g, f)]
                mark = {"fall": "FALL", "refused": "refused", "error": "error"}.get(c.outcome)
                text = mark if mark else ("-" if np.isnan(values[i, j]) else f"{values[i, j]:.0f}")
                box = dict(facecolor="black", edgecolor="none", pad=1) if mark else None
                ax.text(j, i, text, ha="center", va="center", fontsize=6, color="white" if mark else "black",
                        fontweight="bold" if mark else "normal", bbox=box)
        ax.set_xticks(range(len(forms)), forms, fontsize=7)
        ax.set_title(title, fontsize=8)
        fig.colorbar(im, ax=ax, shrink=0.6)
    axes[0].set_yticks(range(len(gaits)), labels, fontsize=6)
    fig.suptitle("walk envelope, unpushed: numbers per gait and formulation (FALL: the run fell)", fontsize=9)
    fig.tight_layout()
    try:
        with atomic_write(path, "--out") as tmp:
            fig.savefig(tmp, dpi=120, format="png")
    finally:
        plt.close(fig)


def format_table(cells: list[EnvelopeCell]) -> str:
    """One line per cell: gait, formulation, outcome, timing and landing errors."""
    head = (f"{'x [m]':>6} {'y [m]':>6} {'yaw':>5} {'ss [s]':>6}  {'form':<6}{'outcome':<9}{'fall [s]':>8}"
            f"{'td med [ms]':>12}{'td max [ms]':>12}{'land med [mm]':>14}{'land max [mm]':>14}{'moved [mm]':>11}"
            f"{'airborne [s]':>13}")
    lines = [head]

    def ms(v, scale=1e3):
        return "-" if v is None else f"{v * scale:.1f}"

    for c in cells:
        lines.append(f"{c.step_length:>6.2f} {c.step_lateral:>6.2f} {c.yaw_per_step:>5.1f} {c.single_support:>6.1f}  "
                     f"{c.formulation:<6}{c.outcome:<9}{'-' if c.fall_time is None else f'{c.fall_time:.2f}':>8}"
                     f"{ms(c.touchdown_error_median):>12}{ms(c.touchdown_error_max):>12}{ms(c.landing_error_median):>14}"
                     f"{ms(c.landing_error_max):>14}{ms(c.step_moved_max):>11}{ms(c.airborne_time, 1.0):>13}")
    return "\n".join(lines)
