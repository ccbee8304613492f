"""SafeLoop, the bridge's safety logic, without ROS: every hold, and the others going on."""

from __future__ import annotations

import math

import numpy as np
import pytest

import terracover as tc
from terracover.errors import ArgumentError, SafetyFilterError
from terracover.ros.cli import namespaces
from terracover.ros.loop import SafeLoop


@pytest.fixture(scope="module")
def ctrl() -> tc.Controller:
    return tc.Controller(tc.load_scenario("paper-exp2"))


def _loop(ctrl: tc.Controller, events: list[str] | None = None) -> SafeLoop:
    loop = SafeLoop(ctrl, 0.5, on_event=None if events is None else events.append)
    for i, (x, y) in enumerate(ctrl.start):
        loop.update(i, (x, y, 0.0), 0.0)
    return loop


def test_fresh_team_matches_the_controller(ctrl: tc.Controller) -> None:
    tick = _loop(ctrl).tick(0.1)
    cmd = ctrl.step(ctrl.start)
    assert not tick.held.any() and tick.reason == [None] * ctrl.n
    np.testing.assert_allclose(tick.commands, cmd.velocity)
    assert tick.cost == pytest.approx(cmd.partition.total_cost)
    status = tick.status(ctrl.species, compute_ms=1.0)
    assert status["held"] == [] and status["robots"][0]["species"] == "rabbit"


def test_stale_and_nan_are_held_the_others_go_on(ctrl: tc.Controller) -> None:
    loop = _loop(ctrl)
    for i, (x, y) in enumerate(ctrl.start):
        if i != 2:
            loop.update(i, (x, y, 0.0), 0.6)
    loop.update(5, (math.nan, 0.0, 0.0), 0.6)
    tick = loop.tick(0.7)
    assert tick.reason[2] == "stale" and tick.reason[5] == "nan"
    assert tick.held.tolist() == [i in (2, 5) for i in range(ctrl.n)]
    assert (tick.commands[[2, 5]] == 0).all() and math.isnan(tick.h[2])
    others = np.delete(np.arange(ctrl.n), [2, 5])
    assert (np.linalg.norm(tick.commands[others], axis=1) > 0).all()
    status = tick.status(ctrl.species)
    assert status["robots"][2]["stale"] and not status["robots"][5]["stale"]
    assert status["robots"][2]["h"] is None


def test_outside_is_named_once_and_released_inside(ctrl: tc.Controller) -> None:
    events: list[str] = []
    loop = _loop(ctrl, events)
    loop.update(0, (0.0, 0.0, 0.0), 0.0)  # rabbit 0 in the water
    for t in (0.1, 0.2, 0.3):
        tick = loop.tick(t)
        assert tick.reason[0] == "outside" and tick.held.sum() == 1
    assert len(events) == 1 and "robot 0" in events[0]
    # the controller was fed its last accepted pose, the start
    np.testing.assert_allclose(tick.command.poses[0], ctrl.start[0])  # type: ignore[union-attr]
    loop.update(0, (*ctrl.start[0], 0.0), 0.3)
    tick = loop.tick(0.35)
    assert not tick.held.any() and "back in its domain" in events[-1]


def test_two_robots_outside_at_once(ctrl: tc.Controller) -> None:
    loop = _loop(ctrl)
    loop.update(0, (0.0, 0.0, 0.0), 0.0)
    loop.update(3, (0.1, 0.1, 0.0), 0.0)
    tick = loop.tick(0.1)
    assert [i for i in range(ctrl.n) if tick.held[i]] == [0, 3]
    assert tick.reason[0] == tick.reason[3] == "outside"


def test_never_received_and_numerical_failure(
    ctrl: tc.Controller, monkeypatch: pytest.MonkeyPatch
) -> None:
    loop = SafeLoop(ctrl, 0.5)
    tick = loop.tick(0.0)
    assert tick.held.all() and set(tick.reason) == {"never"}

    def boom(_poses: object) -> None:
        raise SafetyFilterError("infeasible")

    events: list[str] = []
    loop = _loop(ctrl, events)
    monkeypatch.setattr(loop.controller, "step", boom)
    tick = loop.tick(0.1)
    assert tick.held.all() and set(tick.reason) == {"error"} and math.isnan(tick.cost)
    assert tick.status(ctrl.species)["cost"] is None and "infeasible" in events[0]


def test_unicycles_get_forward_speed_and_turn_rate() -> None:
    ctrl = tc.Controller(tc.load_scenario("paper-exp2-robotarium"))
    loop = SafeLoop(ctrl, 0.5)
    for i, pose in enumerate(ctrl.start):
        loop.update(i, tuple(pose), 0.0)
    tick = loop.tick(0.1)
    cmd = ctrl.step(ctrl.start)
    np.testing.assert_allclose(tick.commands, np.column_stack([cmd.linear, cmd.angular]))


def test_arguments_are_checked(ctrl: tc.Controller) -> None:
    with pytest.raises(ArgumentError):
        SafeLoop(ctrl, 0.0)
    assert namespaces("tb3_{i}", 2) == ["/tb3_0", "/tb3_1"]
    for bad in ("robot", "robot-{i}", "{j}"):
        with pytest.raises(ArgumentError):
            namespaces(bad, 2)
