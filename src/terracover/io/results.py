"""A run's results as files: the trajectory, ``cost.csv`` and ``summary.json``.

:class:`ResultsWriter` writes all three while the run goes (a
:class:`~terracover.simulate.Recorder`: the trajectory in chunks, ``cost.csv`` a line per
sample, the summary at the end); :func:`write_results` writes them from a finished
:class:`~terracover.simulate.Result`, through the same writer, so both give the same files.
"""

from __future__ import annotations

import contextlib
import json
import math
from pathlib import Path
from typing import IO, Any

from terracover import __version__
from terracover.errors import ArgumentError, OutputError
from terracover.io.events import write_events_csv
from terracover.io.trajectory import (
    BASE_COLUMNS,
    CHUNK_ROWS,
    DEFAULT_FORMAT,
    FORMATS,
    TrajectoryWriter,
    trajectory_file,
)
from terracover.metrics import RunSummary, SummaryRecorder, summarize
from terracover.mission.metrics import MissionRecorder
from terracover.simulate import Recorder, Result, RunEnd, RunInfo, Sample, replay

__all__ = [
    "TRAJECTORY_COLUMNS",
    "TRAJECTORY_FORMATS",
    "CostWriter",
    "ResultsWriter",
    "summary_data",
    "write_results",
]

#: The first columns of the trajectory file (see :mod:`terracover.io.trajectory`).
TRAJECTORY_COLUMNS = BASE_COLUMNS
#: What ``terracover run --trajectory`` takes: a file format, or ``none`` for no trajectory.
TRAJECTORY_FORMATS = (*FORMATS, "none")


def _number(x: float) -> str:
    # The shortest exact form (as the trajectory's CSV); NaN and infinities as an empty field.
    return repr(float(x)) if math.isfinite(x) else ""


def _write_error(path: Path, exc: OSError) -> OutputError:
    name = exc.filename if exc.filename is not None else path
    return OutputError(f"{name}: cannot write: {exc.strerror or exc}")


