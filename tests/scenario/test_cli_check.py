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


EXP2 = Path(__file__).resolve().parents[2] / "src/terracover/scenario/builtin/paper-exp2.yaml"


def unicycle_near_the_edge(tmp_path: Path) -> Path:
    """paper-exp2 with unicycles and robot 1 0.039 m from its region's edge, facing it."""
    text = EXP2.read_text("utf-8").replace(
        "  - {species: rabbit, position: [-1.4, 0.0]}",
        "  - {species: rabbit, position: [-0.746, 0.0]}",  # the edge is at x = -1/sqrt(2)
    )
    path = tmp_path / "uni.yaml"
    path.write_text(text + "dynamics: {kind: unicycle}\n", encoding="utf-8")
    return path


def test_check_and_run_agree_on_a_start_inside_the_margin(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`check` refuses what `run` refuses, with the same line; it names the written position."""
    path = unicycle_near_the_edge(tmp_path)
    assert main(["check", str(path)]) == 2
    check_err = capsys.readouterr().err
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    run_err = capsys.readouterr().err
    assert check_err == run_err
    assert check_err == (
        f"terracover: error: {path}:26:33: team[1].position: robot 1 (rabbit) at (-0.746, 0) "
        "starts outside its safe set (barrier -0.117): its look-ahead point, 0.05 m ahead of "
        "it, must be at least 0.105 m inside its terrain and the walls\n"
    )
    assert not (tmp_path / "o").exists()


def test_the_start_message_says_only_what_applies(tmp_path: Path) -> None:
    """Two robots too close: only the spacing; no margin, no synthesised band."""
    from terracover import FilterConfig, PlacementError, load_scenario
    from terracover.control.controller import Controller

    sc = load_scenario("paper-exp2")
    p = sc.positions.copy()
    p[1] = p[0] + [0.0, 0.05]
    with pytest.raises(PlacementError) as info:
        Controller(sc.world, sc.species_of_team, p, filter_config=FilterConfig(collisions=True))
    message = str(info.value)
    assert message.startswith("robot 0 (rabbit) at (-1.3, 0.6) starts outside its safe set")
    assert message.endswith(": it must be at least 0.17 m from the other robots")
