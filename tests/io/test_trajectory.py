"""Trajectories streamed to Parquet and CSV, and the run's other files made as it goes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

import terracover as tc
from terracover.errors import ArgumentError, OutputError
from terracover.io import ResultsWriter, TrajectoryWriter, read_trajectory, write_results
from terracover.io.trajectory import COLUMNS
from terracover.simulate import replay

STEPS = 17


@pytest.fixture(scope="module")
def streamed(tmp_path_factory: pytest.TempPathFactory) -> tuple[tc.Result, Path]:
    """A run of paper-exp2 with its trajectory streamed in several chunk sizes and formats."""
    folder = tmp_path_factory.mktemp("streamed")
    writers = [
        TrajectoryWriter(folder / f"chunk{rows}.{fmt}", chunk_rows=rows)
        for fmt in ("parquet", "csv")
        for rows in (1, 10, 33, 1_000_000)
    ]
    result = tc.simulate_to(tc.load_scenario("paper-exp2"), writers, steps=STEPS)
    return result, folder


@pytest.fixture(scope="module")
def unicycles(tmp_path_factory: pytest.TempPathFactory) -> tuple[tc.Result, Path]:
    folder = tmp_path_factory.mktemp("unicycles")
    writers = [TrajectoryWriter(folder / f"t.{fmt}", chunk_rows=64) for fmt in ("parquet", "csv")]
    sc = tc.load_scenario("paper-exp2-robotarium")
    return tc.simulate_to(sc, writers, steps=9), folder


def _equal_to_result(back: dict, result: tc.Result) -> None:
    np.testing.assert_array_equal(back["samples"], result.samples)
    np.testing.assert_array_equal(back["times"], result.times)
    assert back["species"] == result.species
    np.testing.assert_array_equal(back["positions"], result.positions)
    np.testing.assert_array_equal(back["u"], result.u)
    np.testing.assert_array_equal(back["nominal"], result.nominal)
    h = np.where(np.isfinite(result.h), result.h, np.nan)
    np.testing.assert_array_equal(back["h"], h)
    for flag in ("intervened", "fallback", "corrected", "speed_limited", "barrier_active"):
        np.testing.assert_array_equal(back[flag], getattr(result, flag))


@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_a_streamed_trajectory_reads_back_equal_to_the_result(streamed, fmt) -> None:
    result, folder = streamed
    assert result.u.shape[0] == STEPS and result.intervened.any()
    _equal_to_result(read_trajectory(folder / f"chunk10.{fmt}"), result)


@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_unicycle_trajectories_hold_the_heading(unicycles, fmt) -> None:
    result, folder = unicycles
    assert result.poses is not None
    back = read_trajectory(folder / f"t.{fmt}")
    _equal_to_result(back, result)
    np.testing.assert_array_equal(back["theta"], result.poses[..., 2])


def test_chunked_writing_equals_unchunked(streamed) -> None:
    _, folder = streamed
    whole = pq.read_table(folder / "chunk1000000.parquet")
    assert pq.ParquetFile(folder / "chunk1000000.parquet").metadata.num_row_groups == 1
    assert pq.ParquetFile(folder / "chunk33.parquet").metadata.num_row_groups == 6  # 3 a chunk
    for rows in (1, 10, 33):
        assert pq.read_table(folder / f"chunk{rows}.parquet").equals(whole)
        assert (folder / f"chunk{rows}.csv").read_bytes() == (
            folder / "chunk1000000.csv"
        ).read_bytes()


def test_the_files_columns_and_nulls(streamed) -> None:
    result, folder = streamed
    table = pq.read_table(folder / "chunk10.parquet")
    assert tuple(table.column_names) == COLUMNS
    n = result.n
    assert table.num_rows == (STEPS + 1) * n
    assert table.schema.metadata[b"terracover_version"] == tc.__version__.encode()
    last = table.slice(STEPS * n, n).to_pydict()
    assert set(last["step"]) == {STEPS}
    for c in ("ux", "uy", "ux_nominal", "uy_nominal", "intervened", "barrier_active"):
        assert last[c] == [None] * n  # no input is applied at the last sample
    text = (folder / "chunk10.csv").read_text().splitlines()
    assert text[0] == ",".join(COLUMNS)
    assert text[-1].split(",")[6:8] == ["", ""] and text[1].split(",")[11] in ("true", "false")


def test_files_written_from_a_result_are_those_streamed(streamed, tmp_path) -> None:
    result, folder = streamed
    for fmt in ("parquet", "csv"):
        path = tmp_path / f"again.{fmt}"
        replay(result, [TrajectoryWriter(path)])
        if fmt == "csv":
            assert path.read_bytes() == (folder / "chunk10.csv").read_bytes()
        else:
            assert pq.read_table(path).equals(pq.read_table(folder / "chunk10.parquet"))


def test_results_writer_streams_the_same_folder_as_write_results(tmp_path) -> None:
    sc = tc.load_scenario("paper-exp2")
    live = tmp_path / "live"
    live.mkdir()
    writer = ResultsWriter(live, "paper-exp2", trajectory="csv")
    result = tc.simulate_to(sc, [writer], steps=23)
    after = tmp_path / "after"
    after.mkdir()
    summary = write_results(result, after, "paper-exp2", trajectory="csv")
    assert sorted(p.name for p in live.iterdir()) == ["cost.csv", "summary.json", "trajectory.csv"]
    for name in ("cost.csv", "summary.json", "trajectory.csv"):
        assert (live / name).read_bytes() == (after / name).read_bytes(), name
    assert writer.summary is not None and writer.summary.steps == summary.steps == 23
    data = json.loads((live / "summary.json").read_text())
    assert data == writer.data
    for d in ("capable", "paper"):  # both definitions at the first and the last sample
        assert data["initial_cost"][d] == result.cost[d][0]
        assert data["final_cost"][d] == result.cost[d][-1]
        assert data["final_unassigned_mass"][d] == result.unassigned[d][-1]


def test_cost_csv_has_the_other_definition_where_it_was_recorded(tmp_path) -> None:
    sc = tc.load_scenario("paper-exp2").with_settings({"simulation.other_every": 6})
    result = write_and_read_cost(sc, tmp_path, steps=14)
    lines = (tmp_path / "cost.csv").read_text().splitlines()
    header = lines[0].split(",")
    assert header == [
        "step", "t", "cost", "cost_capable", "cost_paper", "unassigned_capable", "unassigned_paper",
    ]  # fmt: skip
    rows = [line.split(",") for line in lines[1:]]
    assert [int(r[0]) for r in rows] == list(range(15))
    have = [int(r[0]) for r in rows if r[4] != ""]
    assert have == [0, 6, 12, 14] == result.cost_samples["paper"].tolist()
    assert [float(r[4]) for r in rows if r[4]] == result.cost["paper"].tolist()
    assert [float(r[2]) for r in rows] == result.cost["capable"].tolist()


def write_and_read_cost(sc: tc.Scenario, folder: Path, steps: int) -> tc.Result:
    result = tc.simulate(sc, steps=steps)
    write_results(result, folder, sc.name, trajectory="none")
    assert not list(folder.glob("trajectory.*"))
    return result


def test_the_page_data_made_during_the_run_is_the_one_made_after(tmp_path) -> None:
    from terracover.viewer.data import PageRecorder, page_data

    recorder = PageRecorder("paper-exp2")
    result = tc.simulate_to(tc.load_scenario("paper-exp2"), [recorder], steps=25)
    assert recorder.data == page_data(result, "paper-exp2")
    cost = recorder.data["cost"]
    assert [k for k, c in enumerate(cost["paper"]) if c is not None] == [0, 10, 20, 25]
    assert None not in cost["capable"]


def test_the_cost_figure_draws_the_other_definition_at_its_samples() -> None:
    from terracover.viz import plot_cost

    result = tc.simulate(tc.load_scenario("paper-exp2"), steps=25)
    fig = plot_cost(result)
    (other,) = [ln for ln in fig.axes[0].lines if ln.get_gid() == "cost:paper"]
    np.testing.assert_array_equal(other.get_xdata(), [0, 10, 20, 25])
    np.testing.assert_array_equal(other.get_ydata(), result.cost["paper"])


def test_a_kept_result_draws_figures(tmp_path) -> None:
    """What `terracover run` keeps of a long run of a large team is enough for its figures."""
    from terracover.viz import animate, save_figures

    result = tc.simulate_to(tc.load_scenario("paper-exp2"), [], steps=40, keep=60)
    assert not result.complete and result.steps == 40
    paths = save_figures(result, tmp_path)
    assert [p.name for p in paths] == ["initial.png", "final.png", "cost.png"]
    animate(result, tmp_path / "a.gif", max_frames=3)
    assert (tmp_path / "a.gif").stat().st_size > 0


def test_bad_writer_arguments_raise_our_errors(tmp_path) -> None:
    with pytest.raises(ArgumentError, match="parquet or csv"):
        TrajectoryWriter(tmp_path / "t.txt")
    with pytest.raises(ArgumentError, match="chunk_rows"):
        TrajectoryWriter(tmp_path / "t.csv", chunk_rows=0)
    with pytest.raises(ArgumentError, match="trajectory must be one of"):
        ResultsWriter(tmp_path, "x", trajectory="xlsx")
    with pytest.raises(ArgumentError, match="keep"):
        tc.simulate_to(tc.load_scenario("paper-exp2"), [], steps=1, keep=0)
    with pytest.raises(ArgumentError, match="Recorder"):
        tc.simulate_to(tc.load_scenario("paper-exp2"), ["file.csv"], steps=1)  # type: ignore[list-item]
    missing = tmp_path / "no" / "t.parquet"
    with pytest.raises(OutputError, match="cannot write"):
        tc.simulate_to(tc.load_scenario("paper-exp2"), [TrajectoryWriter(missing)], steps=1)
    with pytest.raises(OutputError, match="cannot read"):
        read_trajectory(tmp_path / "none.parquet")


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs Linux's /dev/full")
@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_a_write_that_fails_on_the_writer_thread_stops_the_run(fmt) -> None:
    """Chunks are written on a thread of their own: a failed write (a full disk) is still
    the run's one OutputError, raised by the next chunk or the end, and the thread stops."""
    writer = TrajectoryWriter(Path("/dev/full"), fmt, chunk_rows=10)
    with pytest.raises(OutputError, match=r"/dev/full: cannot write: .*No space left"):
        tc.simulate_to(tc.load_scenario("paper-exp2"), [writer], steps=6)
    assert writer._pool is None and writer._pending is None
