"""The command line: ``walksim run | compare | check | list | sweep | envelope``."""

from __future__ import annotations

import argparse
import os
import sys

from .._version import __version__
from ..errors import ScenarioError, WalksimError
from ..planning.mpc.params import FORMULATIONS

EXAMPLES = """examples:
  walksim run push_lateral --formulation l1          (a shipped scenario, by name)
  walksim run scenarios/push_lateral.toml --formulation l1
  walksim run scenarios/paper.toml --plant lipm --formulation fixed --json out.json
  walksim run scenarios/walk_forward.toml --set gait.step_length=0.05 --no-push
  walksim run scenarios/push_lateral.toml --video push.mp4 --plot push.png
  walksim compare scenarios/push_lateral.toml --formulations fixed,l1 --video compare.mp4
  walksim check scenarios/
  walksim list                                       (the shipped scenarios)
  walksim list scenarios/
"""


def _media_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--video-speed", type=float, default=1.0, metavar="X",
                   help="simulated seconds per second of video (default: 1, real time; 0.25: four times slower)")
    p.add_argument("--video-size", default="640x480", metavar="WxH", help="video size in pixels, of each panel (default: 640x480)")
    p.add_argument("--video-fps", type=float, default=30.0, metavar="FPS", help="video frames per second (default: 30)")


def _backend_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="where the runs happen: local worker processes (default), or Ray (needs walksim[ray]): one task per run")
    p.add_argument("--address", metavar="ADDR", help="with --backend ray, the Ray cluster to use: auto (RAY_ADDRESS, or the "
                   "cluster 'ray start' started on this machine) or HOST:PORT of its head (default: RAY_ADDRESS if set, else "
                   "a Ray instance of --jobs CPUs started here for the command)")


SWEEP_SEARCH = """how a cell is found: a coarse scan refined around its first fall. The scan tries
--scan, 2 --scan, ... (4 at a time) until two consecutive impulses fell (or --max-impulse);
once its first fall F is known it also tries every multiple of --resolution between the last
scanned impulse below F and F. A cell reports two numbers: impulse_max, the largest tried
impulse below which every tried impulse survived (what --steps takes the median of), and
impulse_survived_max, the largest tried impulse that survived (near a limit survival is not
monotone: a fall can sit between survived impulses). Which impulses are tried depends only on
the outcomes, so every backend and number of workers gives the same cells.

With --grid-from LO every impulse LO, LO + --resolution, ..., --max-impulse is tried, and
impulse_max is the survival area LO + --resolution x (survived - 1): the largest impulse that a
survival monotone in the impulse, with the same count, would reach. It does not depend on which
impulses a search happens to try (holes near a limit), at the cost of more runs.

Each finished cell is appended to OUT.cells.jsonl as it finishes; after an interrupt (Ctrl-C
stops every run and keeps the finished cells) --resume goes on from it, skipping them;
without --resume a sweep starts OUT.cells.jsonl afresh."""


