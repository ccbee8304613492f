"""The command line's jobs as functions: run one scenario, reproduce the paper. Writes files."""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from terracover.io.output import staged_folder
from terracover.io.results import ResultsWriter, summary_data, write_results
from terracover.io.trajectory import DEFAULT_FORMAT
from terracover.metrics import RunSummary
from terracover.scenario.load import load_scenario
from terracover.simulate import Recorder, Result, simulate, simulate_to
from terracover.workers import Progress, no_progress, run_in_processes

if TYPE_CHECKING:
    from terracover.scenario.model import Scenario

__all__ = [
    "BARRIER_SCENARIOS",
    "KEEP",
    "PAPER_SCENARIOS",
    "Progress",
    "default_jobs",
    "reproduce",
    "stream_run",
    "write_figures",
    "write_run",
]

PAPER_SCENARIOS = ("paper-exp1", "paper-exp2")
#: Run by :func:`reproduce` after the paper's: worlds where the terrain barriers bind (in the
#: paper's experiments they never do), driven by the default ``capable`` cells only.
BARRIER_SCENARIOS = ("paper-exp2-water",)
#: Most robot-samples :func:`stream_run` keeps in memory, for the figures and the animation:
#: beyond it every ``s``-th sample (see :class:`terracover.simulate.History`); the data files
#: and the viewer's data are written from every sample as the run goes.
KEEP = 1_000_000


def write_run(
    result: Result,
    folder: Path,
    scenario: str,
    *,
    figures: bool = True,
    animation: bool = False,
    viewer: bool = True,
    html: bool = False,
    source: Scenario | None = None,
    trajectory: str = DEFAULT_FORMAT,
) -> RunSummary:
    """Data files, and optionally figures and a GIF, of one run into an existing folder.

    ``viewer`` writes the viewer page's data (``viewer.json``, what ``terracover view`` reads),
    ``html`` the page itself (``view.html``); ``source``, the scenario as run, is written as
    ``scenario.yaml``. ``trajectory`` is the trajectory's format (``parquet``, ``csv`` or
    ``none``; see :mod:`terracover.io.trajectory`).
    """
    summary = write_results(result, folder, scenario, trajectory=trajectory)
    if viewer or html or source is not None:
        from terracover.viewer import write_viewer_files

        write_viewer_files(result, folder, scenario, viewer=viewer, html=html, source=source)
    if figures:
        from terracover.viz import save_figures

        save_figures(result, folder)
    if animation:
        from terracover.viz import animate

        animate(result, folder / "animation.gif")
    return summary


def stream_run(
    scenario: Scenario,
    folder: Path,
    *,
    progress: Callable[[int, int], None] | None = None,
    viewer: bool = True,
    html: bool = False,
    trajectory: str = DEFAULT_FORMAT,
    keep: int = KEEP,
    recorders: Sequence[Recorder] = (),
) -> tuple[Result, RunSummary]:
    """Run ``scenario`` and write its data files into an existing (staged) folder as it goes.

    What ``terracover run`` does before its figures (:func:`write_figures`): the data files
    (:class:`~terracover.io.results.ResultsWriter`) and the viewer's data
    (:class:`~terracover.viewer.data.PageRecorder`) are made from every sample while the run
    goes, and only ``keep`` robot-samples are held in memory (every sample of a run that fits),
    for the figures and the animation; then ``viewer.json`` (and with ``html`` ``view.html``)
    and ``scenario.yaml``, the scenario as run. Returns what is kept of the run and its summary
    (from every sample). ``recorders`` are more recorders of the run (after the files' own).
    A run that fails or is interrupted leaves its files incomplete: ``folder`` must be a staged
    one (:func:`terracover.io.output.staged_folder`).
    """
    name = scenario.name
    writer = ResultsWriter(folder, name, trajectory=trajectory)
    sinks: list[Recorder] = [writer]
    page = None
    if viewer or html:
        from terracover.viewer.data import PageRecorder

        page = PageRecorder(name)
        sinks.append(page)
    result = simulate_to(scenario, [*sinks, *recorders], progress=progress, keep=keep)
    assert writer.summary is not None
    from terracover.viewer import write_viewer_files

    write_viewer_files(
        result,
        folder,
        name,
        viewer=viewer,
        html=html,
        source=scenario,
        data=None if page is None else page.data,
    )
    return result, writer.summary


