"""Where the time of one simulated second goes in the closed loop, and the real-time factor.

    python scripts/bench_loop.py [--scenario scenarios/walk_forward.toml] [--formulation l1] [--seconds 10] [--set KEY=VALUE]

Runs the scenario without logging and prints, per simulated second: physics (mj_step), MPC
(window + QP + solve), IK, and the rest of the control tick (sensing, swing feet, fall checks),
with the real-time factor (simulated over wall seconds), after a short first run that loads the
compiled kernels (its time is printed separately: it is paid once per process).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from walksim import simulate
from walksim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "walk_forward.toml"))
    parser.add_argument("--formulation", default="l1")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="scenario override")
    args = parser.parse_args()
    # A first short run loads the compiled kernels (numba's cache; compiles them if it is empty).
    warm = simulate(load_scenario(args.scenario, [*args.set, "duration=0.5"], pushes=False), args.formulation, push=False)
    print(f"first run in this process (loads or compiles the kernels): {warm.wall_time:.2f} s wall for 0.5 s")
    scenario = load_scenario(args.scenario, [*args.set, f"duration={args.seconds}"], pushes=False)
    result = simulate(scenario, args.formulation, push=False)
    sim = result.sim_time
    t = result.timing
    other = result.wall_time - t["physics_s"] - t["mpc_s"] - t["ik_s"]
    print(f"{Path(args.scenario).name}, {args.formulation}, {sim:.1f} s simulated ({'fell' if result.fell else 'walked'})")
    print(f"{'part':<10}{'ms per simulated s':>20}{'share':>8}")
    for name, seconds in (("physics", t["physics_s"]), ("MPC", t["mpc_s"]), ("IK", t["ik_s"]), ("rest", other)):
        print(f"{name:<10}{seconds / sim * 1e3:>20.1f}{seconds / result.wall_time * 100:>7.0f}%")
    print(f"real-time factor {result.realtime_factor:.1f} (wall {result.wall_time:.2f} s)")
    # Logging cost: the same run, alternately without and with a rerun recording.
    import tempfile

    from walksim.app.recording import Recorder

    plain, logged, size = [], [], 0
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(3):
            plain.append(simulate(scenario, args.formulation, push=False).wall_time)
            path = f"{tmp}/run{i}.rrd"
            logged.append(simulate(scenario, args.formulation, observers=[Recorder(path)], push=False).wall_time)
            size = Path(path).stat().st_size
    p, q = sorted(plain)[1], sorted(logged)[1]
    print(f"logging: median wall {p:.2f} s without, {q:.2f} s with a recording (x{q / p:.2f}); recording {size / 1e6:.1f} MB for {sim:.0f} s")


if __name__ == "__main__":
    main()
