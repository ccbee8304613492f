"""The ``terracover`` command: parse arguments, call the API, map errors to exit codes.

Exit codes: 0 success; 2 bad input (scenario, team, terrain, output folder, ...), with one line
on stderr; 3 a numerical failure (an infeasible safety filter with ``on_infeasible: raise``, a
failed geometry); 4 a study with runs lost with their workers (rerun to finish them); 130
interrupted (Ctrl-C; nothing is left half-written); 1 an internal error.
``--debug`` shows the traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import textwrap
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from terracover import __version__, interrupt
from terracover.errors import PartitionError, SafetyFilterError, TerracoverError

__all__ = ["main"]

EXIT_USAGE = 2
EXIT_NUMERIC = 3
EXIT_INTERRUPTED = 130


def _scenario(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    from terracover.io.team import read_team_csv
    from terracover.scenario.load import load_scenario

    scenario = load_scenario(args.scenario)
    if getattr(args, "team", None):
        scenario = scenario.with_team(read_team_csv(args.team))
    return scenario


class _Bars:
    """Progress bars on stderr (none when quiet or stderr is not a terminal): one per piece of
    work, a run's simulation (steps), its data files and page, its figures, its animation's
    frames.

    A simulation's bar appears with its first step; until then a line says the run is being set
    up (building the world and barriers can take seconds). Other bars appear at once. A bar is
    closed when its work is done: a run that converges early has its bar completed at the step
    it stopped ("converged"). Several bars may be open at once (``reproduce``'s runs in worker
    processes), each on its own line, the finished ones above; :meth:`finish` closes them all
    before anything else is printed, so no summary line lands inside a bar.
    """

    def __init__(self, quiet: bool) -> None:
        self.enabled = not quiet and sys.stderr.isatty()
        self._open: list[Any] = []

    def __call__(
        self, label: str, total: int, unit: str = "step"
    ) -> Callable[[int, int], None] | None:
        if not self.enabled:
            return None
        from tqdm import tqdm

        if unit == "step":
            tqdm.write(f"{label}: setting up (world, partition, safety filter)...", file=sys.stderr)
        bar: list[Any] = []

        def start() -> Any:
            made = tqdm(total=total, desc=label, unit=unit, file=sys.stderr, dynamic_ncols=True)
            made.converged = unit == "step"  # what an early end means: a run that converged
            bar.append(made)
            self._open.append(made)
            return made

        if unit != "step":
            start()

        def update(done: int, new_total: int) -> None:
            b = bar[0] if bar else start()
            if b.disable:  # closed already
                return
            if new_total < b.total:  # the work ended early
                self._shorten(b, new_total)
            b.update(done - b.n)
            if b.n >= b.total:
                self._close(b)

        return update

    @staticmethod
    def _shorten(bar: Any, total: int) -> None:
        bar.total = total
        if bar.converged:
            bar.set_postfix_str("converged", refresh=False)

    def _close(self, bar: Any) -> None:
        bar.close()
        if bar in self._open:
            self._open.remove(bar)

    def finish(self) -> None:
        """Complete and close the open bars (an early stop is a converged run)."""
        for bar in list(self._open):
            if bar.n < bar.total:
                self._shorten(bar, bar.n)
            self._close(bar)


def cmd_cells(args: argparse.Namespace) -> int:
    from terracover.partition import make_partitioner

    scenario = _scenario(args)
    access = scenario.locate_team()
    world = scenario.world
    part = make_partitioner(world, args.backend, args.partition)(scenario.positions, access)
    out = {
        "partition": part.definition,
        "backend": part.backend,
        "cost": part.total_cost,
        "unassigned_mass": part.unassigned_mass,
        "robots": [
            {
                "robot": i,
                "species": scenario.team[i].species,
                "region": world.domains[int(access[i])].name,
                "mass": float(part.mass[i]),
                "centroid": [float(part.centroid[i, 0]), float(part.centroid[i, 1])],
                "cost": float(part.cost[i]),
            }
            for i in range(part.n)
        ],
    }
    print(json.dumps(out, indent=2))
    return 0


def _check_animation_format(args: argparse.Namespace) -> None:
    """Refuse MP4 without the video extra before spending minutes on the runs."""
    if args.animation_format == "mp4":
        from terracover.viz import require_video

        require_video("--animation-format mp4")


def cmd_run(args: argparse.Namespace) -> int:
    from terracover.io.output import check_target, staged_folder
    from terracover.jobs import stream_run, write_figures
    from terracover.partition.warmup import compile_kernels, kernel_stages
    from terracover.simulate import Recorder

    out = Path(args.out)
    check_target(out, args.force)  # refuse before spending minutes on the run
    if args.animation:
        _check_animation_format(args)
    scenario = _scenario(args)
    overrides = {"steps": args.steps, "partition": args.partition, "backend": args.backend}
    scenario = scenario.with_settings({k: v for k, v in overrides.items() if v is not None})
    bars = _Bars(args.quiet)
    # The first run on a machine compiles the partition's kernels: a phase of its own.
    limited = scenario.communication_radii is not None
    stages = kernel_stages(scenario.simulation.backend, len(scenario.team), limited=limited)
    if stages:
        compile_kernels(stages, bars("compiled kernels (once per machine)", len(stages), "stage"))

    class _Done(Recorder):  # the bar is complete once the last sample is recorded
        def end(self, run: object) -> None:
            bars.finish()

    # The files are written into the staged folder while the run goes: an error or Ctrl-C at
    # any moment drops the stage, and the folder appears only once everything is written.
    with staged_folder(out, force=args.force) as stage:
        try:
            result, summary = stream_run(
                scenario,
                stage,
                progress=bars(scenario.name, scenario.simulation.steps),
                recorders=[_Done()],
                viewer=not args.no_viewer,
                html=args.html,
                trajectory=args.trajectory,
            )
            write_figures(
                result,
                stage,
                figures=not args.no_figures,
                animation=args.animation,
                animation_format=args.animation_format,
                progress=bars,
                label=scenario.name,
            )
        finally:
            bars.finish()
    if not args.quiet:
        print(
            f"{scenario.name}: {summary.steps} steps, "
            f"{'converged' if summary.converged else 'not converged'}, final cost "
            f"{result.final_cost:.6g}; results in {out}",
            file=sys.stderr,
        )
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from terracover.io.output import check_target
    from terracover.jobs import reproduce

    out = Path(args.out)
    check_target(out, args.force)
    if not args.no_animation:
        _check_animation_format(args)
    bars = _Bars(args.quiet)
    try:
        reproduce(
            out,
            force=args.force,
            steps=args.steps,
            figures=not args.no_figures,
            animation=not args.no_animation,
            html=not args.no_html,
            progress=bars,
            jobs=args.jobs,
            animation_format=args.animation_format,
        )
    finally:
        bars.finish()
    if not args.quiet:
        print(f"report: {out / 'report.md'}", file=sys.stderr)
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from terracover.viewer import view_run

    page = view_run(args.run_dir, args.output)
    if not args.quiet:
        print(f"page: {page}", file=sys.stderr)
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    from terracover.scenario.summary import describe

    scenario = _scenario(args)
    print(describe(scenario))
    return 0


def cmd_schema(args: argparse.Namespace) -> int:
    from terracover.scenario.jsonschema import scenario_json_schema

    print(json.dumps(scenario_json_schema(), indent=2))
    return 0


def _builtin_names() -> list[str]:
    """The built-in scenarios, listed without importing the scenario package (for --help)."""
    folder = Path(__file__).resolve().parent / "scenario" / "builtin"
    return sorted(p.stem for p in folder.glob("*.yaml"))


EXAMPLES = """\
examples:
  terracover check paper-exp2                 validate a scenario, summarise its world
  terracover run paper-exp2 --out runs/exp2   simulate; data and figures into runs/exp2
  terracover run paper-exp2 --out runs/csv --trajectory csv    the trajectory as CSV
  terracover run my.yaml --team team.csv --out runs/mine --animation
  terracover cells paper-exp2 --partition paper
  terracover reproduce --out results          the paper's two experiments, report.md
  terracover study examples/studies/exp2-ratio.yaml --out studies/ratio

