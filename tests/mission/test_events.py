"""Events and response time: known optima, unreachable events, paths around corners, safety."""

from __future__ import annotations

import json

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

import terracover as tc
from terracover.mission import EventsConfig, draw_arrivals
from terracover.scenario import Scenario

SPEED = 0.2


def _loop(ctrl: tc.Controller, steps: int) -> tuple[np.ndarray, float, np.ndarray]:
    """Run the live controller; positions (T, n, 2), smallest h, and where each robot went."""
    p = ctrl.start
    trace = [p]
    hmin = np.inf
    for _ in range(steps):
        cmd = ctrl.step(p)
        hmin = min(hmin, float(cmd.h.min()))
        p = p + ctrl.dt * cmd.velocity
        trace.append(p)
    return np.array(trace), hmin, p


def _excursion(world: tc.World, access: np.ndarray, trace: np.ndarray) -> float:
    """Largest distance of any robot, at any sample, outside its accessible domain (m)."""
    worst = 0.0
    for i, d in enumerate(access):
        geom = world.domains[int(d)].geometry
        worst = max(worst, float(shapely.distance(geom, shapely.points(trace[:, i])).max()))
    return worst


def test_one_robot_one_event_takes_distance_over_speed() -> None:
    world = tc.build_world(
        [tc.TerrainSpec("ground", rest=True)],
        [tc.Species("r", ("ground",))],
        tc.Uniform(1.0),
        tc.Arena(0.0, 3.0, 0.0, 2.0),
    )
    start = np.array([[1.5, 1.0]])  # the centroid of the arena: coverage holds it still
    radius = 0.02
    ctrl = tc.Controller(world, ["r"], start, events=EventsConfig(radius=radius), dt=0.02)
    q = np.array([2.5, 1.6])
    ctrl.add_event(q, 0.0)
    _loop(ctrl, 400)
    log = ctrl.event_log()
    distance = float(np.linalg.norm(q - start[0]))
    assert log.status == ("served",)
    assert log.robot.tolist() == [0]
    assert abs(log.response[0] - (distance - radius) / SPEED) <= ctrl.dt
    assert log.path_m[0] == pytest.approx(distance)  # in sight: the path is the straight line
    assert log.straight_m[0] == pytest.approx(distance)


def test_an_event_on_water_with_no_turtle_is_unreachable(exp2: Scenario) -> None:
    rabbits = [r for r in exp2.team if r.species == "rabbit"]
    ctrl = tc.Controller(exp2.with_team(rabbits))
    water, ground = np.array([0.0, 0.0]), np.array([1.4, 0.6])
    ctrl.add_event(water)
    ctrl.add_event(ground)
    trace, _, _ = _loop(ctrl, 120)
    log = ctrl.event_log()
    assert log.status[0] == "unreachable"
    assert log.robot[0] == -1 and np.isnan(log.t_served[0])
    assert log.status[1] == "served"
    assert exp2.world.atoms[int(exp2.world.atom_at(ground)[0])].terrain == "ground"
    assert _excursion(exp2.world, ctrl.access, trace) <= exp2.world.locate_tolerance
    assert log.summary()["unreachable"] == 1


def test_an_event_behind_the_corner_is_reached_along_the_path(exp2: Scenario) -> None:
    # The right ground region is a crescent around x = 1 - y^2: the straight line from the
    # rabbit to the event crosses water, so it must go round the corner near (1, 0).
    sc = exp2.with_team([tc.RobotSpec("rabbit", (1.3, -0.5)), tc.RobotSpec("rabbit", (-1.3, 0.0))])
    ctrl = tc.Controller(sc)
    q = np.array([0.3, 0.9])
    domain = sc.world.domains[int(ctrl.access[0])].geometry
    assert not domain.covers(shapely.LineString([ctrl.start[0], q]))
    ctrl.add_event(q)
    trace, hmin, _ = _loop(ctrl, 600)
    log = ctrl.event_log()
    assert log.status == ("served",) and log.robot.tolist() == [0]
    radius = sc.events.radius
    assert log.path_m[0] > log.straight_m[0] + 0.02
    shortest = (log.path_m[0] - radius) / SPEED
    # Never faster than the path allows; slower only by what the barrier costs near the corner.
    assert shortest - ctrl.dt <= log.response[0] <= 1.05 * shortest
    assert log.response[0] > (log.straight_m[0] - radius) / SPEED  # it did not go straight
    assert hmin >= 0.0
    assert _excursion(sc.world, ctrl.access, trace) <= sc.world.locate_tolerance


