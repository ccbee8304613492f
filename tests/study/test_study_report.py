"""study-report: figures per varied parameter and a report.md that points at them."""

from __future__ import annotations

import pytest
from study_helpers import make_study

from terracover.study import StudyError, run_study, write_report
from terracover.study.report import load_results

pytest.importorskip("pyarrow")
pytest.importorskip("matplotlib")

PNG = b"\x89PNG\r\n\x1a\n"


def test_report_draws_each_varied_parameter_and_summarises(sequential, tmp_path):
    report = write_report(sequential, tmp_path / "report")
    text = report.read_text()
    assert report == tmp_path / "report" / "report.md"
    for p in ("mix", "partition"):
        fig = tmp_path / "report" / "figures" / f"{p}.png"
        assert fig.read_bytes().startswith(PNG)
        assert f"](figures/{p}.png)" in text
    assert "# Study `tiny`" in text and "A tiny study for the tests." in text
    assert "| mix | partition | runs | failed |" in text
    assert "| rabbit=1,turtle=3 | paper | 3 | 0 |" in text
    assert "terrain_violations` = 0" in text  # constant metrics are said, not drawn
    assert "\\|p_i - c_i\\|" in text  # table cells are escaped


def test_report_lists_failed_runs_and_scatters_sampled_parameters(tmp_path):
    study = make_study(
        tmp_path,
        """\
    name: mixed
    base: paper-exp2
    fixed: {team_size: 3, steps: 4}
    sample:
      samples: 14
      gain: {uniform: [0.5, 4]}
      min_separation: {choice: [0.1, 9.0]}
    """,
    )
    out = tmp_path / "out"
    run_study(study, out, workers=0)
    _, manifest = load_results(out)
    assert manifest["varied"] == ["gain", "min_separation"]
    text = write_report(out).read_text()
    assert "## Failed runs" in text and "could not place robot" in text
    assert (out / "figures" / "gain.png").read_bytes().startswith(PNG)
    assert (out / "figures" / "min_separation.png").exists()


def test_report_of_a_folder_without_a_table_says_so(tmp_path):
    with pytest.raises(StudyError, match=r"no results\.parquet"):
        write_report(tmp_path)
