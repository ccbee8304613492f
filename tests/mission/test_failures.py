"""Robots that fail or join: the partition re-forms, the mass is owned again, the cost recovers."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import shapely

import terracover as tc
from terracover.errors import ArgumentError, PlacementError, ScenarioError
from terracover.metrics import summarize
from terracover.mission.metrics import MissionRecorder
from terracover.mission.run import ACTIVE, FAILED, PENDING
from terracover.mission.schedule import Fail, Join, Schedule
from terracover.partition import make_partitioner
from terracover.scenario.load import dump_scenario, scenario_from_text


def _accessible_points(world: tc.World, access: np.ndarray, count: int) -> np.ndarray:
    """Random points of the union of the given accessible domains (rejection sampling)."""
    union = shapely.union_all([world.domains[int(d)].geometry for d in set(access.tolist())])
    rng = np.random.default_rng(7)
    a = world.arena
    pts = rng.uniform([a.xmin, a.ymin], [a.xmax, a.ymax], (count * 4, 2))
    inside = shapely.contains_xy(union, pts[:, 0], pts[:, 1])
    return pts[inside][:count]


def test_after_a_failure_every_accessible_point_is_owned_at_the_next_sample(
    exp2: tc.Scenario,
) -> None:
    ctrl = tc.Controller(exp2)
    cmd = ctrl.step(exp2.positions)
    state = exp2.positions + ctrl.dt * cmd.velocity
    ctrl.fail(6)  # a turtle: its water is shared out among the other turtles
    cmd = ctrl.step(state)
    part = cmd.partition
    members = cmd.members
    assert 6 not in members and part.n == exp2.team.__len__() - 1
    pts = _accessible_points(exp2.world, ctrl.access[members], 400)
    owner = part.owner(pts)
    assert (owner >= 0).all()  # every point of the remaining robots' domains has a cell
    assert part.unassigned_mass == pytest.approx(0.0, abs=1e-9)
    assert part.mass.sum() == pytest.approx(part.accessible_mass, rel=1e-9)
    np.testing.assert_array_equal(cmd.velocity[6], [0.0, 0.0])
    assert cmd.h[6] == np.inf and not cmd.intervened[6]


@pytest.mark.parametrize("backend", ["exact", "grid"])
def test_the_partition_state_is_reset_on_a_team_change(exp2: tc.Scenario, backend: str) -> None:
    """After fail and join the partition equals a fresh partitioner's, step after step."""
    sc = exp2.with_settings(backend=backend, **{"simulation.grid": [160, 100]})
    ctrl = tc.Controller(sc)
    p = sc.positions.copy()
    for _ in range(3):
        p = p + ctrl.dt * ctrl.step(p).velocity
    ctrl.fail(2)
    new = ctrl.join("turtle", (0.0, -0.2))
    assert new == 10
    p = np.vstack([p, [0.0, -0.2]])
    for _ in range(3):
        cmd = ctrl.step(p)
        m = cmd.members
        fresh = make_partitioner(sc.world, backend, "capable", shape=(160, 100))(
            p[m], ctrl.access[m]
        )
        np.testing.assert_allclose(cmd.partition.centroid, fresh.centroid, atol=1e-9)
        np.testing.assert_allclose(cmd.partition.mass, fresh.mass, rtol=1e-9, atol=1e-12)
        p = p + ctrl.dt * cmd.velocity
    assert cmd.n == 11 and list(m) == [0, 1, *range(3, 11)]


def test_the_cost_recovers_after_a_failure(exp2: tc.Scenario) -> None:
    sc = dataclasses.replace(exp2, schedule=Schedule((Fail(15.0, 7), Fail(15.0, 3))))
    rec = MissionRecorder()
    result = tc.simulate_to(sc, [rec], steps=900, **{"mission.reference_every": 300})
    assert rec.data is not None
    events = rec.data["events"]
    assert [(e["kind"], e["robot"]) for e in events] == [("fail", 3), ("fail", 7)]
    for e in events:
        assert e["reowned_after"] == 0.0  # capable cells: owned again at the next sample
        assert e["unowned_mass"] < 1e-9
        assert e["cost_recovered_after"] is not None and e["cost_recovered_after"] < 15.0
    assert result.status is not None
    assert (result.status[-1] == FAILED).sum() == 2
    # A failed robot stays where it stopped.
    k = int(np.searchsorted(result.times, 15.0 + 0.05))
    np.testing.assert_array_equal(
        result.positions[k:, 7],
        np.repeat(result.positions[k : k + 1, 7], len(result.positions) - k, axis=0),
    )


