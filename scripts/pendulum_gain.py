"""What the pendulum promises from the adapted step, cell by cell of a push-recovery frontier
(issue 20, target 2): the LIPM yardstick's gain against the gain each formulation measured.

    python scripts/pendulum_gain.py docs/recovery_frontier.csv [--scenario scenarios/push_lateral.toml]
                                    [--set KEY=VALUE ...] [--share 0.8] [--jobs 2]

For every (direction, phase, step) of the sweep's CSV the yardstick (``walksim.planning.capture``)
takes the CoM state measured at the push's start on the robot walking without it (``fixed``), the
ZMP at the stance sole's edge along the push until the swing sole's scheduled touch-down, and the
largest impulse whose capture point then lies inside the two soles' hull (along the push, behind
the farther of their edges) with the swing sole at its reference, and moved as far along the push
as the formulations may move it, that is inside the safety zone (13) (in the stance sole's frame,
x within the zone's x range less the step, sideways from its inward to its outward bound) and,
per axis, no farther than ``mpc.max_swing_speed`` times the time from the push to the landing
point's freeze (``sim.landing_freeze``). The leg's reach (``sim.swing_reach``, which depends on
where the CoM is as the push moves it) is left out: sideways the promise is an upper bound. The
promised gain is the second impulse less the first; the measured gain a formulation's limit
less ``fixed``'s at that step. Per cell it prints both, each the median over the steps of the
per-step differences, and their ratio, and it counts the cells where the yardstick promises more
than the sweep's resolution and the measured gain is below ``--share`` of it. The same ``--set``
as the sweep's, so that the state is that of the gait swept.
"""

from __future__ import annotations

import argparse
import math
import os
from multiprocessing import Pool
from pathlib import Path
from statistics import median

import numpy as np

from walksim.app.figures import read_sweep_csv
from walksim.planning.capture import largest_capturable_impulse, sole_extent
from walksim.planning.footsteps import rotation
from walksim.plants.mujoco_plant import sole_pose_in_world
from walksim.plants.robot import SOLE_FRAMES
from walksim.scenario import load_scenario
from walksim.simulate import Observer, simulate

ROOT = Path(__file__).resolve().parents[1]


class StateAtPush(Observer):
    """An observer that keeps, at the end of the first tick at or after ``t_push`` [s], the
    controller, the measured CoM position and velocity (2,) in the world [m, m/s], and per side
    the sole's pose (x, y, yaw) in the world and its rectangle (centre in the sole frame, half
    sizes (2,) [m])."""

    def __init__(self, t_push: float):
        self.t_push, self.ctrl, self.found = t_push, None, False

    def start(self, scenario, plant, controller) -> None:
        self.ctrl = controller

    def tick(self, record) -> None:
        if self.found or record.time < self.t_push - 1e-9:
            return
        self.found = True
        data = record.plant.data
        com, com_velocity = self.ctrl.measure_com(record.after)
        self.com, self.com_velocity = com[:2], com_velocity[:2]
        self.soles, self.rectangles = {}, {}
        for side, name in SOLE_FRAMES.items():
            site, geom = data.site(name), data.geom(name)
            self.soles[side] = sole_pose_in_world(data, name)
            self.rectangles[side] = ((site.xmat.reshape(3, 3).T @ (geom.xpos - site.xpos))[:2],
                                     data.model.geom(name).size[:2].copy())