{names}

team CSV (--team): header species,x,y; optional columns gain (1/s, the robot's own controller
gain; empty: the scenario's controller.gain) and heading (rad from +x, -10 to 10, for unicycles;
empty: 0); any column order, one robot a row. See docs/scenarios.md.

exit codes: 0 done; 2 bad input (one line on stderr); 3 numerical failure; 4 study runs lost;
130 interrupted (nothing half-written); 1 internal error (rerun with --debug).
"""

#: ``run --trajectory``: as terracover.io.results.TRAJECTORY_FORMATS (not imported for --help).
TRAJECTORY_CHOICES = ("parquet", "csv", "none")

TEAM_HELP = (
    "team CSV replacing the scenario's team: header species,x,y, optional gain (1/s) and "
    "heading (rad, unicycles) columns"
)


def _count(text: str) -> int:
    """An argument that must be a whole number >= 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {text!r}")
    return value


class _Formatter(argparse.RawDescriptionHelpFormatter):
    """Epilogs as written; help texts wrapped between words, never inside ``paper-exp2``."""

    def _split_lines(self, text: str, width: int) -> list[str]:
        return textwrap.wrap(" ".join(text.split()), width, break_on_hyphens=False)


class _Parser(argparse.ArgumentParser):
    """The parser of terracover and of each sub-command: :class:`_Formatter` by default."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _Formatter)
        super().__init__(*args, **kwargs)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="terracover",
        description="Heterogeneous multi-robot coverage control on multi-terrain domains.",
        epilog=EXAMPLES.format(
            names=textwrap.fill(
                "built-in scenarios (a name instead of a file): " + ", ".join(_builtin_names()),
                width=96,
                subsequent_indent="  ",
                break_on_hyphens=False,
            )
        ),
    )
    parser.add_argument("--version", action="version", version=f"terracover {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    sub = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", parser_class=_Parser
    )
    builtins = ", ".join(_builtin_names())

    def scenario_args(p: argparse.ArgumentParser, team: bool = True) -> None:
        p.add_argument("scenario", help=f"scenario file (YAML) or built-in name: {builtins}")
        if team:
            p.add_argument("--team", metavar="CSV", help=TEAM_HELP)

    def animation_format_arg(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--animation-format",
            choices=("auto", "gif", "mp4"),
            default="auto",
            help="animation.gif, or animation.mp4 (H.264; needs the video extra: pip install "
            "'terracover[video]'); auto (the default): mp4 where the video extra is installed, "
            "else gif",
        )

    def partition_args(p: argparse.ArgumentParser, default: str | None) -> None:
        scenario_default = "the scenario's simulation.{}"
        p.add_argument(
            "--partition",
            choices=("capable", "paper"),
            default=default,
            help="cell definition (default: "
            + (default or scenario_default.format("partition"))
            + ")",
        )
        p.add_argument(
            "--backend",
            choices=("exact", "grid"),
            default=default and "exact",
            help="geometry backend (default: "
            + ("exact" if default else scenario_default.format("backend"))
            + ")",
        )

    p = sub.add_parser(
        "cells",
        help="print the partition of a scenario's team as JSON",
        epilog="example: terracover cells paper-exp2 --partition paper --backend grid",
    )
    scenario_args(p)
    partition_args(p, "capable")
    p.set_defaults(func=cmd_cells)

    p = sub.add_parser(
        "run",
        help="simulate a scenario and write data and figures",
        epilog="examples: terracover run paper-exp2 --out runs/exp2; "
        "terracover run my.yaml --team team.csv --steps 500 --out runs/mine --force\n\n"
        + textwrap.fill(
            "The files are written into a staged folder as the run goes and appear at --out "
            "when all are complete: trajectory, cost.csv, summary.json, viewer.json, "
            "scenario.yaml, figures. The other cell definition's cost is recorded every "
            "simulation.other_every samples (10) and always at the first and last. See "
            "docs/outputs.md.",
            width=96,
            break_on_hyphens=False,
        ),
    )
    scenario_args(p)
    partition_args(p, None)
    p.add_argument("--out", required=True, help="output folder (must be new or empty)")
    p.add_argument(
        "--steps", type=int, help="most steps (default: the scenario's simulation.steps)"
    )
    p.add_argument(
        "--trajectory",
        choices=TRAJECTORY_CHOICES,
        default="parquet",
        help="format of the trajectory, written in chunks as the run goes: parquet "
        "(trajectory.parquet, the default), csv (trajectory.csv, the same columns as text) or "
        "none (no trajectory file)",
    )
    p.add_argument("--no-figures", action="store_true", help="write data files only")
    p.add_argument(
        "--animation",
        action="store_true",
        help="also write the run's animation (animation.gif or .mp4, see --animation-format)",
    )
    animation_format_arg(p)
    p.add_argument("--html", action="store_true", help="also write view.html, the run's page")
    p.add_argument(
        "--no-viewer", action="store_true", help="no viewer.json (the data of the run's page)"
    )
    p.add_argument("--force", action="store_true", help="replace a non-empty output folder")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary line")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("reproduce", help="reproduce the paper's two experiments")
    p.add_argument("--out", required=True, help="output folder (must be new or empty)")
    p.add_argument("--steps", type=int, help="most steps per run (default: the scenarios')")
    p.add_argument("--no-figures", action="store_true", help="write data files only")
    p.add_argument("--no-animation", action="store_true", help="skip the animations")
    animation_format_arg(p)
    p.add_argument(
        "--jobs",
        type=_count,
        metavar="N",
        help="runs at once, each in its own process (default: one per core; 1: one after "
        "the other, in this process)",
    )
    p.add_argument("--no-html", action="store_true", help="skip the runs' pages and index.html")
    p.add_argument("--force", action="store_true", help="replace a non-empty output folder")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("view", help="write a run folder's page: one offline HTML file")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a folder written by run or reproduce")
    p.add_argument("-o", "--output", metavar="FILE", help="the page (default RUN_DIR/view.html)")
    p.add_argument("--quiet", action="store_true", help="no summary line")
    p.set_defaults(func=cmd_view)

    p = sub.add_parser(
        "check",
        help="validate a scenario and summarise its world",
        description="Validate a scenario as `run` would (world, team, start positions) and "
        "summarise its world.",
        epilog="example: terracover check paper-exp2 --team team.csv",
    )
    scenario_args(p)
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("schema", help="print the scenario JSON Schema")
    p.set_defaults(func=cmd_schema)

    from terracover.export.cli import add_commands as add_export_commands
    from terracover.ros.cli import add_commands as add_ros_commands
    from terracover.study.cli import add_commands as add_study_commands

    add_export_commands(sub)
    add_study_commands(sub)
    add_ros_commands(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``terracover`` command; returns the exit code.

    Ctrl-C handling is installed first (see :mod:`terracover.interrupt`). Called with ``argv``
    (from Python), the previous SIGINT handler is given back on return. As the command
    (``argv`` None), once results are in place SIGINT is ignored until the process exits, so
    that exit 0 always means the results are in place and 130 that the old ones are untouched.
    """
    interrupt.install()  # first: nothing slow has been imported yet
    try:
        code = _main(argv)
    finally:
        if argv is not None or not interrupt.committed():
            interrupt.uninstall()
    if argv is None and code == EXIT_INTERRUPTED:
        # Nothing is left to write (the staged folder is gone). An interrupt that landed inside an
        # import can leave a C extension that aborts the interpreter's finalisation (seen as
        # "Fatal Python error: PyThreadState_Get" and exit -6), so the command ends here.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(EXIT_INTERRUPTED)
    return code


