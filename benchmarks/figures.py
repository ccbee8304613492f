"""What ``terracover reproduce`` spends per run, phase by phase: ``python -m benchmarks.figures``.

Each of reproduce's five runs (``paper-exp1`` and ``paper-exp2`` under both cell definitions,
``paper-exp2-water``) is simulated once, and its data files (``write_results``) and page
(``write_viewer_files``: ``viewer.json``, which recomputes cells for the page, and
``view.html``) are written once, each timed once. Then, in this one process, its three figures
(:func:`terracover.viz.save_figures`: ``initial.png``, ``final.png``, ``cost.png``) and its
animation (:func:`terracover.viz.animate`, ``animation.gif``, and ``animation.mp4`` when the
``video`` extra is installed) are drawn ``--repeats`` times each, after one untimed warm-up
drawing (matplotlib's font cache and first imports). The table gives per run the wall time
and, in parentheses, the CPU time of the process and its children (ffmpeg), medians for the
drawings; the last row sums them. The load average is printed at the start and end: the
machine is shared, and CPU time is what other jobs disturb least.

Run from the repository root: ``PYTHONPATH=src python -m benchmarks.figures``.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from terracover.io.results import write_results
from terracover.jobs import BARRIER_SCENARIOS, PAPER_SCENARIOS
from terracover.scenario.load import load_scenario
from terracover.simulate import Result, simulate
from terracover.viewer import write_viewer_files
from terracover.viz import animate, save_figures

RUNS = tuple((name, d) for name in PAPER_SCENARIOS for d in ("capable", "paper")) + tuple(
    (name, "capable") for name in BARRIER_SCENARIOS
)
PHASES = ("simulate", "data", "page")
KINDS = ("figures", "gif", "mp4")


def _cpu() -> float:
    """CPU seconds of this process and of its finished children (ffmpeg, for MP4)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def _timed(job: Callable[[], Any], repeats: int) -> tuple[float, float]:
    """Median wall and CPU seconds of ``repeats`` calls of ``job``."""
    walls, cpus = [], []
    for _ in range(repeats):
        w, c = time.perf_counter(), _cpu()
        job()
        walls.append(time.perf_counter() - w)
        cpus.append(_cpu() - c)
    return statistics.median(walls), statistics.median(cpus)


def _once(job: Callable[..., Any], *args: Any, **kwargs: Any) -> tuple[Any, tuple[float, float]]:
    """``job(*args, **kwargs)`` and its wall and CPU seconds."""
    w, c = time.perf_counter(), _cpu()
    value = job(*args, **kwargs)
    return value, (time.perf_counter() - w, _cpu() - c)


def _jobs(result: Result, folder: Path, kinds: tuple[str, ...]) -> dict[str, Callable[[], Any]]:
    jobs: dict[str, Callable[[], Any]] = {
        "figures": lambda: save_figures(result, folder),
        "gif": lambda: animate(result, folder / "animation.gif"),
        "mp4": lambda: animate(result, folder / "animation.mp4"),
    }
    return {k: jobs[k] for k in kinds}


def main(argv: list[str] | None = None) -> list[dict[str, Any]]:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.figures", description=__doc__)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--steps", type=int, help="most steps per run (default: the scenarios')")
    ap.add_argument(
        "--runs", nargs="+", metavar="SCENARIO:DEFINITION", help="default: reproduce's five"
    )
    ap.add_argument("--no-mp4", action="store_true", help="skip the MP4 even if it can be made")
    args = ap.parse_args(argv)
    runs = [tuple(r.split(":")) for r in args.runs] if args.runs else list(RUNS)
    video = importlib.util.find_spec("imageio_ffmpeg") is not None and not args.no_mp4
    kinds = KINDS if video else KINDS[:2]
    load = os.getloadavg()[0]
    print(f"terracover reproduce's runs, phase by phase; load average at start {load:.2f}")
    print(f"drawings: median of {args.repeats} after 1 untimed; wall s (CPU s)")
    columns = (*PHASES, *kinds)
    print(f"| run | robots | samples | {' | '.join(columns)} |")
    print("|---|---|---|" + "---|" * len(columns))
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, definition in runs:
            scenario = load_scenario(name)
            steps = {} if args.steps is None else {"steps": args.steps}
            folder = Path(tmp) / name / definition
            folder.mkdir(parents=True)
            row: dict[str, Any] = {"run": f"{name} {definition}"}
            result, row["simulate"] = _once(simulate, scenario, partition=definition, **steps)
            row.update(robots=result.n, samples=len(result.times))
            _, row["data"] = _once(write_results, result, folder, name)
            _, row["page"] = _once(
                write_viewer_files, result, folder, name, html=True, source=scenario
            )
            for kind, job in _jobs(result, folder, kinds).items():
                job()  # warm-up
                row[kind] = _timed(job, args.repeats)
            rows.append(row)
            cells = " | ".join(f"{row[k][0]:.2f} ({row[k][1]:.2f})" for k in columns)
            print(f"| {row['run']} | {row['robots']} | {row['samples']} | {cells} |", flush=True)
    total = " | ".join(
        f"{sum(r[k][0] for r in rows):.2f} ({sum(r[k][1] for r in rows):.2f})" for k in columns
    )
    print(f"| total | | | {total} |")
    print(f"load average at end {os.getloadavg()[0]:.2f}")
    return rows


if __name__ == "__main__":
    main()
