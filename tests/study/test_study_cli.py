"""The study commands as the terracover CLI adds them (``add_commands``)."""

from __future__ import annotations

import argparse

import pytest
from study_helpers import TINY

from terracover.errors import ScenarioError, TerracoverError
from terracover.study.cli import add_commands

pytest.importorskip("pyarrow")


def parse(argv):
    parser = argparse.ArgumentParser(prog="terracover")
    add_commands(parser.add_subparsers(dest="command", required=True))
    return parser.parse_args(argv)


def test_study_then_study_report(tmp_path, capsys):
    (tmp_path / "tiny.yaml").write_text(TINY.replace("replicates: 3", "replicates: 1"))
    out = tmp_path / "out"
    args = parse(["study", str(tmp_path / "tiny.yaml"), "--out", str(out), "--workers", "0"])
    assert args.func(args) == 0
    err = capsys.readouterr().err
    assert "tiny: 4 runs, 0 already stored, 4 run now (0 failed)" in err
    assert args.func(args) == 0
    assert "4 already stored, 0 run now" in capsys.readouterr().err
    args = parse(["study-report", str(out), "--quiet"])
    assert args.func(args) == 0 and (out / "report.md").is_file()


def test_a_bad_study_file_is_a_located_scenario_error(tmp_path):
    (tmp_path / "bad.yaml").write_text("name: bad\nbase: paper-exp2\ngrid:\n  backend: [exakt]\n")
    args = parse(["study", str(tmp_path / "bad.yaml"), "--out", str(tmp_path / "o")])
    with pytest.raises(ScenarioError) as info:
        args.func(args)
    assert str(info.value).startswith(f"{tmp_path / 'bad.yaml'}:4:13: grid.backend[0]: ")
    assert "did you mean 'exact'?" in str(info.value)
    assert not (tmp_path / "o").exists()  # nothing written for a bad study


def test_the_help_lists_the_parameters_and_metrics(capsys):
    with pytest.raises(SystemExit):
        parse(["study", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    for name in ("team_size", "schedule", "density.speed", "filter.margin", "mission"):
        assert name in out


def test_workers_must_not_be_negative(capsys):
    with pytest.raises(SystemExit):
        parse(["study", "s.yaml", "--out", "o", "--workers", "-1"])
    assert "must be >= 0" in capsys.readouterr().err


def test_study_errors_are_terracover_errors():
    from terracover.study import StudyError

    assert issubclass(StudyError, TerracoverError)


def test_wired_into_terracover_main(tmp_path, capsys):
    from terracover import cli

    args = cli.build_parser().parse_args(["study", "x.yaml", "--out", "o"])
    assert args.func.__name__ == "cmd_study"
    (tmp_path / "bad.yaml").write_text("name: bad\nbase: paper-exp2\nreplicates: -1\n")
    assert cli.main(["study", str(tmp_path / "bad.yaml"), "--out", str(tmp_path / "o")]) == 2
    assert "bad.yaml:3:13: replicates" in capsys.readouterr().err


@pytest.mark.parametrize("missing", ["dask", "distributed", "pyarrow"])
def test_without_the_study_extra_exit_2_and_nothing_written(tmp_path, capsys, monkeypatch, missing):
    """A fresh install without ``[study]``: one line naming the extra, and no study folder."""
    import importlib.util

    from terracover import cli

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == missing else real(name, *a)
    )
    (tmp_path / "tiny.yaml").write_text(TINY)
    out = tmp_path / "o"
    assert cli.main(["study", str(tmp_path / "tiny.yaml"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "install terracover[study]" in err and f"{missing} not installed" in err
    assert not out.exists()


def test_the_docs_way_to_read_the_table_works(sequential):
    """docs/studies.md reads results.parquet with pyarrow alone (pandas is not installed)."""
    from pathlib import Path

    pq = pytest.importorskip("pyarrow.parquet")
    docs = (Path(__file__).resolve().parents[2] / "docs" / "studies.md").read_text("utf-8")
    assert '`pyarrow.parquet.read_table("DIR/results.parquet").to_pydict()`' in docs
    table = pq.read_table(sequential / "results.parquet").to_pydict()
    assert {"run", "key", "status"} <= set(table)