def yardstick(probe: StateAtPush, step: int, direction_deg: float, duration: float,
              displacements: list[np.ndarray]) -> list[float]:
    """The LIPM's largest capturable impulse [N s] of a push of ``duration`` [s] along
    ``direction_deg`` [deg, world] that starts at the probe's time in the single support of
    ``step``, with the swing sole at its reference moved by each of ``displacements`` ((2,) [m]
    in the world). Captured means the capture point at touch-down inside the double support's
    hull, so along the push it may reach the farther of the two soles' edges: pushed backwards or
    towards the stance side that is the stance sole's (the ZMP's own edge; a capture point that
    stays behind it needs no step)."""
    ctrl, omega = probe.ctrl, probe.ctrl.lipm.omega
    support, swing = ctrl.footholds.steps[step], ctrl.footholds.steps[step + 1]
    u = np.array([np.cos(np.radians(direction_deg)), np.sin(np.radians(direction_deg))])
    xi_0 = float(u @ (probe.com + probe.com_velocity / omega))
    zmp = sole_extent(probe.soles[support.side], *probe.rectangles[support.side], u)
    reference = np.r_[ctrl.footholds.to_world(swing.position_in_world), swing.yaw]
    far_edge = sole_extent(reference, *probe.rectangles[swing.side], u)
    tau = round(float(ctrl.footholds.timeline.touchdown[step + 1]) * ctrl.lipm.T - probe.t_push, 9)  # a push may end at it
    if duration > tau:  # the push outlasts the single support: outside the yardstick's model
        return [math.nan] * len(displacements)
    return [largest_capturable_impulse(xi_0, zmp, max(zmp, far_edge + float(u @ d)), duration, tau, ctrl.robot.mass, omega)
            for d in displacements]


def farthest_displacement(probe: StateAtPush, step: int, direction_deg: float) -> np.ndarray:
    """(2,) [m] in the world: the displacement of the swing sole from its reference farthest along
    the push that the safety zone and the landing point's speed from the push to its freeze allow
    (a corner of their intersection, a box in the stance sole's frame)."""
    ctrl = probe.ctrl
    mpc, sim, timeline = ctrl.scenario.mpc, ctrl.sim, ctrl.footholds.timeline
    support, swing = ctrl.footholds.steps[step], ctrl.footholds.steps[step + 1]
    axes = rotation(support.yaw).T  # rows: the stance frame's x, y
    outward = 1.0 if swing.side == "left" else -1.0
    rel = axes @ (swing.position_in_world - support.position_in_world)  # the reference step in the stance frame
    lift, land = (sample * ctrl.lipm.T for sample in timeline.swing_samples(step + 1))
    freeze = lift + sim.landing_freeze * (land - lift)
    speed = mpc.max_swing_speed * max(freeze - probe.t_push, 0.0)
    x_lo, x_hi, y_lo, y_hi = -speed, speed, -speed, speed
    if mpc.safety_zone is not None:
        x0, x1, in0, out1 = mpc.safety_zone
        x_lo, x_hi = max(x_lo, x0 - rel[0]), min(x_hi, x1 - rel[0])
        width = outward * rel[1]  # the reference's sideways offset, outwards
        lat = sorted((outward * (in0 + ctrl.scenario.gait.step_width - width),
                      outward * (out1 + ctrl.scenario.gait.step_width - width)))
        y_lo, y_hi = max(y_lo, lat[0]), min(y_hi, lat[1])
    u_local = axes @ np.array([np.cos(np.radians(direction_deg)), np.sin(np.radians(direction_deg))])
    local = np.array([x_hi if u_local[0] > 0 else x_lo, y_hi if u_local[1] > 0 else y_lo])
    return axes.T @ local