def write_figures(
    result: Result,
    folder: Path,
    *,
    figures: bool = True,
    animation: bool = False,
    animation_format: str = "auto",
    progress: Progress = no_progress,
    label: str = "",
) -> list[Path]:
    """A run's figures (``initial.png``, ``final.png``, ``cost.png``) and animation, into an
    existing folder, each with its progress (``progress(f"{label}: figures", 3, "figure")``,
    then the animation's frames).

    ``animation_format`` is ``gif``, ``mp4`` (the ``video`` extra) or ``auto``: MP4 where the
    extra is installed, GIF otherwise (:func:`terracover.viz.animation_file`). Returns the files
    written.
    """
    paths: list[Path] = []
    prefix = f"{label}: " if label else ""
    if figures:
        from terracover.viz import save_figures

        count = 3 if result.events is None else 4
        update = progress(f"{prefix}figures", count, "figure")
        paths += save_figures(result, folder, progress=update)
    if animation:
        from terracover.viz import animate, animation_file, frame_indices

        frames = len(frame_indices(len(result.times)))
        update = progress(f"{prefix}animation", frames, "frame")
        paths.append(animate(result, folder / animation_file(animation_format), progress=update))
    return paths


def default_jobs() -> int:
    """Processes :func:`reproduce` runs at once by default: one per core it may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


@dataclass(frozen=True)
class _Run:
    """One run of :func:`reproduce`: what a worker process needs to make its folder."""

    name: str
    definition: str
    steps: int | None
    folder: str
    figures: bool
    animation: bool
    animation_format: str
    html: bool


def _reproduce_run(run: _Run, progress: Progress) -> dict[str, Any]:
    """Simulate one run of :func:`reproduce` and write its folder; its row of the report."""
    scenario = load_scenario(run.name)
    overrides = {} if run.steps is None else {"steps": run.steps}
    label = f"{run.name} {run.definition}"
    update = progress(label, run.steps if run.steps is not None else scenario.simulation.steps)
    start = time.perf_counter()
    result = simulate(scenario, progress=update, partition=run.definition, **overrides)
    wall = time.perf_counter() - start
    if update is not None:
        update(result.steps, result.steps)  # a converged run's bar ends where it stopped
    folder = Path(run.folder)
    source = scenario.with_settings({"partition": run.definition, **overrides})
    page = progress(f"{label}: data", 1, "run")  # the data files, viewer.json, the page
    write_run(
        result, folder, run.name, figures=False, animation=False, html=run.html, source=source
    )
    if page is not None:
        page(1, 1)
    write_figures(
        result,
        folder,
        figures=run.figures,
        animation=run.animation,
        animation_format=run.animation_format,
        progress=progress,
        label=label,
    )
    data = summary_data(result, run.name)
    data["wall_time_s"] = round(wall, 3)
    return data


def reproduce(
    out: Path,
    *,
    force: bool = False,
    steps: int | None = None,
    figures: bool = True,
    animation: bool = True,
    html: bool = True,
    progress: Progress = no_progress,
    jobs: int | None = None,
    animation_format: str = "auto",
) -> Path:
    """Both paper experiments under both cell definitions, side by side in ``report.md``.

    Then the :data:`BARRIER_SCENARIOS` (the paper's world with the density in the water), where
    the report says how often the terrain barriers were active and how small they got. Writes
    ``out/<experiment>/<definition>/`` with each run's data and figures, ``out/report.md`` and
    ``out/report.json``, and with ``html`` each run's ``view.html`` and ``out/index.html``
    linking them and the report. Everything appears at once, when all runs are done.

    The runs go on in ``jobs`` worker processes at once (default :func:`default_jobs`; 1: one
    after the other, in this process), each writing its own folder; the report is the same
    either way. An error or Ctrl-C ends every worker before the staged folder is removed.
    ``animation_format`` is as for :func:`write_figures`.
    """
    runs = [(name, d) for name in PAPER_SCENARIOS for d in ("capable", "paper")]
    runs += [(name, "capable") for name in BARRIER_SCENARIOS]
    with staged_folder(out, force=force) as stage:
        tasks = []
        for name, definition in runs:
            folder = stage / name / definition
            folder.mkdir(parents=True)
            tasks.append(
                _Run(
                    name, definition, steps, str(folder), figures, animation, animation_format, html
                )
            )
        workers = default_jobs() if jobs is None else jobs
        if workers > 1:
            rows = run_in_processes(_reproduce_run, tasks, workers=workers, progress=progress)
        else:
            rows = [_reproduce_run(task, progress) for task in tasks]
        (stage / "report.json").write_text(json.dumps(rows, indent=2) + "\n")
        (stage / "report.md").write_text(report_markdown(rows, figures))
        if html:
            from terracover.viewer import write_index

            write_index(stage, rows)
    return out


def _rabbit_min_h(r: dict[str, Any]) -> float | None:
    rabbits = [x for x in r["robots"] if x["species"] == "rabbit"]
    return min((x["min_barrier"] for x in rabbits if x["min_barrier"] is not None), default=None)


def _count(r: dict[str, Any], key: str) -> str:
    """A filter count; ``n/a`` in a summary written before the count existed."""
    value = r["filter"].get(key)
    return "n/a" if value is None else str(value)


def report_markdown(rows: list[dict[str, Any]], figures: bool) -> str:
    """The side-by-side report of :func:`reproduce`."""
    paper = [r for r in rows if r["scenario"] in PAPER_SCENARIOS]
    extra = [r for r in rows if r["scenario"] not in PAPER_SCENARIOS]
    lines = [
        "# terracover: the paper's two experiments",
        "",
        "Each experiment is run with the robots driven by each cell definition (`capable`, the",
        "default, and `paper`, the paper's literal V_i); both costs are recorded at the first and",
        "the last sample, the other definition's every `simulation.other_every` samples between.",
        "Uncovered mass is the density mass of the robots' accessible domains that no cell holds.",
        "",
        "| experiment | driven by | steps | converged | final H (capable) | final H (paper) "
        "| uncovered mass (paper cells) | every rabbit stayed on ground | min barrier (rabbits) "
        "| speed-limited | barrier-active | fallbacks |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in paper:
        rabbits = [x for x in r["robots"] if x["species"] == "rabbit"]
        min_h = _rabbit_min_h(r)
        cost = r["final_cost"]
        cells = [
            r["scenario"],
            r["partition"],
            str(r["steps"]),
            "yes" if r["converged"] else "no",
            f"{cost.get('capable', float('nan')):.6f}",
            f"{cost.get('paper', float('nan')):.6f}",
            f"{r['final_unassigned_mass'].get('paper', float('nan')):.4f}",
            "yes" if all(x["stayed"] for x in rabbits) else "NO",
            "n/a" if min_h is None else f"{min_h:.4f}",
            _count(r, "speed_limited"),
            _count(r, "barrier_active"),
            str(r["filter"]["fallbacks"]),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    if extra:
        lines += [
            "",
            "## Where the terrain barrier binds",
            "",
            "In the paper's experiments the capable cells' centroids lie on the rabbits' own",
            "ground, so the barrier rows are never active: every filter intervention above is",
            "speed limiting. Below, the density's mass lies in the water beside a ground region's",
            "non-convex edge, so the rabbits' centroids are in the water and the barriers hold",
            "them on the ground.",
            "",
            "| scenario | driven by | steps | converged | every rabbit stayed on ground "
            "| min barrier (rabbits) | barrier-active | speed-limited | fallbacks |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for r in extra:
            rabbits = [x for x in r["robots"] if x["species"] == "rabbit"]
            min_h = _rabbit_min_h(r)
            cells = [
                r["scenario"],
                r["partition"],
                str(r["steps"]),
                "yes" if r["converged"] else "no",
                "yes" if all(x["stayed"] for x in rabbits) else "NO",
                "n/a" if min_h is None else f"{min_h:.4f}",
                _count(r, "barrier_active"),
                _count(r, "speed_limited"),
                str(r["filter"]["fallbacks"]),
            ]
            lines.append("| " + " | ".join(cells) + " |")
    if figures:
        lines += ["", "## Figures", ""]
        for r in rows:
            base = f"{r['scenario']}/{r['partition']}"
            min_h = _rabbit_min_h(r)
            lines += [
                f"### {r['scenario']}, driven by `{r['partition']}`",
                "",
                f"Filter: {_count(r, 'speed_limited')} speed-limited and "
                f"{_count(r, 'barrier_active')} barrier-active robot-steps, "
                f"{r['filter']['fallbacks']} fallbacks; smallest rabbit barrier "
                + ("n/a" if min_h is None else f"{min_h:.4f}")
                + ".",
                "",
                "| initial | final | cost |",
                "|---|---|---|",
                f"| ![]({base}/initial.png) | ![]({base}/final.png) | ![]({base}/cost.png) |",
                "",
            ]
    lines += [
        "",
        "Columns: H is the mobility-constrained locational cost (paper eq. 1) at the last sample",
        "under each cell definition; the barrier is each rabbit's smallest terrain or wall barrier",
        "value over the run (it must stay >= 0). Speed-limited and barrier-active count the",
        "robot-steps at which the filter changed the input with its speed limit, or a barrier",
        "row, active at the solution of its QP (a robot-step can be both).",
        "",
    ]
    return "\n".join(lines)
