"""A run's results as files: ``trajectory.csv``, ``cost.csv`` and ``summary.json``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from terracover import __version__
from terracover.errors import ArgumentError, OutputError
from terracover.metrics import RunSummary, summarize
from terracover.simulate import Result

__all__ = ["TRAJECTORY_COLUMNS", "summary_data", "write_results"]

TRAJECTORY_COLUMNS = (
    "step",
    "t",
    "robot",
    "species",
    "x",
    "y",
    "ux",
    "uy",
    "ux_nominal",
    "uy_nominal",
    "h",
)


def _fmt(a: np.ndarray) -> np.ndarray:
    # repr-exact floats; NaN (no input at the last sample) is written as an empty field.
    out = np.char.mod("%.17g", a)
    out[np.isnan(a)] = ""
    return out


def write_trajectory(result: Result, path: Path) -> None:
    """One row per robot and sample; inputs of the last sample (none applied) are empty."""
    T1, n, _ = result.positions.shape
    steps = np.repeat(np.arange(T1), n)
    robot = np.tile(np.arange(n), T1)
    u = np.full((T1, n, 2), np.nan)
    nominal = np.full((T1, n, 2), np.nan)
    u[: result.steps] = result.u
    nominal[: result.steps] = result.nominal
    species = np.tile(np.array(result.species, dtype=object), T1)
    cols = [
        steps.astype(str),
        _fmt(result.times[steps]),
        robot.astype(str),
        species.astype(str),
        _fmt(result.positions[..., 0].ravel()),
        _fmt(result.positions[..., 1].ravel()),
        _fmt(u[..., 0].ravel()),
        _fmt(u[..., 1].ravel()),
        _fmt(nominal[..., 0].ravel()),
        _fmt(nominal[..., 1].ravel()),
        _fmt(np.where(np.isfinite(result.h), result.h, np.nan).ravel()),
    ]
    body = "\n".join(",".join(row) for row in zip(*cols, strict=True))
    path.write_text(",".join(TRAJECTORY_COLUMNS) + "\n" + body + ("\n" if body else ""))


def write_cost(result: Result, path: Path) -> None:
    """``step,t,cost`` (the driving definition), then each definition's cost and unowned mass."""
    defs = list(result.cost)
    header = ["step", "t", "cost", *(f"cost_{d}" for d in defs)]
    header += [f"unassigned_{d}" for d in defs]
    cols = [
        np.arange(len(result.times)).astype(str),
        _fmt(result.times),
        _fmt(result.cost[result.definition]),
        *(_fmt(result.cost[d]) for d in defs),
        *(_fmt(result.unassigned[d]) for d in defs),
    ]
    body = "\n".join(",".join(row) for row in zip(*cols, strict=True))
    path.write_text(",".join(header) + "\n" + body + "\n")


def summary_data(
    result: Result, scenario: str, summary: RunSummary | None = None
) -> dict[str, Any]:
    """The content of ``summary.json``."""
    _check_result(result)
    if summary is not None and not isinstance(summary, RunSummary):
        raise ArgumentError(f"summary must be a RunSummary, got {type(summary).__name__}")
    summary = summary if summary is not None else summarize(result)
    domains = [result.world.domains[int(d)].name for d in result.access]
    data: dict[str, Any] = {
        "scenario": scenario,
        "terracover_version": __version__,
        "partition": result.config.definition,
        "backend": result.config.backend,
        "dt": result.config.dt,
        "max_steps": result.config.steps,
    }
    data |= summary.to_json(result.species, domains, result.world.locate_tolerance)
    return data


def write_results(result: Result, folder: str | Path, scenario: str) -> RunSummary:
    """Write the three data files of a run into ``folder``; returns the run's summary.

    Raises
    ------
    OutputError
        A file cannot be written (``folder`` must exist; see
        :func:`terracover.io.output.staged_folder`).
    ArgumentError
        ``result`` not a :class:`~terracover.simulate.Result`, ``folder`` not a path, or
        ``scenario`` not a string.
    """
    _check_result(result)
    if not isinstance(folder, str | Path):
        raise ArgumentError(f"folder must be a str or Path, got {folder!r}")
    if not isinstance(scenario, str):
        raise ArgumentError(f"scenario must be the scenario's name, got {scenario!r}")
    folder = Path(folder)
    summary = summarize(result)
    try:
        write_trajectory(result, folder / "trajectory.csv")
        write_cost(result, folder / "cost.csv")
        (folder / "summary.json").write_text(
            json.dumps(summary_data(result, scenario, summary), indent=2) + "\n"
        )
    except OutputError:
        raise
    except OSError as exc:
        name = exc.filename if exc.filename is not None else folder
        raise OutputError(f"{name}: cannot write: {exc.strerror or exc}") from None
    return summary


def _check_result(result: object) -> None:
    if not isinstance(result, Result):
        raise ArgumentError(f"result must be a Result of simulate(), got {type(result).__name__}")
