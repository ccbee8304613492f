"""The ``terracover export`` command: ``terracover export robotarium SCENARIO -o main.py``.

:func:`add_commands` adds the ``export`` parser to the main command's subparsers; its handler
returns the exit code and raises :class:`~terracover.errors.ScenarioError`,
:class:`~terracover.errors.ArgumentError` (a bad option) or
:class:`~terracover.errors.OutputError` for bad input, which the main command maps to exit 2.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from typing import Any

from terracover.errors import ArgumentError

__all__ = ["add_commands", "cmd_export_robotarium"]


def cmd_export_robotarium(args: argparse.Namespace) -> int:
    """Write the Robotarium script of a scenario; print a summary and warnings on stderr."""
    from terracover.export.robotarium import write_robotarium
    from terracover.io.team import read_team_csv
    from terracover.scenario.load import load_scenario

    if args.steps is not None and args.steps < 1:
        raise ArgumentError(f"--steps must be at least 1, got {args.steps}")
    scenario = load_scenario(args.scenario)
    if args.team:
        scenario = scenario.with_team(read_team_csv(args.team))
    words = ["terracover", "export", "robotarium", args.scenario]
    if args.team:
        words += ["--team", args.team]
    if args.steps is not None:
        words += ["--steps", str(args.steps)]
    command = " ".join(shlex.quote(w) for w in words)
    result = write_robotarium(
        scenario, args.output, steps=args.steps, force=args.force, command=command
    )
    for warning in result.warnings:
        print(f"terracover: warning: {warning}", file=sys.stderr)
    if not getattr(args, "quiet", False):
        print(
            f"{result.scenario}: {result.robots} robots, {result.iterations} iterations "
            f"({result.seconds:.1f} s on the Robotarium); wrote {args.output}",
            file=sys.stderr,
        )
    if getattr(args, "check", False) or getattr(args, "python", None):
        from terracover.export.simcheck import check_script

        checked = check_script(scenario, args.output, python=args.python)
        for line in checked.lines():
            print(line)
        if not checked.accepted:
            tail = checked.output.strip().splitlines()[-5:]
            for line in tail:
                print(f"terracover: {line}", file=sys.stderr)
            return 1
    return 0


def add_commands(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``export`` (with the target ``robotarium``) to the ``terracover`` subparsers.

    Returns the ``export`` parser.

    Examples
    --------
    >>> parser = argparse.ArgumentParser(prog="terracover")
    >>> _ = add_commands(parser.add_subparsers(dest="command"))
    >>> args = parser.parse_args(["export", "robotarium", "paper-exp2", "-o", "main.py"])
    >>> args.target, args.output, args.steps, args.force, args.check
    ('robotarium', 'main.py', None, False, False)
    """
    export = subparsers.add_parser(
        "export", help="write the scenario as a script for another platform (the Robotarium)"
    )
    targets = export.add_subparsers(dest="target", required=True, metavar="TARGET")
    p = targets.add_parser(
        "robotarium",
        help="a self-contained Python file to submit to the Robotarium",
        description=(
            "Write one Python file that runs the scenario's coverage controller and terrain "
            "barriers on the Robotarium (numpy, scipy, shapely and rps only)."
        ),
    )
    p.add_argument("scenario", help="scenario file (YAML) or built-in name, e.g. paper-exp2")
    p.add_argument("-o", "--output", required=True, help="the script to write, e.g. main.py")
    p.add_argument("--team", help="CSV with header species,x,y replacing the team")
    p.add_argument("--steps", type=int, help="iterations of 0.033 s (default: the scenario's)")
    p.add_argument("--force", action="store_true", help="replace an existing file")
    p.add_argument("--quiet", action="store_true", help="no summary line")
    p.add_argument(
        "--check",
        action="store_true",
        help="then run the script headless in the installed simulator (rps) and print its "
        "verdict, the slowest iteration against the 33 ms budget and the closest approaches "
        "to a terrain edge and between robots; exit 1 if the simulator rejects it",
    )
    p.add_argument(
        "--python",
        metavar="INTERPRETER",
        help="run --check with this Python (one with rps installed); implies --check",
    )
    p.set_defaults(func=cmd_export_robotarium)
    return export
