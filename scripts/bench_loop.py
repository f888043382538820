"""Where the time of one simulated second goes in the closed loop, and the real-time factor.

    python scripts/bench_loop.py [--scenario scenarios/walk_forward.toml] [--formulation l1] [--seconds 10]
                                 [--set KEY=VALUE] [--log-seconds 10,60] [--repeats 3]

Runs the scenario without logging, after a short first run that loads the compiled kernels (its
time is printed separately: it is paid once per process), and prints:

- which kernels ran (``walksim._aot.status()``): ``compiled`` (the ahead-of-time extension), or
  why numba's JIT ran instead (``stale: ...``, ``disabled (WALKSIM_AOT=0)``, ``not built``, ``not loadable: ...``);
- the real-time factor (simulated over wall seconds) of ``--repeats`` plain runs (median), with
  physics (the plant's step), MPC (the pattern generator's re-plans) and IK as the result's
  ``timing`` has them, and the rest of the control tick. Each run's wall time includes its
  set-up (the model's load, the controller's construction and the first tick: ``timing``'s
  ``setup_s``), paid once per run; ``loop only`` is the factor of the ticks after it (``timing``'s
  ``loop_realtime_factor``), what a longer run approaches;
- one more run with every part of the tick timed apart (``Parts``: each method's own time,
  without the parts it calls), per simulated second: physics (``mj_step`` alone), sensing (the
  soles' contacts and the measurement the plant builds after its steps), estimate (the
  controller's kinematics of the measured state), footsteps (touch-downs, re-localised supports,
  the timeline's bookkeeping), MPC (re-plans; ``MPC glue``: the controller's share of a
  re-plan beyond the pattern generator), swing (the feet's targets), IK targets (the rest of
  ``control``: the CoM and ZMP targets, the soles' SE3, the torso's rotation, the joint
  velocities), IK (with the loads' torques and the joint command where one compiled call gives
  them, ``control.command``), falls (the fall criteria), and ``Python overhead``: the loop, the
  records and everything not in a part. The timers cost a little (``timers``: the instrumented
  run's wall time less the plain runs' median, shown apart; it is what the instrumented run's
  parts sum to beyond a plain run);
- the logging cost: the same run alternately without and with a rerun recording, for each of
  ``--log-seconds`` simulated seconds (medians of ``--repeats``): the run's wall time (the
  recorder's start and ticks), the whole cost with the recorder's construction and finish (which
  writes the file), and the process's CPU time over that (rerun's threads included); and the
  recorder's own calls (construction, start, ticks, finish) over the rest of the same run, a
  ratio taken at one moment, so steady when the machine's speed changes between runs, but
  without what the recorder costs the loop indirectly (the caches it takes from the controller).
"""

from __future__ import annotations

import argparse
import collections
import tempfile
import time
from pathlib import Path
from statistics import median

from walksim import simulate
from walksim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]

# part -> (module path, object name, attribute names): each attribute's own time goes to the part.
# An attribute the checkout lacks is skipped (so that the script times older checkouts too).
PARTS = {
    "physics": [("mujoco", None, ["mj_step"])],
    "sensing": [("walksim.plants.mujoco_plant", None, ["sense_soles"]), ("walksim.plants.sensing", "SoleSensor", ["sense"]),
                ("walksim.plants.mujoco_plant", "MujocoPlant", ["_measure", "contact"])],
    "estimate": [("walksim.control.controller", "WalkingController", ["estimate", "_estimate", "sole_poses"])],
    "footsteps": [("walksim.control.controller", "WalkingController",
                   ["early_touchdown", "land", "relocalise_supports", "support_steps", "_scheduled_touchdowns"])],
    "MPC": [("walksim.planning.pattern_generator", "PatternGenerator", ["plan"])],
    "MPC glue": [("walksim.control.controller", "WalkingController", ["replan"])],
    "swing": [("walksim.control.controller", "WalkingController",
               ["feet_targets", "swing_step", "swing_correction"])],
    "IK targets": [("walksim.control.controller", "WalkingController", ["control", "_control_fused", "_ik_targets"])],
    "IK": [("walksim.control.ik", "WholeBodyIK", ["solve", "solve_poses"]),
           ("walksim.control.command", "JointCommand", ["solve", "tick"])],  # (with the loads' torques: one call)
    "falls": [("walksim.plants.mujoco_plant", "MujocoPlant", ["fallen"])],
}


