"""Figures 3-6 of Dimitrov, Paolillo and Wieber (ICRA 2011), reproduced on the ideal LIPM plant.

    python scripts/paper_figures.py OUTDIR

fig3_l2.png, fig4_l1.png, fig5_linf.png: top view of the paper's push scenario (reference feet in
black, the feet where the controller put them in red, ZMP as blue squares, CoM as a blue line).
fig6_window.png: the constraints of one preview window of l1 just after the push: fixed single
support, variable feet, F-V and V-V double support, the F-F double support that starts a window,
and the safety zones.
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


def top_view(scenario, formulation: str, path: Path) -> None:
    com, zmp = [], []
    final = {}

    def record(pg, plan, state):
        com.append(state[0].copy())
        if plan.found:
            zmp.append(plan.zmp[0])
        final["pg"] = pg

    result = run_lipm(scenario, formulation, True, record)
    pg = final["pg"]
    fig, ax = plt.subplots(figsize=(9, 4))
    for m, step in enumerate(pg.steps):
        box = scenario.mpc.zmp_box(step.side)
        draw_box(ax, box_corners(step.position_in_world, step.yaw, box), color="k", lw=1.0)
        if np.linalg.norm(pg.planned[m] - step.position_in_world) > 1e-6:
            draw_box(ax, box_corners(pg.planned[m], step.yaw, box), color="r", lw=1.4)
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
    outcome = "fell" if result.fell else "walked"
    ax.set_title(f"{TITLES[formulation]} ({outcome}; final foot deviation {result.final_foot_deviation * 1e3:.3f} mm)", fontsize=9)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def window_figure(scenario, path: Path) -> None:
    """The constraints of one l1 window during the first right single support, after the push."""
    snapshots = {}

    def record(pg, plan, state):
        if plan.k == 6:
            snapshots["ss"] = (pg, plan)
        if "ff" not in snapshots and plan.window.ff.any():
            snapshots["ff"] = (plan.window, pg.planned.copy())

    run_lipm(scenario, "l1", True, record)
    pg, plan = snapshots["ss"]
    w = plan.window
    dF = (plan.qp.dF_map @ plan.solution.x).reshape(-1, 2)
    fig, ax = plt.subplots(figsize=(9, 5))
    colours = {"SS fixed": "k", "SS variable": "r", "DS F-V": "tab:orange", "DS V-V": "tab:purple"}
    drawn = set()
    for n in range(w.N):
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
    for zone in w.zones:
        prev = zone.prev_fixed + (dF[zone.prev_var] if zone.prev_var >= 0 else 0)
        corners = box_corners(prev, zone.yaw, [zone.lo[0], zone.hi[0], zone.lo[1], zone.hi[1]])
        draw_box(ax, corners, color="tab:green", lw=1.0, ls=":", label=None if "zone" in drawn else "safety zone (13)")
        drawn.add("zone")
    ff_window, planned = snapshots["ff"]
    for n in np.flatnonzero(ff_window.ff):
        for theta in (0.0, ff_window.theta_max):
            p = ff_window.centre[n] + theta * ff_window.ff_dir[n]
            corners = box_corners(p, ff_window.yaw[n], [ff_window.lo[n, 0], ff_window.hi[n, 0], ff_window.lo[n, 1], ff_window.hi[n, 1]])
            draw_box(ax, corners, color="tab:cyan", lw=1.0, label=None if "ff" in drawn else f"F-F at theta = 0 and {ff_window.theta_max} (window at k = {ff_window.k})")
            drawn.add("ff")
    ax.plot(plan.zmp[:, 0], plan.zmp[:, 1], "s", ms=3, color="tab:blue", label="planned ZMP")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"Fig. 6: constraints of the l1 preview window at k = {plan.k} (t = {plan.k * scenario.lipm.T:.1f} s)", fontsize=9)
    ax.legend(fontsize=7, loc="upper left")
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