def test_the_nearest_rule_picks_the_shortest_path(exp2: Scenario) -> None:
    # Two rabbits on the right crescent: the one in the lower arm is nearer in a straight line
    # to the upper tip, but farther along the ground.
    team = [
        tc.RobotSpec("rabbit", (1.3, -0.5)),
        tc.RobotSpec("rabbit", (1.0, 0.75)),
        tc.RobotSpec("rabbit", (-1.3, 0.0)),
    ]
    sc = exp2.with_team(team).with_settings({"events.dispatch": "nearest"})
    ctrl = tc.Controller(sc)
    ctrl.add_event([0.3, 0.9])
    _loop(ctrl, 5)
    assert ctrl.event_log().robot.tolist() == [1]


def test_arrivals_are_poisson_and_follow_the_seed(exp2: Scenario) -> None:
    cfg = EventsConfig(rate=2.0, seed=11)
    t, q = draw_arrivals(cfg, exp2.world.density, exp2.arena, 2000.0)
    assert abs(len(t) - 4000) < 4 * np.sqrt(4000)  # Poisson count: mean 4000, sd 63
    gaps = np.diff(t)
    assert abs(gaps.mean() - 0.5) < 0.03
    # Points from phi = N(0, 0.3 I) restricted to the arena: with a diagonal covariance x and y
    # are independent normals truncated to the arena's sides (scipy's truncnorm the reference).
    from scipy.stats import truncnorm

    s = np.sqrt(0.3)
    for k, (low, high) in enumerate([(-1.6, 1.6), (-1.0, 1.0)]):
        ref = truncnorm(low / s, high / s, scale=s)
        sd = np.sqrt(ref.var() / len(q))
        assert abs(q[:, k].mean()) < 4 * sd
        assert abs(q[:, k].var() - ref.var()) < 4 * ref.var() * np.sqrt(2 / len(q))
    t2, q2 = draw_arrivals(cfg, exp2.world.density, exp2.arena, 2000.0)
    assert np.array_equal(t, t2) and np.array_equal(q, q2)
    other = draw_arrivals(EventsConfig(rate=2.0, seed=12), exp2.world.density, exp2.arena, 20.0)
    assert not np.array_equal(other[0], t[: len(other[0])])
    # A shorter run sees the same first events: changing `steps` does not move them.
    short_t, short_q = draw_arrivals(cfg, exp2.world.density, exp2.arena, 30.0)
    assert np.array_equal(short_t, t[: len(short_t)])
    assert np.array_equal(short_q, q[: len(short_q)])


@settings(max_examples=6)
@given(
    points=st.lists(st.tuples(st.floats(-1.6, 1.6), st.floats(-1.0, 1.0)), min_size=1, max_size=6),
    dispatch=st.sampled_from(["owner", "nearest"]),
)
def test_random_events_keep_the_terrain_guarantee(
    exp2: Scenario, points: list[tuple[float, float]], dispatch: str
) -> None:
    sc = exp2.with_settings({"events.dispatch": dispatch})
    ctrl = tc.Controller(sc)
    for k, q in enumerate(points):
        ctrl.add_event(q, 0.1 * k)
    trace, hmin, _ = _loop(ctrl, 150)
    world = sc.world
    assert hmin >= 0.0
    assert _excursion(world, ctrl.access, trace) <= world.locate_tolerance
    log = ctrl.event_log()
    for e, q in enumerate(points):
        terrain = world.atoms[int(world.atom_at(np.array(q))[0])].terrain
        i = int(log.robot[e])
        if i >= 0:  # dispatched: to a robot whose domain holds the event, never a rabbit on water
            geom = world.domains[int(ctrl.access[i])].geometry
            assert shapely.distance(geom, shapely.Point(q)) <= world.locate_tolerance
            if sc.species_of_team[i] == "rabbit":
                assert (
                    terrain == "ground"
                    or shapely.distance(geom, shapely.Point(q)) <= world.locate_tolerance
                )
        else:
            assert log.status[e] == "unreachable"


