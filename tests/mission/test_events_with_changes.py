"""Events on a team that changes: a dispatched robot that fails hands its event on, a robot
that joins can be dispatched."""

from __future__ import annotations

import numpy as np

import terracover as tc
from terracover.mission import EventsConfig


def _world() -> tc.World:
    return tc.build_world(
        [tc.TerrainSpec("ground", rest=True)],
        [tc.Species("r", ("ground",))],
        tc.Uniform(1.0),
        tc.Arena(0.0, 3.0, 0.0, 2.0),
    )


def _run(ctrl: tc.Controller, p: np.ndarray, steps: int) -> np.ndarray:
    for _ in range(steps):
        p = p + ctrl.dt * ctrl.step(p).velocity
    return p


def test_a_failed_robots_event_goes_to_another_and_is_served() -> None:
    start = np.array([[0.5, 1.0], [2.5, 1.0]])
    ctrl = tc.Controller(_world(), ["r", "r"], start, events=EventsConfig(radius=0.02), dt=0.02)
    ctrl.add_event([0.8, 1.5], 0.0)  # robot 0's cell, robot 0 nearest
    p = _run(ctrl, start, 3)
    assert ctrl.event_log().robot.tolist() == [0] and ctrl.event_log().status == ("pending",)
    ctrl.fail(0)
    p = _run(ctrl, p, 600)
    log = ctrl.event_log()
    assert log.status == ("served",) and log.robot.tolist() == [1]
    # the failed robot never moved again
    assert np.allclose(ctrl._held[0], ctrl._now[0])  # type: ignore[attr-defined]


def test_a_robot_that_joins_is_dispatched_and_a_failed_one_never_is() -> None:
    start = np.array([[0.5, 1.0], [2.5, 1.0]])
    ctrl = tc.Controller(
        _world(),
        ["r", "r"],
        start,
        events=EventsConfig(radius=0.02, dispatch="nearest"),
        dt=0.02,
    )
    p = _run(ctrl, start, 2)
    ctrl.fail(1)
    row = ctrl.join("r", (2.6, 1.8))
    p = np.vstack([p, [[2.6, 1.8]]])
    ctrl.add_event([2.7, 1.7], ctrl.time)  # nearest: the new robot, not the failed one
    p = _run(ctrl, p, 200)
    log = ctrl.event_log()
    assert log.robot.tolist() == [row] and log.status == ("served",)
    assert log.summary()["served"] == 1 and log.summary()["species"]["r"]["served"] == 1
