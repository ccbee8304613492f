"""The ``study`` and ``study-report`` commands, added to terracover's command line.

``terracover study STUDY --out DIR [--scheduler ADDRESS] [--workers N]`` exits 0 when every run
is stored (runs that raised are stored with their error), 4 when some runs were lost with their
workers (rerun the same command to finish them), 130 when interrupted (the stored runs stay;
rerun to resume), and 2 for a bad study file or folder (from terracover's error handling).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

__all__ = ["EXIT_INCOMPLETE", "add_commands", "cmd_study", "cmd_study_report"]

EXIT_INCOMPLETE = 4
EXIT_INTERRUPTED = 130


def _workers(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, found {text!r}") from None
    if n < 0:
        raise argparse.ArgumentTypeError("must be >= 0 (0 runs sequentially, without Dask)")
    return n


def cmd_study(args: argparse.Namespace) -> int:
    """Run a study into ``--out``; see the module docstring for the exit codes."""
    from terracover.study.engine import require_study_extra, run_study
    from terracover.study.spec import load_study

    require_study_extra(dask=not (args.scheduler is None and args.workers == 0))
    study = load_study(args.study)
    quiet = args.quiet
    try:
        outcome = run_study(
            study,
            args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            retry_failed=args.retry_failed,
            progress=not quiet and sys.stderr.isatty(),
        )
    except KeyboardInterrupt:
        print(
            f"terracover: interrupted; the runs finished so far are stored in {args.out}; "
            "rerun the same command to resume",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    if not quiet:
        print(
            f"{study.name}: {outcome.total} runs, {outcome.skipped} already stored, "
            f"{outcome.ran} run now ({outcome.failed} failed); table {outcome.table}",
            file=sys.stderr,
        )
    if outcome.lost:
        print(
            f"terracover: {len(outcome.lost)} runs were lost with their workers; rerun the same "
            "command to finish them",
            file=sys.stderr,
        )
        return EXIT_INCOMPLETE
    return 0


def cmd_study_report(args: argparse.Namespace) -> int:
    """Draw a study folder's figures and ``report.md``."""
    from terracover.study.report import write_report

    path = write_report(args.dir, args.out)
    if not args.quiet:
        print(f"report: {path}", file=sys.stderr)
    return 0


def add_commands(subparsers: Any) -> None:
    """Add ``study`` and ``study-report`` to the sub-command parsers of ``terracover``."""
    from terracover.study.parameters import PARAMETERS
    from terracover.study.spec import METRICS

    p = subparsers.add_parser(
        "study",
        help="run a study (many runs of varied scenarios) on Dask",
        description="Run every run of a study file not yet stored in --out. Without "
        "--scheduler, an embedded local Dask cluster uses this machine's cores.",
        epilog=f"parameters (fixed, grid, sample): {', '.join(PARAMETERS)}. metrics: "
        f"{', '.join(METRICS)}. See docs/studies.md.",
    )
    p.add_argument("study", help="study file (YAML)")
    p.add_argument("--out", required=True, help="study folder (new, or one to resume)")
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="Dask scheduler address (tcp://host:8786) or scheduler file (.json) to connect to",
    )
    p.add_argument(
        "--workers",
        type=_workers,
        metavar="N",
        help="local cluster size (default: one per core); 0 runs sequentially without Dask",
    )
    p.add_argument("--retry-failed", action="store_true", help="rerun runs stored with an error")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary line")
    p.set_defaults(func=cmd_study)

    p = subparsers.add_parser(
        "study-report", help="draw a study's metrics against its parameters; write report.md"
    )
    p.add_argument("dir", help="study folder (written by `terracover study`)")
    p.add_argument("--out", help="folder for report.md and figures/ (default: the study folder)")
    p.add_argument("--quiet", action="store_true", help="no summary line")
    p.set_defaults(func=cmd_study_report)