class Parts:
    """Wraps functions so that each call's own time (its wall time less that of the wrapped calls
    it makes) is added to its part [s]; ``restore`` puts the originals back."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}
        self.calls: dict[str, int] = {}
        self._stack: list[float] = []  # per open call: the time of the wrapped calls inside it
        self._undo: list[tuple[object, str, object]] = []

    def wrap(self, owner: object, attribute: str, part: str) -> None:
        original = owner.__dict__[attribute] if isinstance(owner, type) else getattr(owner, attribute)
        if isinstance(original, (staticmethod, classmethod, property)):
            return
        clock, stack, seconds, calls = time.perf_counter, self._stack, self.seconds, self.calls
        seconds.setdefault(part, 0.0)
        calls.setdefault(part, 0)

        def timed(*args, **kwargs):
            stack.append(0.0)
            start = clock()
            try:
                return original(*args, **kwargs)
            finally:
                elapsed = clock() - start
                inner = stack.pop()
                seconds[part] += elapsed - inner
                calls[part] += 1
                if stack:
                    stack[-1] += elapsed

        self._undo.append((owner, attribute, original))
        setattr(owner, attribute, timed)

    def install(self) -> "Parts":
        import importlib

        for part, places in PARTS.items():
            for module_name, owner_name, attributes in places:
                module = importlib.import_module(module_name)
                owner = getattr(module, owner_name, None) if owner_name else module
                if owner is None:
                    continue
                for attribute in attributes:
                    present = attribute in owner.__dict__ if isinstance(owner, type) else hasattr(owner, attribute)
                    if present:
                        self.wrap(owner, attribute, part)
        return self

    def restore(self) -> None:
        for owner, attribute, original in reversed(self._undo):
            setattr(owner, attribute, original)
        self._undo.clear()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "walk_forward.toml"))
    parser.add_argument("--formulation", default="l1")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="scenario override")
    parser.add_argument("--repeats", type=int, default=3, help="plain runs (median), and runs of each logging pair")
    parser.add_argument("--log-seconds", default="10", help="simulated seconds of the logging pairs, comma-separated "
                        "('' to skip)")
    args = parser.parse_args()
    # A first short run loads the compiled kernels (numba's cache; compiles them if it is empty).
    warm = simulate(load_scenario(args.scenario, [*args.set, "duration=0.5"], pushes=False), args.formulation, push=False)
    print(f"first run in this process (loads or compiles the kernels): {warm.wall_time:.2f} s wall for 0.5 s")
    try:
        from walksim._aot import status
    except ImportError:  # (an older checkout)
        pass
    else:
        print(f"kernels: {status()}")
    scenario = load_scenario(args.scenario, [*args.set, f"duration={args.seconds}"], pushes=False)
    runs = [simulate(scenario, args.formulation, push=False) for _ in range(args.repeats)]
    result = sorted(runs, key=lambda r: r.wall_time)[len(runs) // 2]
    sim, wall, t = result.sim_time, result.wall_time, result.timing
    other = wall - t["physics_s"] - t["mpc_s"] - t["ik_s"]
    print(f"{Path(args.scenario).name}, {args.formulation}, {sim:.1f} s simulated ({'fell' if result.fell else 'walked'}), "
          f"median of {len(runs)} runs")
    print(f"{'part':<14}{'ms per simulated s':>20}{'share':>8}")
    for name, seconds in (("physics", t["physics_s"]), ("MPC", t["mpc_s"]), ("IK", t["ik_s"]), ("rest", other)):
        print(f"{name:<14}{seconds / sim * 1e3:>20.1f}{seconds / wall * 100:>7.0f}%")
    loop = t.get("loop_realtime_factor")  # (None for a run of one tick; older checkouts lack it)
    loop_only = "" if loop is None else (f"; loop only {loop:.1f} (set-up {t['setup_s']:.3f} s per run: the model, "
                                         f"the controller, the first tick)")
    factors = ", ".join(f"{r.sim_time / r.wall_time:.1f}" for r in runs)
    print(f"real-time factor {sim / wall:.1f} (wall {wall:.2f} s; runs {factors}){loop_only}")

    parts = Parts().install()
    try:
        timed = simulate(scenario, args.formulation, push=False)
    finally:
        parts.restore()
    timers = timed.wall_time - wall
    parts.seconds["Python overhead"] = timed.wall_time - sum(parts.seconds.values()) - timers
    print(f"\nthe tick split into parts (one instrumented run; its timers cost {timers / sim * 1e3:.1f} ms per "
          f"simulated second, not in the parts)")
    print(f"{'part':<16}{'ms per simulated s':>20}{'share':>8}{'calls per tick':>16}")
    n_ticks = max(1, parts.calls.get("falls", 0))  # fallen() runs once a tick
    for name, seconds in parts.seconds.items():
        per_tick = parts.calls.get(name, 0) / n_ticks if name in parts.calls else float("nan")
        print(f"{name:<16}{seconds / timed.sim_time * 1e3:>20.2f}{seconds / wall * 100:>7.0f}%{per_tick:>16.2f}")

    if not args.log_seconds.strip():
        return
    from walksim.app.recording import Recorder

    from bench_recorder import timed as time_calls  # (this script's directory is on the path)

    class TimedRecorder(Recorder):
        """The recorder, its own calls timed into ``spent`` [s] (construction, start, ticks, finish)."""

    spent: dict[str, float] = collections.defaultdict(float)
    time_calls(TimedRecorder, spent)

    for seconds in [float(s) for s in args.log_seconds.split(",")]:
        logged_scenario = load_scenario(args.scenario, [*args.set, f"duration={seconds}"], pushes=False)
        # Per variant: the run's wall_time (simulate's loop: the recorder's start and ticks), the
        # whole call (the recorder's construction, which opens the file and sends the blueprint,
        # and its finish, which converts, sends and writes everything), and the process's CPU time
        # over the whole call (rerun's threads included; steadier than wall time on a busy machine).
        runs: dict[str, list[tuple[float, float, float]]] = {"plain": [], "logged": []}
        own = []  # the recorder's own calls over the rest of its run (one moment: steady when the machine's speed is not)
        size = 0
        with tempfile.TemporaryDirectory() as tmp:
            for i in range(args.repeats):  # alternated, so that a change in the machine's load hits both
                for variant in ("plain", "logged"):
                    path = f"{tmp}/run{i}.rrd"
                    spent.clear()
                    wall, cpu = time.perf_counter(), time.process_time()
                    observers = [TimedRecorder(path)] if variant == "logged" else []
                    run = simulate(logged_scenario, args.formulation, observers=observers, push=False)
                    runs[variant].append((run.wall_time, time.perf_counter() - wall, time.process_time() - cpu))
                    if observers:
                        own.append(sum(spent.values()) / (runs[variant][-1][1] - sum(spent.values())))
                size = Path(path).stat().st_size
        (p, p_all, p_cpu), (q, q_all, q_cpu) = ([median(r[j] for r in runs[v]) for j in range(3)] for v in ("plain", "logged"))
        print(f"logging {seconds:.0f} s: median wall {p:.2f} s without, {q:.2f} s with a recording (x{q / p:.2f}); "
              f"with its construction and finish x{q_all / p_all:.2f}, CPU x{q_cpu / p_cpu:.2f}; the recorder's own calls "
              f"{median(own) * 100:.1f} % of the rest of its run; recording {size / 1e6:.1f} MB")

if __name__ == "__main__":
    main()