def _main(argv: Sequence[str] | None) -> int:
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
    except KeyboardInterrupt:
        print("terracover: interrupted; no output was written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception:
        if not _interrupted():
            raise
        print("terracover: interrupted; no output was written", file=sys.stderr)
        return EXIT_INTERRUPTED
    if getattr(args, "steps", None) is not None and args.steps < 0:
        parser.error("--steps must be >= 0")
    code = _run(args)
    if code == 0 and interrupt.interrupted() and not interrupt.committed():
        # a library swallowed the KeyboardInterrupt; the job went on, but it was interrupted
        print("terracover: interrupted; no output was written", file=sys.stderr)
        return EXIT_INTERRUPTED
    return code


def _run(args: argparse.Namespace) -> int:
    try:
        return int(args.func(args))
    except BrokenPipeError:  # the reader (e.g. `| head`) left; not an error of ours
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silences the flush at exit
        return 0
    except KeyboardInterrupt:
        print("terracover: interrupted; no output was written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:
        if args.debug:
            traceback.print_exc()
        if _interrupted():
            print("terracover: interrupted; no output was written", file=sys.stderr)
            return EXIT_INTERRUPTED
        return _report(exc)


def _report(exc: Exception) -> int:
    """Say what went wrong in one line; return the exit code for it."""
    if isinstance(exc, (SafetyFilterError, PartitionError)):
        print(f"terracover: error: {exc}", file=sys.stderr)
        return EXIT_NUMERIC
    if isinstance(exc, TerracoverError):
        print(f"terracover: error: {_one_line(str(exc))}", file=sys.stderr)
        return EXIT_USAGE
    # an internal error: say so, and how to learn more
    print(
        f"terracover: internal error: {type(exc).__name__}: {_one_line(str(exc))} "
        "(rerun with --debug and report it)",
        file=sys.stderr,
    )
    return 1


def _interrupted() -> bool:
    """Whether an error that is not a KeyboardInterrupt came from one (the run is interrupted).

    A SIGINT that lands while a C extension initialises comes out of the import as another
    error: pybind11 modules (matplotlib's ``_path``, ``ft2font``, ...) raise ``ImportError:
    initialization failed`` from the KeyboardInterrupt. Once SIGINT has arrived and nothing is
    committed, the run was interrupted whatever the error says, and the writer has already
    removed its staged folder while the error unwound.
    """
    return interrupt.interrupted() and not interrupt.committed()


def _one_line(text: str) -> str:
    return " ".join(text.split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