def test_a_join_takes_a_cell_and_pending_robots_wait_at_their_place(exp2: tc.Scenario) -> None:
    sc = dataclasses.replace(exp2, schedule=Schedule((Join(0.5, "turtle", (0.0, 0.3)),)))
    result = tc.simulate(sc, steps=40)
    assert result.n == 11 and result.species[-1] == "turtle"
    assert result.status is not None
    joined = int(np.argmax(result.status[:, 10] == ACTIVE))
    assert (result.status[:joined, 10] == PENDING).all()
    np.testing.assert_array_equal(result.positions[:joined, 10], [[0.0, 0.3]] * joined)
    assert (result.u[: joined - 1, 10] == 0).all() and np.isinf(result.h[:joined, 10]).all()
    assert result.final.n == 11
    assert np.linalg.norm(result.positions[-1, 10] - [0.0, 0.3]) > 0.01  # it moved


def test_controller_fail_and_join_refuse_bad_requests(exp2: tc.Scenario) -> None:
    ctrl = tc.Controller(exp2)
    with pytest.raises(ArgumentError, match="no robot 10"):
        ctrl.fail(10)
    ctrl.fail(0)
    with pytest.raises(ArgumentError, match="already failed"):
        ctrl.fail(0)
    with pytest.raises(PlacementError, match=r"robot 10 .*cannot use") as info:
        ctrl.join("rabbit", (0.0, 0.0))  # water
    assert info.value.robot == 10 and ctrl.n == 10  # nothing changed
    for i in range(1, 9):
        ctrl.fail(i)
    with pytest.raises(ArgumentError, match="last working robot"):
        ctrl.fail(9)
    # A failed robot's row may be anything, NaN too.
    poses = exp2.positions.copy()
    poses[:9] = np.nan
    assert np.isfinite(ctrl.step(poses).velocity).all()


SCHEDULED = """
name: sched
arena: {xmin: -1.0, xmax: 1.0, ymin: -1.0, ymax: 1.0}
terrains:
  - {name: ground, regions: ["x <= 0"]}
  - {name: water, rest: true}
species: {rabbit: {terrains: [ground]}, turtle: {terrains: [ground, water]}}
density: {kind: uniform}
team:
  - {species: rabbit, position: [-0.5, 0.0]}
  - {species: turtle, position: [0.5, 0.0]}
schedule:
"""


@pytest.mark.parametrize(
    ("events", "expected"),
    [
        (
            "  - {time: 1.0, fail: 2}",
            r"sched.yaml:13:\d+: schedule\[0\].fail: .*no robot 2 at time 1",
        ),
        (
            "  - {time: 1.0, fail: 0}\n  - {time: 2.0, fail: 0}",
            r"schedule\[1\].fail: .*robot 0 has already failed",
        ),
        (
            "  - {time: 1.0, fail: 0}\n  - {time: 2.0, fail: 1}",
            r"schedule\[1\].fail: .*last working robot",
        ),
        ("  - {time: 1.0}", r"schedule\[0\]: expected exactly one of 'fail' and 'join'"),
        ("  - {time: -1.0, fail: 0}", r"schedule\[0\].time: expected"),
        (
            "  - {time: 1.0, join: {species: rabit, position: [0, 0]}}",
            r"schedule\[0\].join.species: .*did you mean 'rabbit'",
        ),
        (
            "  - {time: 1.0, join: {species: rabbit, position: [0.5]}}",
            r"schedule\[0\].join.position: expected a point",
        ),
        (
            "  - {time: 1.0, join: {species: rabbit, position: [0, 0], gain: 2}}",
            r"schedule\[0\].join.gain: unknown key",
        ),
    ],
)
def test_bad_schedules_are_located(events: str, expected: str) -> None:
    with pytest.raises(ScenarioError, match=expected):
        scenario_from_text(SCHEDULED + events + "\n", "sched.yaml")


