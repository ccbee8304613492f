"""Random schedules and moving densities keep the terrain guarantee: zero violations."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import terracover as tc
from terracover.metrics import summarize
from terracover.mission.run import FAILED
from terracover.mission.schedule import Fail, Join, Schedule
from terracover.world.motion import MovingComponent, MovingDensity, Waypoint

STEPS = 45
DT = 0.033

unit = st.floats(0.0, 1.0)


@st.composite
def schedules(draw: st.DrawFn, team: int, domains: int) -> list[tuple[str, float, object]]:
    """Up to three events at sample times: fails of a robot by number, joins into a domain."""
    out: list[tuple[str, float, object]] = []
    for _ in range(draw(st.integers(1, 3))):
        time = DT * draw(st.integers(0, STEPS))
        if draw(st.booleans()):
            out.append(("fail", time, draw(st.integers(0, team - 1))))
        else:
            out.append(
                (
                    "join",
                    time,
                    (draw(st.integers(0, domains - 1)), *draw(st.tuples(unit, unit, unit))),
                )
            )
    return out


@settings(max_examples=8, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data(), moving=st.booleans())
def test_random_schedules_keep_every_robot_on_its_terrain(
    exp2: tc.Scenario,
    domain_sampler: Callable[..., tuple[float, float]],
    data: st.DataObject,
    moving: bool,
) -> None:
    world = exp2.world
    plan = data.draw(schedules(len(exp2.team), len(world.domains)))
    events: list[Fail | Join] = []
    failed: set[int] = set()
    for kind, time, what in sorted(plan, key=lambda e: e[1]):
        if kind == "fail":
            robot = int(what)  # type: ignore[call-overload]
            if robot not in failed:
                failed.add(robot)
                events.append(Fail(time, robot))
        else:
            d, u0, u1, u2 = what  # type: ignore[misc]
            domain = world.domains[d]
            events.append(Join(time, domain.species, domain_sampler(d, u0, u1, u2)))
    sc = dataclasses.replace(exp2, schedule=Schedule(tuple(events)))
    if moving:
        path = (Waypoint(0.0, (0.0, 0.0)), Waypoint(STEPS * DT, (data.draw(st.floats(-1, 1)), 0.3)))
        density = MovingDensity((MovingComponent(np.eye(2) * 0.3, path),))
        sc = dataclasses.replace(sc, density=density)
    try:
        result = tc.simulate(sc, steps=STEPS, **{"mission.reference_every": 0})
    except tc.PlacementError as exc:
        # A join drawn in its domain but outside its barriers' safe set (within a few mm of
        # the shore) is refused like such a start: not a schedule this test is about.
        assume(exc.robot is not None and exc.robot < len(exp2.team))
        raise
    summary = summarize(result)
    tol = result.world.locate_tolerance
    # Zero terrain violations: no robot, working, waiting or failed, ever off its domain.
    assert summary.domain_excursion.max() <= tol
    assert summary.arena_excursion.max() <= tol
    assert result.status is not None
    assert set(np.flatnonzero(result.status[-1] == FAILED)) == failed
