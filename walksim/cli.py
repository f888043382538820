"""The command line: ``walksim run | check | list | sweep``."""

from __future__ import annotations

import argparse
import sys

from . import __version__
from .errors import ScenarioError, WalksimError
from .mpc.params import FORMULATIONS

EXAMPLES = """examples:
  walksim run scenarios/push_lateral.toml --formulation l1
  walksim run scenarios/paper.toml --plant lipm --formulation fixed --json out.json
  walksim run scenarios/walk_forward.toml --set gait.step_length=0.05 --no-push
  walksim list scenarios/
"""


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="walksim",
        description="Closed-loop walking simulation with the linear MPC of Dimitrov, Paolillo and Wieber (ICRA 2011).",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--version", action="version", version=f"walksim {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    run = sub.add_parser(
        "run",
        help="run one scenario with one formulation and print its outcome",
        epilog="examples:\n  walksim run scenarios/paper.toml --plant lipm --formulation l1\n"
        "  walksim run scenarios/push_lateral.toml --json result.json\n"
        "exit status: 0 when the outcome matches the scenario's expectation (or there is none), 1 when not, 2 on bad input",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    run.add_argument("scenario", help="scenario TOML file")
    run.add_argument("--plant", choices=("mujoco", "lipm"), help="override the scenario's plant")
    run.add_argument("--formulation", choices=FORMULATIONS, default="l1", help="footstep formulation (default: l1)")
    run.add_argument("--no-push", action="store_true", help="drop the scenario's pushes")
    run.add_argument("--json", metavar="OUT", help="write the result as JSON")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key (repeatable), e.g. gait.step_length=0.05")

    lst = sub.add_parser("list", help="list scenarios with their descriptions", epilog="example:\n  walksim list scenarios/", formatter_class=argparse.RawDescriptionHelpFormatter)
    lst.add_argument("directory", nargs="?", default="scenarios")
    return p


def _cmd_run(args) -> int:
    from .run import run_scenario
    from .scenario import load_scenario

    scenario = load_scenario(args.scenario, args.set)
    if args.plant:
        scenario = scenario.with_plant(args.plant)
    result = run_scenario(scenario, args.formulation, push=not args.no_push)
    if args.no_push:
        result.expected = None  # the expectation is for the scenario with its pushes
    print(result.summary())
    if args.json:
        try:
            result.write_json(args.json)
        except OSError as exc:
            raise ScenarioError(f"{args.json}: cannot write the result: {exc.strerror}") from None
    return 0 if result.matches_expectation else 1


def _cmd_list(args) -> int:
    from pathlib import Path

    from .scenario import load_scenario

    directory = Path(args.directory)
    if not directory.is_dir():
        raise ScenarioError(f"{directory}: no such directory")
    files = sorted(directory.glob("*.toml"))
    width = max((len(f.stem) for f in files), default=0)
    for f in files:
        sc = load_scenario(f)
        print(f"{f.stem:<{width}}  [{sc.plant:6s}] {sc.description}")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        return {"run": _cmd_run, "list": _cmd_list}[args.command](args)
    except WalksimError as exc:
        print(f"walksim: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