def cell_yardsticks(job) -> list[tuple[float, int, float, float, float]]:
    """(phase, step, direction, impulse at the reference, impulse moved) for every direction of
    one (phase, step): one unpushed run."""
    path, overrides, phase, step, directions, duration = job
    scenario = load_scenario(path, [*overrides, f"pushes.0.step={step}", f"pushes.0.phase={phase}"])
    probe = StateAtPush(scenario.pushes[0].start)
    simulate(scenario, "fixed", observers=[probe], push=False)
    out = []
    for d in directions:
        at_reference, moved = yardstick(probe, step, d, duration, [np.zeros(2), farthest_displacement(probe, step, d)])
        out.append((phase, step, d, at_reference, moved))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("frontier", help="CSV of walksim sweep (its impulse_by_step_Ns column)")
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "push_lateral.toml"))
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="the sweep's overrides")
    parser.add_argument("--duration", type=float, default=0.1, help="the sweep's push duration [s]")
    parser.add_argument("--resolution", type=float, default=0.1, help="the sweep's resolution [N s]")
    parser.add_argument("--share", type=float, default=0.8, help="of the promised gain that counts as realised")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--markdown", action="store_true", help="also the cells that promise a gain as a markdown table")
    args = parser.parse_args()
    limits = {(c.formulation, c.direction_deg, c.phase): dict(zip(c.steps, c.impulse_by_step))
              for c in read_sweep_csv(args.frontier) if c.status == "ok"}  # -> {step: impulse [N s]}
    directions = sorted({d for _, d, _ in limits})
    phases = sorted({p for _, _, p in limits})
    steps = sorted({s for v in limits.values() for s in v})
    jobs = [(os.path.abspath(args.scenario), args.set, p, s, directions, args.duration) for p in phases for s in steps]
    with Pool(args.jobs) as pool:
        sticks = {(p, s, d): (a, b) for batch in pool.map(cell_yardsticks, jobs) for p, s, d, a, b in batch}
    forms = [f for f in dict.fromkeys(f for f, _, _ in limits) if f != "fixed"]
    print(f"{Path(args.frontier).name}: LIPM yardstick (the swing sole at its reference / moved as far along the push "
          f"as the zone and the landing point's speed allow), medians over steps {' '.join(map(str, steps))} [N s]")
    print(f"{'cell':>16} {'LIPM ref':>9} {'moved':>6} {'promised':>9} {'fixed':>6}  "
          + "  ".join(f"{f + ' gain':>10} {'share':>6}" for f in forms))
    short = {f: [] for f in forms}
    promising = 0
    table = [f"| cell | promised [N s] | {' | '.join(forms)} |", "|---" * (len(forms) + 2) + "|"]
    for p in phases:
        for d in directions:
            promised = median(sticks[(p, s, d)][1] - sticks[(p, s, d)][0] for s in steps)
            fixed = limits.get(("fixed", d, p))
            line = (f"{d:6g} deg {p:4g}  {median(sticks[(p, s, d)][0] for s in steps):9.2f} "
                    f"{median(sticks[(p, s, d)][1] for s in steps):6.2f} {promised:9.2f} "
                    f"{median(fixed.values()) if fixed else math.nan:6.2f}  ")
            cells, row = [], []
            counts = promised > args.resolution + 1e-9
            promising += counts
            for f in forms:
                mine = limits.get((f, d, p))
                if not (mine and fixed):
                    cells.append(f"{'-':>10} {'-':>6}")
                    row.append("-")
                    continue
                gain = median(mine[s] - fixed[s] for s in steps)
                share = gain / promised if promised > 1e-9 else math.nan
                cells.append(f"{gain:+10.2f} {share * 100:5.0f}%")
                row.append(f"{gain:+.2f}" + (f" ({share * 100:.0f} %)" if gain > 0 else ""))
                if counts and gain < args.share * promised - 1e-9:
                    short[f].append(f"{d:g} deg {p:g}")
            print(line + "  ".join(cells))
            if counts:
                table.append(f"| {d:g} deg, {p:g} | {promised:.2f} | {' | '.join(row)} |")
    outside = sum(math.isnan(sticks[(p, s, d)][0]) for p in phases for d in directions for s in steps)
    if outside:
        print(f"(nan: in {outside} of the (direction, phase, step) probes the {args.duration:g} s push outlasts the single support, which the yardstick does not cover)")
    print(f"cells where the yardstick promises more than {args.resolution:g} N s: {promising} of "
          f"{len(phases) * len(directions)}; below {args.share * 100:.0f} % of it:")
    for f in forms:
        print(f"  {f:5s} {len(short[f])}" + (f" ({', '.join(short[f])})" if short[f] else ""))
    if args.markdown:
        print("\n".join(["", *table]))


if __name__ == "__main__":
    main()
