"""A changing team through the files: trajectories carry the status, summaries the mission."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import terracover as tc
from terracover.io.results import write_results
from terracover.mission.schedule import Fail, Join, Schedule

pytest.importorskip("pyarrow")

from terracover.io.trajectory import TrajectoryWriter, read_trajectory


@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_the_trajectory_records_status_pending_and_frozen_rows(
    exp2: tc.Scenario, tmp_path: Path, fmt: str
) -> None:
    schedule = Schedule((Fail(0.1, 4), Join(0.2, "turtle", (0.1, -0.4))))
    sc = dataclasses.replace(exp2, schedule=schedule)
    path = tmp_path / f"trajectory.{fmt}"
    result = tc.simulate_to(sc, [TrajectoryWriter(path)], steps=12)
    back = read_trajectory(path)
    assert result.status is not None
    np.testing.assert_array_equal(back["status"], result.status)
    np.testing.assert_array_equal(back["positions"], result.positions)
    assert back["species"] == result.species and len(back["species"]) == 11


def test_a_static_run_has_no_status_column(exp2: tc.Scenario, tmp_path: Path) -> None:
    path = tmp_path / "trajectory.parquet"
    tc.simulate_to(exp2, [TrajectoryWriter(path)], steps=2)
    assert "status" not in read_trajectory(path)


def test_summary_json_holds_the_mission(exp2: tc.Scenario, tmp_path: Path) -> None:
    sc = dataclasses.replace(exp2, schedule=Schedule((Fail(0.1, 4),)))
    result = tc.simulate(sc, steps=20, **{"mission.reference_every": 10})
    write_results(result, tmp_path, "x")
    data = json.loads((tmp_path / "summary.json").read_text())
    assert data["mission"]["events"][0]["kind"] == "fail"
    assert len(data["mission"]["tracking"]["times"]) == 3
