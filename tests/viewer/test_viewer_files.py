"""The viewer's files: thinning budgets, ``terracover view``, ``reproduce``'s index (no browser)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

import terracover as tc
from terracover.cli import main
from terracover.errors import ArgumentError
from terracover.jobs import BARRIER_SCENARIOS, PAPER_SCENARIOS
from terracover.scenario.load import load_scenario
from terracover.viewer import page_data, read_page_data, render_page, view_run
from terracover.viewer.data import ROBOT_FRAMES


@pytest.fixture(scope="module")
def short_run() -> tc.simulate.Result:  # type: ignore[name-defined]
    return tc.simulate(load_scenario("paper-exp2"), steps=12)


def _f32(b64: str) -> np.ndarray:
    import base64

    return np.frombuffer(base64.b64decode(b64), dtype="<f4")


def test_page_data_keeps_every_sample_of_a_small_run(short_run) -> None:  # type: ignore[no-untyped-def]
    d = page_data(short_run, "paper-exp2")
    assert d["frames"]["step"] == list(range(13))
    pos = _f32(d["positions"]).reshape(13, short_run.n, 2)
    np.testing.assert_allclose(pos, short_run.positions, atol=1e-6)
    assert set(d["cost"]) == {"capable", "paper"}
    assert set(d["min_h"]) == {"rabbit", "turtle"}
    assert d["cells"]["frames"][0] == 0 and d["cells"]["frames"][-1] == 12
    assert len(d["cells"]["data"][0]) == short_run.n


def test_page_data_thins_frames_and_cells_within_budget(short_run) -> None:  # type: ignore[no-untyped-def]
    d = page_data(short_run, "x", robot_frames=4 * short_run.n, cell_frames=2)
    steps = d["frames"]["step"]
    assert steps[0] == 0 and steps[-1] == 12  # the last sample is always kept
    assert len(steps) * short_run.n <= 5 * short_run.n
    assert d["frames"]["stride"] == 4
    assert len(d["cells"]["frames"]) <= 3
    assert ROBOT_FRAMES >= 20 * 1001  # a 20-robot, 1,000-step run keeps every sample


def test_page_data_refuses_bad_input(short_run) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ArgumentError, match="Result"):
        page_data("run", "x")  # type: ignore[arg-type]
    with pytest.raises(ArgumentError, match="robot_frames"):
        page_data(short_run, "x", robot_frames=0)


def test_the_page_is_one_file_and_escapes_its_data(short_run) -> None:  # type: ignore[no-untyped-def]
    d = page_data(short_run, "</script><script>alert(1)</script>")
    page = render_page(d)
    assert page.count("</script>") == 3  # the data block, uPlot, the viewer
    assert "alert(1)</script>" not in page
    assert not re.search(r"""(src|href)=["']?(https?:)?//""", page)
    assert "default-src 'none'" in page


def test_run_html_then_view_makes_the_same_page(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "run"
    assert (
        main(
            [
                "run",
                "paper-exp1",
                "--out",
                str(out),
                "--steps",
                "5",
                "--html",
                "--no-figures",
                "--quiet",
            ]
        )
        == 0
    )
    assert (out / "view.html").is_file()
    again = tmp_path / "again.html"
    assert main(["view", str(out), "-o", str(again), "--quiet"]) == 0
    assert again.read_text() == (out / "view.html").read_text()
    # the scenario as run is kept, with its overrides
    sc = tc.load_scenario(out / "scenario.yaml")
    assert sc.simulation.steps == 5
    assert view_run(out) == out / "view.html"
    assert read_page_data(out)["scenario"] == "paper-exp1"


@pytest.mark.parametrize(
    ("setup", "message"),
    [
        (lambda p: None, "no such folder"),
        (lambda p: p.mkdir(), "viewer.json: missing"),
        (lambda p: (p.mkdir(), (p / "viewer.json").write_text("{")), "not valid JSON"),
        (lambda p: (p.mkdir(), (p / "viewer.json").write_text("[1]")), "not viewer data"),
        (
            lambda p: (p.mkdir(), (p / "viewer.json").write_text('{"format": 1}')),
            "viewer data lacks scenario",
        ),
    ],
    ids=["no-folder", "no-data", "bad-json", "not-a-dict", "cut-short"],
)
def test_view_refuses_a_bad_folder_with_exit_2(tmp_path: Path, capsys, setup, message) -> None:  # type: ignore[no-untyped-def]
    folder = tmp_path / "run"
    setup(folder)
    page = tmp_path / "page.html"
    assert main(["view", str(folder), "-o", str(page)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not page.exists()
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "run") == []


def test_reproduce_writes_every_page_and_an_index(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert (
        main(
            [
                "reproduce",
                "--out",
                str(out),
                "--steps",
                "2",
                "--no-figures",
                "--no-animation",
                "--quiet",
            ]
        )
        == 0
    )
    index = (out / "index.html").read_text()
    links = re.findall(r"href='([^']+)'", index)
    assert "report.md" in links
    pages = [link for link in links if link.endswith("view.html")]
    # Both paper experiments under both cell definitions, and the barrier scenarios.
    assert len(pages) == 2 * len(PAPER_SCENARIOS) + len(BARRIER_SCENARIOS)
    for link in pages:
        assert (out / link).is_file()
        data = json.loads((out / link).parent.joinpath("viewer.json").read_text())
        assert data["steps"] == 2


def test_the_viewer_benchmark_runs_on_a_tiny_team(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    from benchmarks import viewer

    (row,) = viewer.main(["--robots", "4", "--steps", "3", "--opens", "0", "--keep", str(tmp_path)])
    assert row["robots"] == 4 and row["steps"] == 3 and row["frames_kept"] == 4
    assert 0 < row["page_mb"] < 1
    assert "| robots | steps | page (MB)" in capsys.readouterr().out
