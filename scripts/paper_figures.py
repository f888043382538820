"""Figures 3-6 of Dimitrov, Paolillo and Wieber (ICRA 2011), reproduced on the ideal LIPM plant.

    python scripts/paper_figures.py OUTDIR

fig3_l2.png, fig4_l1.png, fig5_linf.png: top view of the paper's push scenario (reference feet in
black, the feet where the controller put them in red, bold with a red square where the push
adapted them by more than 5 mm, ZMP as blue squares, CoM as a blue line), and below it each
step's deviation towards the other foot at touch-down, with and without the push (the inward
creep of l2, Sec. V-A: a fraction of a millimetre, invisible at the top view's scale).
fig6_window.png: the constraints of the first l1 preview window after the push that starts in a
double support, with the colours of the paper's Fig. 6: fixed single support and F-V double
support in blue, variable feet and V-V double support in red, the F-F double support as the
convex hull of the two feet in black (``mpc.double_support = "hull"``), safety zones in green.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from walksim.planning.footsteps import SS, rotation  # noqa: E402
from walksim.planning.mpc.window import polygon_vertices  # noqa: E402
from walksim.simulate import Observer, simulate  # noqa: E402
from walksim.scenario import load_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TITLES = {
    "l2": "Fig. 3: (18), mu = 2e6",
    "l1": "Fig. 4: (20), mu = 1000, xi = 4000, S = {x, y, -x, -y}",
    "linf": "Fig. 5: (21), mu = 1000, xi = 4000, nu = 0.001, S = I",
}


class _EachPlan(Observer):
    """Calls ``on_plan(footholds, plan, state)`` after every plan of the ideal plant, with the
    CoM state (3, 2) it was planned from."""

    def __init__(self, on_plan):
        self.on_plan = on_plan

    def tick(self, record) -> None:
        self.on_plan(record.plan.footholds, record.plan.plan, record.measurement.com_state_in_world)


def run_lipm(scenario, formulation: str, push: bool, on_plan):
    return simulate(scenario, formulation, observers=[_EachPlan(on_plan)], push=push)


def box_corners(position, yaw, box) -> np.ndarray:
    """(4, 2) corners of a ZMP box (x_min, x_max, y_min, y_max) placed at a foot [m]."""
    x0, x1, y0, y1 = box
    local = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    return position + local @ rotation(yaw).T


def draw_box(ax, corners, **kw) -> None:
    ax.add_patch(Polygon(corners, closed=True, fill=False, **kw))


ADAPTED = 0.005  # [m]: a step moved farther than this from its reference is drawn as adapted


def inward_mm(pg) -> np.ndarray:
    """(n_steps - 2,) how far each step after the first two sits towards the other foot from its
    reference, at touch-down [mm] (lateral, in the step's frame)."""
    out = []
    for m in range(2, len(pg.steps)):
        dev = pg.planned_at_touchdown.get(m, pg.planned[m]) - pg.reference[m]
        lateral = rotation(pg.steps[m].yaw).T @ dev
        out.append(-np.sign(1.0 if pg.steps[m].side == "left" else -1.0) * lateral[1] * 1e3)
    return np.array(out)


def top_view(scenario, formulation: str, path: Path) -> None:
    """Top view as in the paper (reference feet black, adapted ones red, ZMP blue squares, CoM
    blue line) above a panel of each step's inward deviation, with and without the push."""
    com, zmp = [], []
    final = {}

    def record(pg, plan, state):
        com.append(state[0].copy())
        if plan.found:
            zmp.append(plan.zmp[0])
        final["pg"] = pg

    result = run_lipm(scenario, formulation, True, record)
    pg = final["pg"]
    quiet = {}
    run_lipm(scenario, formulation, False, lambda pg_, plan, state: quiet.setdefault("pg", pg_))
    fig, (ax, creep) = plt.subplots(2, 1, figsize=(9, 6.5), gridspec_kw={"height_ratios": [2.2, 1]})
    adapted = []
    for m, step in enumerate(pg.steps):
        box = scenario.mpc.zmp_box(step.side)
        draw_box(ax, box_corners(step.position_in_world, step.yaw, box), color="k", lw=1.0)
        moved = np.linalg.norm(pg.planned[m] - step.position_in_world)
        if moved > 1e-6:
            big = moved > ADAPTED
            draw_box(ax, box_corners(pg.planned[m], step.yaw, box), color="r", lw=1.8 if big else 0.8)
            if big:
                adapted.append(m)
                ax.plot(*pg.planned[m], "s", color="r", ms=5)
    zmp, com = np.array(zmp), np.array(com)
    ax.plot(zmp[:, 0], zmp[:, 1], "s", ms=3, color="tab:blue", label="ZMP")
    ax.plot(com[:, 0], com[:, 1], "-", color="tab:blue", lw=1.2, label="CoM")
    for p in scenario.pushes:
        k = int(p.start / scenario.lipm.T)
        ax.annotate("push", xy=com[min(k, len(com) - 1)], xytext=(0, -30), textcoords="offset points",
                    arrowprops=dict(arrowstyle="->", color="g"), color="g", ha="center")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    pushed, unpushed = inward_mm(pg), inward_mm(quiet["pg"])
    steps = np.arange(2, len(pg.steps))
    creep.axhline(0.0, color="k", lw=0.6)
    # Zoom on the small deviations; the adapted steps' large ones are clipped and labelled.
    small = np.abs(np.r_[pushed, unpushed]) < ADAPTED * 1e3
    span = max(1.0, 1.3 * np.abs(np.r_[pushed, unpushed][small]).max()) if small.any() else 1.0
    creep.plot(steps, np.clip(pushed, -span, span), "o-", color="r", ms=4, label="with the push")
    creep.plot(steps, np.clip(unpushed, -span, span), "s--", color="0.4", ms=4, label="without a push")
    creep.set_xlabel("step")
    creep.set_ylabel("inward [mm]")
    creep.set_title("each step's deviation towards the other foot at touch-down", fontsize=8)
    creep.legend(fontsize=7, loc="best")
    creep.set_ylim(-1.05 * span, 1.05 * span)
    for m, v in zip(steps, pushed):
        if abs(v) >= span:
            creep.annotate(f"{v:.0f} mm", xy=(m, np.clip(v, -span, span)), xytext=(8, 0), textcoords="offset points",
                           fontsize=7, va="center", color="r")
    outcome = "fell" if result.fell else "walked"
    rest = [v for m, v in zip(steps, pushed) if m not in adapted]
    if not rest:
        late = ""
    elif max(np.abs(rest)) < 1e-3:
        late = "the other steps on their reference (within 1 um)"
    else:
        late = f"the other steps {min(rest):.2f} to {max(rest):.2f} mm inward (median {np.median(rest):.2f})"
    ax.set_title(f"{TITLES[formulation]}: {outcome}\n{len(adapted)} step{'s' if len(adapted) != 1 else ''} "
                 f"adapted by up to {result.max_foot_deviation * 1e3:.0f} mm (bold red), {late}", fontsize=9)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def window_figure(scenario, path: Path) -> None:
    """The constraints of the first l1 window after the push that starts in a double support (as
    the paper's Fig. 6: F-F as the convex hull of the two feet, ``mpc.double_support = "hull"``)."""
    from dataclasses import replace

    scenario = replace(scenario, mpc=replace(scenario.mpc, double_support="hull"))
    push_k = int(scenario.pushes[0].start / scenario.lipm.T) if scenario.pushes else 0
    snapshots = {}

    def record(pg, plan, state):
        if "ff" not in snapshots and plan.k > push_k and len(plan.window.ff_rows):
            snapshots["ff"] = (pg, plan, pg.planned.copy())

    run_lipm(scenario, "l1", True, record)
    pg, plan, _ = snapshots["ff"]
    w = plan.window
    dF = (plan.qp.dF_map @ plan.solution.x).reshape(-1, 2)
    fig, ax = plt.subplots(figsize=(9, 5))
    colours = {"SS fixed": "tab:blue", "SS variable": "r", "DS F-V": "tab:blue", "DS V-V": "r"}
    drawn = set()
    ff_samples = set(w.ff_rows[:, 0].astype(int))
    for n in range(w.N):
        if n in ff_samples:
            continue
        p = w.centre[n] + w.coef[n] @ dF
        corners = box_corners(p, w.yaw[n], [w.lo[n, 0], w.hi[n, 0], w.lo[n, 1], w.hi[n, 1]])
        nonzero = np.count_nonzero(w.coef[n])
        if pg.timeline.phase(w.k + 1 + n)[0] == SS:
            label = "SS variable" if nonzero else "SS fixed"
        else:
            label = "DS V-V" if nonzero == 2 else "DS F-V"
        draw_box(ax, corners, color=colours[label], lw=1.0, ls="-" if "SS" in label else "--",
                 label=None if label in drawn else label)
        drawn.add(label)
    for n in sorted(ff_samples):
        hull = polygon_vertices(w.ff_rows[w.ff_rows[:, 0] == n][:, 1:])
        draw_box(ax, hull, color="k", lw=1.2, ls="--", label=None if "ff" in drawn else "DS F-F: convex hull of both feet")
        drawn.add("ff")
    for zone in w.zones:
        prev = zone.prev_fixed + (dF[zone.prev_var] if zone.prev_var >= 0 else 0)
        corners = box_corners(prev, zone.yaw, [zone.lo[0], zone.hi[0], zone.lo[1], zone.hi[1]])
        draw_box(ax, corners, color="tab:green", lw=1.0, ls="--", label=None if "zone" in drawn else "safety zone (13)")
        drawn.add("zone")
    ax.plot(plan.zmp[:, 0], plan.zmp[:, 1], "s", ms=3, color="tab:blue", label="planned ZMP")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"Fig. 6: constraints of the l1 preview window at k = {plan.k} (t = {plan.k * scenario.lipm.T:.1f} s), "
                 "F-F as the convex hull", fontsize=9)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5))
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main() -> None:
    if len(sys.argv) != 2:
        print(__doc__)
        sys.exit(2)
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    scenario = load_scenario(ROOT / "scenarios" / "paper.toml")
    for name, formulation in (("fig3_l2", "l2"), ("fig4_l1", "l1"), ("fig5_linf", "linf")):
        top_view(scenario, formulation, out / f"{name}.png")
    window_figure(scenario, out / "fig6_window.png")
    print(f"wrote {', '.join(str(p) for p in sorted(out.glob('fig*.png')))}")


if __name__ == "__main__":
    main()