class _Version(argparse.Action):
    """``--version``: the version and which kernels run (``walksim._aot.status``), looked up only
    when asked."""

    def __init__(self, option_strings, dest, help=None):
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from .._aot import status

        print(f"walksim {__version__}\nkernels: {status()}")
        parser.exit()


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="walksim",
        description="Closed-loop walking simulation with the linear MPC of Dimitrov, Paolillo and Wieber (ICRA 2011).",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--version", action=_Version, help="show the version and which kernels run, and exit")
    sub = p.add_subparsers(dest="command", required=True)

    run = sub.add_parser(
        "run",
        help="run one scenario with one formulation and print its outcome",
        epilog="examples:\n  walksim run scenarios/paper.toml --plant lipm --formulation l1\n"
        "  walksim run scenarios/push_lateral.toml --json result.json\n"
        "exit status: 0 when the outcome matches the scenario's expectation (or there is none), 1 when not, 2 on bad input",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    run.add_argument("scenario", help="scenario TOML file, or the name of a shipped one (walksim list)")
    run.add_argument("--plant", choices=("mujoco", "lipm"), help="override the scenario's plant")
    run.add_argument("--formulation", choices=FORMULATIONS, default="l1", help="footstep formulation (default: l1)")
    run.add_argument("--no-push", action="store_true", help="drop the scenario's pushes")
    run.add_argument("--json", metavar="OUT", help="write the result as JSON")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key (repeatable), e.g. gait.step_length=0.05")
    run.add_argument("--rerun", metavar="OUT.rrd", help="write a rerun recording (MuJoCo plant; no viewer needed)")
    run.add_argument("--spawn", action="store_true", help="open a rerun viewer (needs a display)")
    run.add_argument("--video", metavar="OUT.mp4", help="render the run to a video: .mp4, .gif or .webp (MuJoCo plant; "
                     "needs walksim[video] and a headless OpenGL: EGL or OSMesa)")
    run.add_argument("--plot", metavar="OUT.png", help="write a figure of the run: top view, ZMP margin, CoM height, torso tilt, foot deviation")
    _media_options(run)

    cmp = sub.add_parser(
        "compare",
        help="run one scenario with several formulations; print their outcomes and render them side by side",
        epilog="examples:\n  walksim compare scenarios/push_lateral.toml --formulations fixed,l1 --video compare.mp4\n"
        "  walksim compare scenarios/push_lateral.toml --formulations fixed,l1 --video docs/media/push_lateral.gif "
        "--video-size 320x240 --video-fps 15\n"
        "exit status: 0 when every outcome matches the scenario's expectation (or there is none), 1 when not, 2 on bad input",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    cmp.add_argument("scenario", help="scenario TOML file (MuJoCo plant for --video)")
    cmp.add_argument("--formulations", default="fixed,l1", help="comma-separated (default: fixed,l1)")
    cmp.add_argument("--video", metavar="OUT.mp4", help="the runs side by side, each labelled with its formulation and outcome")
    cmp.add_argument("--plot-dir", metavar="DIR", help="write the figure of each run there as SCENARIO_FORMULATION.png")
    cmp.add_argument("--no-push", action="store_true", help="drop the scenario's pushes")
    cmp.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key (repeatable)")
    _media_options(cmp)

    chk = sub.add_parser(
        "check",
        help="run every (scenario, formulation) that has an expectation, in parallel; exit 1 on a mismatch",
        epilog="examples:\n  walksim check scenarios/\n  walksim check scenarios/paper.toml scenarios/walk_forward.toml --json check.json\n"
        "exit status: 0 when every outcome matches, 1 on any mismatch (a crashed run is one), 2 on bad input",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    chk.add_argument("paths", nargs="*", help="scenario files or directories (default: the shipped scenarios)")
    chk.add_argument("--json", metavar="OUT", help="write the table as JSON")
    chk.add_argument("--jobs", type=int, help="parallel runs (default: the number of cores)")
    chk.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a key in every scenario")
    chk.add_argument("--rerun-dir", metavar="DIR", help="keep the rerun recordings of the runs that do not match")
    chk.add_argument("--timeout", type=float, metavar="S", help="wall-clock limit of one run [s]; a run past it is "
                     "a row 'timeout' (default: 60 s + 30 s per simulated second)")
    chk.add_argument("--video-dir", metavar="DIR", help="keep a video of each run that does not match (SCENARIO_FORMULATION.mp4)")
    chk.add_argument("--plot-dir", metavar="DIR", help="keep the figure of each run that does not match (SCENARIO_FORMULATION.png)")
    _backend_options(chk)

    sw = sub.add_parser(
        "sweep",
        help="largest survivable push impulse per formulation, direction and phase (coarse scan, refined)",
        epilog="examples:\n  walksim sweep scenarios/push_lateral.toml --formulations fixed,l1,linf --directions 8 --phases 0.5\n"
        "  walksim sweep scenarios/push_lateral.toml --directions 4 --phases 0.25,0.75 --out out/frontier\n"
        "  walksim sweep push_lateral --out out/frontier --resume                  (go on after an interrupt)\n"
        "  walksim sweep push_lateral --backend ray --address auto                  (on a Ray cluster)\n"
        "writes OUT.csv, OUT.json and OUT.png (polar plot of the recovery frontier) and OUT.cells.jsonl\n\n" + SWEEP_SEARCH,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sw.add_argument("scenario", help="scenario TOML file (or a shipped one's name) with one [[pushes]] timed by step")
    sw.add_argument("--formulations", default="fixed,l1,linf", help="comma-separated (default: fixed,l1,linf)")
    sw.add_argument("--directions", type=int, default=8, help="push directions, evenly spaced over 360 deg (default: 8)")
    sw.add_argument("--phases", default="0.5", help="comma-separated fractions of the single support (default: 0.5)")
    sw.add_argument("--duration", type=float, default=0.1, help="push duration [s] (default: 0.1)")
    sw.add_argument("--scan", type=float, default=0.25, help="the coarse scan's step [N s] (default: 0.25)")
    sw.add_argument("--resolution", type=float, default=0.1, help="the refinement's step around the first fall, "
                    "or with --grid-from the grid's [N s] (default: 0.1)")
    sw.add_argument("--max-impulse", type=float, default=10.0, help="the scan's ceiling [N s] (default: 10)")
    sw.add_argument("--grid-from", type=float, metavar="LO", help="instead of the scan, try LO, LO + --resolution, ... "
                    "up to --max-impulse and report the survival area (below) [N s]")
    sw.add_argument("--steps", default="", help="support steps to push in, comma separated, all with the same support "
                    "foot; each cell reports the median over them (default: the scenario's push step)")
    sw.add_argument("--out", default="sweep", help="output stem (default: sweep)")
    sw.add_argument("--jobs", type=int, help="parallel runs (default: the number of cores)")
    sw.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key (repeatable)")
    sw.add_argument("--rerun-dir", metavar="DIR", help="keep, per cell, the recording of the smallest impulse that fell")
    sw.add_argument("--timeout", type=float, metavar="S", help="wall-clock limit of one run [s]; a cell with a run "
                    "past it reports 'timeout' (default: 60 s + 30 s per simulated second)")
    sw.add_argument("--video-dir", metavar="DIR", help="keep, per cell, a video of the smallest impulse that fell")
    sw.add_argument("--plot-dir", metavar="DIR", help="keep, per cell, the figure of the smallest impulse that fell")
    sw.add_argument("--resume", action="store_true", help="go on with the interrupted sweep of OUT.cells.jsonl: skip its "
                    "finished cells (crashed ones are run again); the other options and walksim's code must be the same")
    _backend_options(sw)

    env = sub.add_parser(
        "envelope",
        help="walk a grid of gaits (step length, lateral step, turning, single support) with every formulation, unpushed",
        epilog="examples:\n  walksim envelope --jobs 2 --out out/envelope\n"
        "  walksim envelope --grid full --formulations l1,linf --steps 20\n"
        "writes OUT.csv, OUT.json and OUT.png (fall / no-fall, touch-down timing and landing errors per gait and formulation)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    env.add_argument("scenario", nargs="?", help="scenario whose other keys the gaits override (default: the schema's defaults)")
    env.add_argument("--grid", choices=("default", "full"), default="default",
                     help="default: the envelope's limits and corners (18 gaits); full: forward x turning and forward x sideways at 3 single supports (108 gaits)")
    env.add_argument("--formulations", default=",".join(FORMULATIONS), help=f"comma-separated (default: {','.join(FORMULATIONS)})")
    env.add_argument("--steps", type=int, default=20, help="walking steps per run (default: 20)")
    env.add_argument("--out", default="envelope", help="output stem (default: envelope)")
    env.add_argument("--jobs", type=int, help="parallel runs (default: the number of cores)")
    env.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key in every run")
    _backend_options(env)

    lst = sub.add_parser("list", help="list scenarios with their descriptions (default: the shipped ones)",
                         epilog="examples:\n  walksim list\n  walksim list my_scenarios/", formatter_class=argparse.RawDescriptionHelpFormatter)
    lst.add_argument("directory", nargs="?", help="folder of scenario files (default: the shipped scenarios)")
    return p


def _cmd_run(args) -> int:
    from pathlib import Path

    from ..outputs import check_output
    from ..resources import scenario_path
    from ..simulate import simulate
    from ..scenario import load_scenario

    args.scenario = str(scenario_path(args.scenario))
    # --plant is validated like a key of the file (pushes on bodies of the model, the rates
    # against the model's physics step), not swapped in after the checks.
    scenario = load_scenario(args.scenario, args.set + ([f"plant='{args.plant}'"] if args.plant else []),
                             pushes=not args.no_push)
    for note in scenario.notes:
        print(f"walksim: note: {note}", file=sys.stderr)
    # Every output is checked before the simulation, so a bad path costs no run.
    if args.json:
        check_output(args.json, "--json")
    # Media first: their checks (GL backend, encoder, paths) fail before the recording is opened.
    observers = _media(args, scenario, args.video, args.plot)
    recorder = None
    if args.rerun or args.spawn:
        if scenario.plant != "mujoco":
            raise ScenarioError(f"{args.scenario}: plant: --rerun and --spawn record the MuJoCo plant (valid: plant = 'mujoco')")
        if args.rerun:
            check_output(args.rerun, "--rerun")
        from .recording import Recorder

        recorder = Recorder(args.rerun, args.spawn, Path(args.scenario).read_text(errors="replace"))
    observers += [recorder] if recorder else []
    try:
        result = simulate(scenario, args.formulation, observers=observers, push=not args.no_push)
    finally:
        if recorder is not None:
            recorder.discard()  # a run that did not finish leaves no temporary file
    if args.no_push:
        result.expected = None  # the expectation is for the scenario with its pushes
    print(result.summary())
    if args.json:
        result.write_json(args.json, "--json")
    return 0 if result.matches_expectation else 1


def _video_setup(args, scenario, path: str):
    """(size, fps, speed, an open Canvas) after checking the plant, the path, the options, the
    encoder and the GL backend (WalksimError, one line, on any)."""
    from .video import Canvas, check_encoder, parse_size

    if scenario.plant != "mujoco":
        raise ScenarioError(f"{args.scenario}: plant: --video renders the MuJoCo plant (valid: plant = 'mujoco')")
    check_encoder(path)
    size = parse_size(args.video_size)
    if not 0.01 <= args.video_speed <= 100:
        raise ScenarioError(f"--video-speed: {args.video_speed} (valid: 0.01 to 100 simulated seconds per second)")
    if not 1 <= args.video_fps <= 120:
        raise ScenarioError(f"--video-fps: {args.video_fps} (valid: 1 to 120)")
    return size, args.video_fps, args.video_speed, Canvas(*size)


def _media(args, scenario, video: str | None, plot: str | None) -> list:
    """The observers of ``walksim run --video/--plot``, checked before the run."""
    observers = []
    if plot:
        from .figures import FigureRecorder, check_figure_path

        check_figure_path(plot)
        observers.append(FigureRecorder(plot))
    if video:
        from .video import VideoRecorder

        size, fps, speed, canvas = _video_setup(args, scenario, video)
        observers.append(VideoRecorder(video, size, fps, speed, canvas=canvas))
    return observers


def _cmd_compare(args) -> int:
    from ..resources import scenario_path
    from ..simulate import simulate
    from ..scenario import load_scenario

    args.scenario = str(scenario_path(args.scenario))
    formulations = [f for f in args.formulations.split(",") if f]
    bad = [f for f in formulations if f not in FORMULATIONS]
    if bad or not formulations:
        raise ScenarioError(f"--formulations: unknown {', '.join(bad) or '(none)'} (valid: {', '.join(FORMULATIONS)})")
    if args.plot_dir and not os.path.isdir(args.plot_dir):
        raise ScenarioError(f"--plot-dir {args.plot_dir}: no such directory")
    scenario = load_scenario(args.scenario, args.set, pushes=not args.no_push)
    setup = _video_setup(args, scenario, args.video) if args.video else None
    from .figures import FigureRecorder
    from .video import VideoRecorder, write_video

    videos, ok = [], True
    for formulation in formulations:
        observers = []
        if setup:
            videos.append(VideoRecorder(None, setup[0], setup[1], setup[2]))
            observers.append(videos[-1])
        if args.plot_dir:
            observers.append(FigureRecorder(os.path.join(args.plot_dir, f"{scenario.name}_{formulation}.png")))
        result = simulate(scenario, formulation, observers=observers, push=not args.no_push)
        if args.no_push:
            result.expected = None
        ok &= result.matches_expectation
        print("\n".join(result.summary().splitlines()[:3]))
    if setup:
        size, fps, speed, canvas = setup
        frames = write_video(args.video, videos, size, fps, speed, canvas)
        print(f"wrote {args.video} ({frames} frames, {len(videos)} panels of {size[0]}x{size[1]})")
    return 0 if ok else 1


def _media_dirs(args) -> None:
    """Check --video-dir and --plot-dir of check and sweep before any run (the GL backend in a
    separate process: the runs render in forked workers, which must not inherit a context)."""
    from .media import check_dirs

    check_dirs(args.video_dir, args.plot_dir)


def _cmd_check(args) -> int:
    from ..outputs import check_output
    from .check import format_table, run_check, write_json
    from ..resources import scenarios_dir

    if args.json:
        check_output(args.json, "--json")
    _media_dirs(args)
    rows = run_check(args.paths or [str(scenarios_dir())], args.set, args.jobs, args.rerun_dir, timeout=args.timeout,
                     video_dir=args.video_dir, plot_dir=args.plot_dir, backend=args.backend, address=_address(args))
    print(format_table(rows))
    if args.json:
        write_json(rows, args.json)
    return 0 if all(r.ok for r in rows) else 1


def _cmd_sweep(args) -> int:
    from ..resources import scenario_path
    from .sweep import run_sweep, write_outputs

    args.scenario = str(scenario_path(args.scenario))

    formulations = [f for f in args.formulations.split(",") if f]
    bad = [f for f in formulations if f not in FORMULATIONS]
    if bad:
        raise ScenarioError(f"--formulations: unknown {', '.join(bad)} (valid: {', '.join(FORMULATIONS)})")
    try:
        phases = [float(p) for p in args.phases.split(",")]
    except ValueError:
        raise ScenarioError(f"--phases: {args.phases!r} is not a list of numbers (valid: fractions in [0, 1])") from None
    if not all(0.0 <= p <= 1.0 for p in phases):
        raise ScenarioError(f"--phases: {args.phases} (valid: fractions in [0, 1])")
    if not 1 <= args.directions <= 360 or not args.resolution > 0 or not args.duration > 0:
        raise ScenarioError("--directions must be in [1, 360], --resolution and --duration > 0")
    try:
        steps = [int(m) for m in args.steps.split(",") if m.strip()]
    except ValueError:
        raise ScenarioError(f"--steps: {args.steps!r} is not a list of step numbers (valid: e.g. 3,5,7)") from None
    from .sweep import check_outputs

    check_outputs(args.out)
    _media_dirs(args)
    from .journal import journal_path
    from .sweep import SweepInterrupted

    try:
        cells = run_sweep(args.scenario, formulations, args.directions, phases, args.duration, args.resolution, args.set,
                          args.jobs, rerun_dir=args.rerun_dir, steps=steps, timeout=args.timeout, video_dir=args.video_dir,
                          plot_dir=args.plot_dir, scan=args.scan, max_impulse=args.max_impulse,
                          search="scan" if args.grid_from is None else "grid", grid_from=args.grid_from, backend=args.backend,
                          address=_address(args), journal=journal_path(args.out), resume=args.resume)
    except SweepInterrupted as stop:
        import shlex

        again = [*args.argv, *([] if args.resume else ["--resume"])]
        print(f"walksim sweep: interrupted; {stop.done} of {stop.total} cells finished, kept in {stop.journal}; "
              f"to go on: walksim {shlex.join(again)}", file=sys.stderr)
        return 130
    several = len(cells[0].steps) > 1
    label = "all below [N s]" if args.grid_from is None else "area [N s]"
    print(f"{'formulation':<12}{'direction':>10}{'phase':>7}{label:>17}{'largest [N s]':>15}"
          + (f"   by step ({', '.join(map(str, cells[0].steps))})" if several else ""))
    for c in cells:
        if c.status == "ok":
            value = f"{c.impulse_max:>17.2f}{c.impulse_survived_max:>15.2f}"
        else:
            value = f"{c.status.split(':')[0]:>17}{'':>15}"
        print(f"{c.formulation:<12}{c.direction_deg:>9.0f}\u00b0{c.phase:>7.2f}{value}"
              + ("   " + " ".join(f"{x:.2f}" for x in c.impulse_by_step) if several else ""))
    print("wrote " + ", ".join(write_outputs(cells, args.out)))
    return 0


def _cmd_envelope(args) -> int:
    from .envelope import default_grid, format_table, full_grid, run_envelope, write_outputs

    if not 1 <= args.steps <= 1000:
        raise ScenarioError(f"--steps {args.steps} (valid: 1 to 1000)")
    grid = default_grid() if args.grid == "default" else full_grid()
    cells = run_envelope(grid, [f for f in args.formulations.split(",") if f], args.scenario, args.set, args.steps,
                         args.jobs, backend=args.backend, address=_address(args))
    print(format_table(cells))
    print("wrote " + ", ".join(write_outputs(cells, args.out)))
    return 0


def _cmd_list(args) -> int:
    from pathlib import Path

    from ..resources import scenarios_dir
    from ..scenario import load_scenario

    directory = Path(args.directory) if args.directory else scenarios_dir()
    if not directory.is_dir():
        raise ScenarioError(f"{directory}: no such directory")
    files = sorted(directory.glob("*.toml"))
    width = max((len(f.stem) for f in files), default=0)
    for f in files:
        sc = load_scenario(f)
        print(f"{f.stem:<{width}}  [{sc.plant:6s}] {sc.description}")
    return 0


def _address(args) -> str | None:
    """``--address`` (``auto`` is Ray's own, RAY_ADDRESS first), with the backend checked before any run."""
    from .backend import check_backend

    check_backend(args.backend, args.address)
    return args.address


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    try:
        return {"run": _cmd_run, "compare": _cmd_compare, "check": _cmd_check, "sweep": _cmd_sweep, "envelope": _cmd_envelope,
                "list": _cmd_list}[args.command](args)
    except WalksimError as exc:
        print(f"walksim: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # check, envelope: their runs are stopped; nothing is written
        print(f"walksim {args.command}: interrupted; nothing written", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into a reader that stopped (walksim run ... | head)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


if __name__ == "__main__":
    sys.exit(main())