class CostWriter(Recorder):
    """``cost.csv``, a line per sample as the run goes.

    Columns ``step,t,cost`` (the driving definition), then each definition's cost
    (``cost_capable``, ...) and unowned mass (``unassigned_capable``, ...). The other
    definition's fields are empty at the samples where it was not recorded
    (``simulation.other_every``); its first and last samples always have them.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._file: IO[str] | None = None

    def begin(self, run: RunInfo) -> None:
        self._driving = run.config.definition
        self._defs = list(run.definitions)
        header = ["step", "t", "cost", *(f"cost_{d}" for d in self._defs)]
        header += [f"unassigned_{d}" for d in self._defs]
        try:
            self._file = open(self.path, "w", encoding="utf-8")  # noqa: SIM115 - see close()
            self._file.write(",".join(header) + "\n")
        except OSError as exc:
            raise _write_error(self.path, exc) from None

    def record(self, sample: Sample) -> None:
        cost, mass = sample.cost, sample.unassigned
        fields = [str(sample.index), _number(sample.time), _number(cost[self._driving])]
        fields += [_number(cost[d]) if d in cost else "" for d in self._defs]
        fields += [_number(mass[d]) if d in mass else "" for d in self._defs]
        assert self._file is not None
        try:
            self._file.write(",".join(fields) + "\n")
        except OSError as exc:
            raise _write_error(self.path, exc) from None

    def end(self, run: RunEnd) -> None:
        file, self._file = self._file, None
        if file is not None:
            try:
                file.close()
            except OSError as exc:
                raise _write_error(self.path, exc) from None

    def close(self) -> None:
        file, self._file = self._file, None
        if file is not None:
            with contextlib.suppress(OSError):  # the run's own error is the one to report
                file.close()


def _summary_header(info: RunInfo, scenario: str) -> dict[str, Any]:
    frame = info.world.frame
    return {
        "scenario": scenario,
        "terracover_version": __version__,
        "partition": info.config.definition,
        "backend": info.config.backend,
        "dt": info.config.dt,
        "max_steps": info.config.steps,
    } | ({"frame": frame.metadata()} if frame is not None else {})


def _summary_data(
    info: RunInfo, scenario: str, summary: RunSummary, mission: dict[str, Any] | None = None
) -> dict[str, Any]:
    domains = [info.world.domains[int(d)].name for d in info.access]
    data = _summary_header(info, scenario)
    data |= summary.to_json(info.species, domains, info.world.locate_tolerance)
    if mission is not None:  # a run with a schedule or a moving density
        data["mission"] = mission
    return data


class ResultsWriter(Recorder):
    """The data files of a run into an existing ``folder``, written while the run goes.

    The trajectory in ``trajectory`` format (``parquet``, ``csv``, or ``none`` for no file;
    see :mod:`terracover.io.trajectory`), ``cost.csv`` (:class:`CostWriter`) and, at the end,
    ``summary.json`` (:class:`~terracover.metrics.SummaryRecorder`), and for a run with events
    ``events.csv`` (:func:`~terracover.io.events.write_events_csv`) and an ``events`` block in
    the summary (:meth:`~terracover.mission.EventLog.summary`); :attr:`summary` is the
    run's :class:`~terracover.metrics.RunSummary` and :attr:`data` the summary's JSON data.
    The folder is expected to be a staged one (:func:`terracover.io.output.staged_folder`):
    files of a run that fails are incomplete, and the folder is dropped.

    Raises
    ------
    ArgumentError
        ``folder`` not a path, ``scenario`` not a string, or an unknown format.
    """

    def __init__(
        self,
        folder: str | Path,
        scenario: str,
        *,
        trajectory: str = DEFAULT_FORMAT,
        chunk_rows: int = CHUNK_ROWS,
    ) -> None:
        if not isinstance(folder, str | Path):
            raise ArgumentError(f"folder must be a str or Path, got {folder!r}")
        if not isinstance(scenario, str):
            raise ArgumentError(f"scenario must be the scenario's name, got {scenario!r}")
        if trajectory not in TRAJECTORY_FORMATS:
            raise ArgumentError(
                f"trajectory must be one of {', '.join(TRAJECTORY_FORMATS)}, got {trajectory!r}"
            )
        self.folder = Path(folder)
        self.scenario = scenario
        self._summary = SummaryRecorder()
        self._mission = MissionRecorder()
        self._parts: list[Recorder] = [
            CostWriter(self.folder / "cost.csv"),
            self._summary,
            self._mission,
        ]
        if trajectory != "none":
            path = self.folder / trajectory_file(trajectory)
            self._parts.insert(0, TrajectoryWriter(path, trajectory, chunk_rows=chunk_rows))
        self.summary: RunSummary | None = None
        self.data: dict[str, Any] | None = None

    def begin(self, run: RunInfo) -> None:
        self._info = run
        for p in self._parts:
            p.begin(run)

    def record(self, sample: Sample) -> None:
        for p in self._parts:
            p.record(sample)

    def end(self, run: RunEnd) -> None:
        for p in self._parts:
            p.end(run)
        summary = self._summary.summary
        assert summary is not None
        self.summary = summary
        self.data = _summary_data(self._info, self.scenario, summary, self._mission.data)
        if run.events is not None:  # a run with events: events.csv and their statistics
            write_events_csv(run.events, self.folder / "events.csv")
            self.data["events"] = run.events.summary()
        path = self.folder / "summary.json"
        try:
            path.write_text(json.dumps(self.data, indent=2) + "\n", encoding="utf-8")
        except OSError as exc:
            raise _write_error(path, exc) from None

    def close(self) -> None:
        for p in self._parts:
            p.close()


def summary_data(
    result: Result, scenario: str, summary: RunSummary | None = None
) -> dict[str, Any]:
    """The content of ``summary.json``."""
    _check_result(result)
    if summary is not None and not isinstance(summary, RunSummary):
        raise ArgumentError(f"summary must be a RunSummary, got {type(summary).__name__}")
    summary = summary if summary is not None else summarize(result)
    mission = MissionRecorder()
    if result.mission is not None:  # from the samples the result holds
        replay(result, [mission])
    data = _summary_data(RunInfo.of(result), scenario, summary, mission.data)
    if result.events is not None:
        data["events"] = result.events.summary()
    return data


def write_results(
    result: Result,
    folder: str | Path,
    scenario: str,
    *,
    trajectory: str = DEFAULT_FORMAT,
) -> RunSummary:
    """Write the data files of a finished run into ``folder``; returns the run's summary.

    The files of :class:`ResultsWriter` (``trajectory.parquet`` by default, ``cost.csv``,
    ``summary.json``), from the samples ``result`` holds.

    Raises
    ------
    OutputError
        A file cannot be written (``folder`` must exist; see
        :func:`terracover.io.output.staged_folder`).
    ArgumentError
        ``result`` not a :class:`~terracover.simulate.Result`, ``folder`` not a path,
        ``scenario`` not a string, or an unknown ``trajectory`` format.
    """
    _check_result(result)
    writer = ResultsWriter(folder, scenario, trajectory=trajectory)
    replay(result, [writer])
    assert writer.summary is not None
    return writer.summary


def _check_result(result: object) -> None:
    if not isinstance(result, Result):
        raise ArgumentError(f"result must be a Result of simulate(), got {type(result).__name__}")
