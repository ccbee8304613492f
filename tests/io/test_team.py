"""Team CSV files: reading, writing, and what each mistake is reported as.

The table of bad team files and their exact errors is in tests/scenario/test_bad_inputs.py;
these are the good cases and the round trip.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from terracover.errors import ScenarioError
from terracover.io.team import read_team_csv, team_to_csv
from terracover.scenario import LIMITS, RobotSpec
from terracover.scenario.load import load_scenario


def write(tmp_path: Path, text: str, name: str = "team.csv") -> Path:
    path = tmp_path / name
    path.write_bytes(text.encode("utf-8"))
    return path


def test_read_a_team(tmp_path: Path) -> None:
    path = write(tmp_path, "species,x,y,gain\nrabbit,1.0,0.5,\n\nturtle, -0.25 ,1e-3,2\n")
    robots = read_team_csv(path)
    assert robots == [
        RobotSpec("rabbit", (1.0, 0.5)),
        RobotSpec("turtle", (-0.25, 0.001), 2.0),
    ]
    assert [r.where for r in robots] == [f"{path}:2", f"{path}:4"]


def test_columns_in_any_order_with_bom_and_crlf(tmp_path: Path) -> None:
    path = write(tmp_path, "\ufeffy, species ,x\r\n0.5,rabbit,1\r\n")
    assert read_team_csv(path) == [RobotSpec("rabbit", (1.0, 0.5))]


def test_line_numbers_follow_quoted_newlines(tmp_path: Path) -> None:
    path = write(tmp_path, 'species,x,y\n"rab\nbit",1,2\nturtle,1,x\n')
    with pytest.raises(ScenarioError) as info:
        read_team_csv(path)
    assert str(info.value) == f"{path}:4: column 'y': expected a number, found 'x'"


@pytest.mark.parametrize(
    ("raw", "message"),
    [
        (b"\xff\xfe species", "team file is not UTF-8 text"),
        (b"species,x,y\nrabbit,\x00,1\n", "team file is not text (it contains NUL characters)"),
    ],
)
def test_not_text(tmp_path: Path, raw: bytes, message: str) -> None:
    path = tmp_path / "team.csv"
    path.write_bytes(raw)
    with pytest.raises(ScenarioError) as info:
        read_team_csv(path)
    assert str(info.value) == f"{path}: {message}"


def test_a_folder_is_not_a_team(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r": team file cannot be read: Is a directory$"):
        read_team_csv(tmp_path)


def test_at_most_the_robot_limit(tmp_path: Path) -> None:
    n = LIMITS["robots"]
    rows = "".join(f"turtle,{i * 1e-5:.5f},0\n" for i in range(n + 1))
    path = write(tmp_path, "species,x,y\n" + rows)
    with pytest.raises(ScenarioError) as info:
        read_team_csv(path)
    assert str(info.value) == f"{path}:{n + 2}: expected at most {n} robots, found more"


def test_a_csv_team_replaces_the_scenario_team(tmp_path: Path) -> None:
    scenario = load_scenario("paper-exp2")
    path = write(tmp_path, "species,x,y\nrabbit,-1.3,0.6\nrabbit,1.3,0.5\nturtle,0,0\n")
    other = scenario.with_team(read_team_csv(path))
    assert other.species_of_team == ("rabbit", "rabbit", "turtle")
    assert [other.world.domains[int(k)].name for k in other.locate_team()] == [
        "ground.1",
        "ground.2",
        "ground+water",
    ]
    assert other.gains.tolist() == [scenario.controller.gain] * 3


species_names = st.from_regex(r"[A-Za-z_][A-Za-z0-9_-]{0,10}", fullmatch=True)
robots = st.lists(
    st.builds(
        RobotSpec,
        species_names,
        st.tuples(st.floats(-1e6, 1e6), st.floats(-1e6, 1e6)),
        st.none() | st.floats(1e-6, 1e6),
    ),
    min_size=1,
    max_size=8,
)


@settings(max_examples=100, deadline=None)
@given(robots)
def test_team_round_trip(tmp_path_factory: pytest.TempPathFactory, team: list[RobotSpec]) -> None:
    path = tmp_path_factory.mktemp("team") / "team.csv"
    path.write_text(team_to_csv(team), encoding="utf-8")
    assert read_team_csv(path) == team


def test_an_optional_heading_column_gives_unicycle_headings(tmp_path: Path) -> None:
    path = write(tmp_path, "heading,species,x,y\n1.5,rabbit,-1.3,0.6\n,turtle,0,0\n")
    team = read_team_csv(path)
    assert [r.heading for r in team] == [1.5, None]
    scenario = load_scenario("paper-exp2").with_team(team).with_settings(dynamics="unicycle")
    assert scenario.start_poses.tolist() == [[-1.3, 0.6, 1.5], [0.0, 0.0, 0.0]]
    again = read_team_csv(write(tmp_path, team_to_csv(team), "again.csv"))
    assert [(r.species, r.position, r.gain, r.heading) for r in again] == [
        (r.species, r.position, r.gain, r.heading) for r in team
    ]