def test_a_simulated_run_with_events_writes_them(tmp_path, exp2: Scenario) -> None:
    import csv

    from terracover.io.results import write_results

    sc = exp2.with_settings({"events.rate": 1.0, "events.seed": 3}, steps=200)
    result = tc.simulate(sc)
    assert result.steps == 200  # events keep the run going: no early convergence
    log = result.events
    assert log is not None and log.m > 0
    assert np.all(log.t_arrival < 200 * sc.simulation.dt)
    write_results(result, tmp_path, sc.name, trajectory="none")
    with open(tmp_path / "events.csv", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == log.m
    assert list(rows[0])[:9] == [
        "event", "x", "y", "t_arrival", "robot", "species", "t_served", "travel_m", "status",
    ]  # fmt: skip
    assert {r["status"] for r in rows} <= {"served", "unreachable", "pending"}
    for r in rows:
        assert (r["robot"] == "") == (r["status"] == "unreachable")
    summary = json.loads((tmp_path / "summary.json").read_text(encoding="utf-8"))
    assert summary["events"]["events"] == log.m
    assert set(summary["events"]["species"]) == {"rabbit", "turtle"}


def test_no_events_no_log(exp2: Scenario) -> None:
    assert tc.simulate(exp2, steps=3).events is None


@pytest.mark.parametrize(
    ("section", "message"),
    [
        ("{rate: -1}", "events.rate: expected a number from 0 to 1000, found -1"),
        ("{dispatch: closest}", "events.dispatch: expected one of owner, nearest"),
        ("{radius: 0}", "events.radius: expected a number > 0"),
        ("{rat: 1}", "events.rat: unknown key 'rat'"),
        ("{density: {kind: gaussian, mean: [0, 0]}}", "events.density: missing required key"),
    ],
)
def test_bad_events_are_located(section: str, message: str) -> None:
    from importlib import resources

    from terracover.scenario.load import scenario_from_text

    text = (resources.files("terracover.scenario") / "builtin" / "paper-exp2.yaml").read_text(
        "utf-8"
    )
    with pytest.raises(tc.ScenarioError) as info:
        scenario_from_text(text + f"events: {section}\n", "s.yaml")
    assert message in str(info.value)
    assert "s.yaml:" in str(info.value)


def test_events_are_a_study_parameter_and_read_back(exp2: Scenario) -> None:
    from terracover.study.parameters import PARAMETERS

    assert {"event_rate", "dispatch", "service_radius", "events.seed"} <= set(PARAMETERS)
    sc = tc.load_scenario("paper-exp2-events")
    assert sc.events.enabled and sc.events.dispatch == "owner"
    data = sc.to_data()
    assert data["events"]["rate"] == sc.events.rate
    assert "events" not in exp2.to_data()


def test_the_command_line_writes_events_and_refuses_bad_ones(tmp_path, capsys) -> None:
    from terracover.cli import main

    out = tmp_path / "run"
    code = main(["run", "paper-exp2-events", "--out", str(out), "--steps", "200", "--quiet",
                 "--no-viewer", "--trajectory", "none"])  # fmt: skip
    assert code == 0
    assert {"events.csv", "events.png", "summary.json"} <= {p.name for p in out.iterdir()}
    header = (out / "events.csv").read_text(encoding="utf-8").splitlines()[0]
    assert header.startswith("event,x,y,t_arrival,robot,species,t_served,travel_m,status")
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["events"]["events"] == len((out / "events.csv").read_text().splitlines()) - 1
    assert {"served", "unreachable", "pending", "response_s", "species"} <= set(summary["events"])
    capsys.readouterr()
    bad = tmp_path / "bad.yaml"
    from importlib import resources

    base = (resources.files("terracover.scenario") / "builtin" / "paper-exp2.yaml").read_text(
        "utf-8"
    )
    bad.write_text(base + "events: {rate: 1, radius: -0.1}\n", encoding="utf-8")
    code = main(["run", str(bad), "--out", str(tmp_path / "no"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert "events.radius: expected a number > 0" in err
    assert not (tmp_path / "no").exists()
