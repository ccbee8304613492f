"""``terracover check`` and ``terracover schema`` at the command line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from scenario_cases import BASE

from terracover.cli import main
from terracover.scenario import SECTIONS
from terracover.scenario.jsonschema import scenario_json_schema


def test_check_a_bad_file_prints_one_line_and_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(BASE.replace("speed_limit: 0.2", "speed_limt: 0.2"), encoding="utf-8")
    assert main(["check", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.count("\n") == 1 and err.endswith("\n")
    assert err == (
        f"terracover: error: {path}:21:3: filter.speed_limt: unknown key 'speed_limt' (allowed: "
        f"{', '.join(SECTIONS['filter'].allowed)}); did you mean 'speed_limit'?\n"
    )


@pytest.mark.parametrize(
    "text",
    [
        "a: [1, 2\n",  # YAML syntax
        BASE.replace("[0.4, 0.6]", "[-0.4, 0.6]"),  # robot on the wrong terrain (world check)
        BASE.replace('["x >= 0"]', "[\"__import__('os').system('ls') >= 0\"]"),
    ],
)
def test_check_errors_are_one_line(
    text: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text, encoding="utf-8")
    assert main(["check", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1
    assert err.startswith(f"terracover: error: {path}:")
    assert "Traceback" not in err


def test_check_with_debug_shows_the_traceback(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(BASE.replace("dt: 0.033", "dt: 0"), encoding="utf-8")
    assert main(["--debug", "check", str(path)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err
    assert err.splitlines()[-1] == (
        f"terracover: error: {path}:23:7: simulation.dt: expected a number > 0, found 0"
    )


def test_check_a_bad_team(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario, team = tmp_path / "s.yaml", tmp_path / "team.csv"
    scenario.write_text(BASE, encoding="utf-8")
    team.write_text("species,x,y\nrabbit,0.4,nan\n", encoding="utf-8")
    assert main(["check", str(scenario), "--team", str(team)]) == 2
    assert capsys.readouterr().err == (
        f"terracover: error: {team}:2: column 'y': expected a finite number, found 'nan'\n"
    )


def test_check_a_good_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "good.yaml"
    path.write_text(BASE, encoding="utf-8")
    assert main(["check", str(path)]) == 0
    out, err = capsys.readouterr()
    assert out.startswith(f"scenario base: valid ({path})") and err == ""


def test_check_a_missing_file(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", "no-such-file.yaml"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("terracover: error: no-such-file.yaml: no such file")


def test_schema_command_prints_the_schema(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["schema"]) == 0
    assert json.loads(capsys.readouterr().out) == scenario_json_schema()