def test_a_join_off_its_terrain_is_located_at_its_position() -> None:
    sc = scenario_from_text(
        SCHEDULED + "  - {time: 0.1, join: {species: rabbit, position: [0.5, 0.5]}}\n", "s.yaml"
    )
    with pytest.raises(ScenarioError, match=r"s\.yaml:13:\d+: .*robot 2 \(rabbit\).*cannot use"):
        tc.simulate(sc, steps=5)


def test_a_schedule_survives_the_round_trip() -> None:
    text = SCHEDULED + (
        "  - {time: 0.5, join: {species: rabbit, position: [-0.2, 0.5]}}\n"
        "  - {time: 1.0, fail: 2}\n"
    )
    sc = scenario_from_text(text)
    back = scenario_from_text(dump_scenario(sc))
    assert back.schedule == sc.schedule and len(back.schedule.events) == 2


def test_summary_of_a_replayed_result_has_the_mission(exp2: tc.Scenario) -> None:
    from terracover.io.results import summary_data

    sc = dataclasses.replace(exp2, schedule=Schedule((Fail(0.2, 1),)))
    result = tc.simulate(sc, steps=12, **{"mission.reference_every": 0})
    data = summary_data(result, "x")
    assert data["mission"]["events"][0]["robot"] == 1
    assert summarize(result).domain_excursion.max() <= sc.world.locate_tolerance


def test_a_team_the_schedule_does_not_fit_is_refused(exp2: tc.Scenario) -> None:
    sc = dataclasses.replace(exp2, schedule=Schedule((Fail(1.0, 9),)))
    with pytest.raises(ScenarioError, match="does not fit a team of 3: event 0: no robot 9"):
        sc.with_team(sc.team[:3])


def test_unicycles_fail_and_join_with_a_heading() -> None:
    sc = tc.load_scenario("paper-exp2-robotarium")
    schedule = Schedule((Fail(0.3, 2), Join(0.5, "turtle", (0.0, -0.5), 1.0)))
    result = tc.simulate(dataclasses.replace(sc, schedule=schedule), steps=30)
    assert result.poses is not None and result.poses.shape == (31, 11, 3)
    assert result.poses[0, 10, 2] == 1.0  # waiting with its heading
    k = int(np.searchsorted(result.times, 0.3))
    np.testing.assert_array_equal(
        result.poses[k + 1 :, 2], result.poses[k + 1 : k + 2, 2].repeat(30 - k, 0)
    )
    assert summarize(result).domain_excursion.max() <= sc.world.locate_tolerance


OBSTACLE = """
name: obstacle
arena: {xmin: -1.0, xmax: 1.0, ymin: -1.0, ymax: 1.0}
terrains: [{name: ground, rest: true}]
species: {rover: {terrains: [ground]}}
density: {kind: gaussian, mean: [0.0, 0.0], covariance: [[0.05, 0.0], [0.0, 0.05]]}
team:
  - {species: rover, position: [-0.8, 0.02]}
  - {species: rover, position: [0.0, 0.0]}
controller: {gain: 3.0}
filter: {speed_limit: 0.2, collisions: true}
simulation: {steps: 200, tolerance: 0.0}
schedule:
  - {time: 0.0, fail: 1}
"""


def test_a_failed_robot_stays_an_obstacle_for_collisions() -> None:
    """Robot 1 fails at the density's mean, robot 0's centroid: 0 stops short of it."""
    sc = scenario_from_text(OBSTACLE)
    result = tc.simulate(sc)
    gap = np.linalg.norm(result.positions[:, 0] - result.positions[:, 1], axis=1)
    d = sc.filter.safety_distance
    assert gap.min() >= d * (1 - 1e-6)
    # Not vacuous: it came close, and its centroid is still beyond the obstacle (held back).
    assert gap[-1] < 0.3 < gap[0]
    assert np.linalg.norm(result.final.centroid[0] - result.positions[-1, 0]) > 0.1
    np.testing.assert_array_equal(result.positions[:, 1], [[0.0, 0.0]] * len(result.positions))
    assert (result.u[:, 1] == 0).all()
