"""Reading the parts of a scenario that change in time: ``schedule`` and a moving density.

Every value is checked where it enters and located (``schedule[2].join.position``); what needs
the whole schedule (a robot that fails twice, or does not exist by then) is located at the
event at fault. Join positions are placed in the world (terrain, arena) when the run starts,
with their errors located the same way (:meth:`Scenario.mission_run`).
"""

from __future__ import annotations

from typing import Any

from terracover.errors import ArgumentError, ScenarioError
from terracover.mission.schedule import Fail, Join, Schedule
from terracover.scenario.keys import SECTIONS
from terracover.scenario.reader import Reader
from terracover.scenario.yamlsource import Path
from terracover.world.arena import Arena
from terracover.world.motion import MovingComponent, MovingDensity, Waypoint

__all__ = ["check_fits", "moving_density", "schedule_section"]


def schedule_section(
    r: Reader, value: Any, species: list[str], team: int | None, path: Path = ("schedule",)
) -> Schedule:
    """The ``schedule`` list at ``path``: events of a run whose team has ``team`` robots at the
    start (``None``: a team not known yet; then :func:`check_fits` once it is)."""
    key = SECTIONS["scenario"].key("schedule")
    items = r.sequence(path, value, max_len=key.max_items or 0, what="a list of events")
    events: list[Fail | Join] = []
    for k, item in enumerate(items):
        p: Path = (*path, k)
        t = r.table(p, item, "event")
        time = float(r.value(p, "event", t, "time"))
        if ("fail" in t) == ("join" in t):
            raise r.fail(p, "expected exactly one of 'fail' and 'join'")
        if "fail" in t:
            events.append(Fail(time, int(r.value(p, "event", t, "fail")), where=_at(r, p, "fail")))
            continue
        jp: Path = (*p, "join")
        j = r.table(jp, t["join"], "join")
        sp = r.species((*jp, "species"), j["species"], species)
        position = r.point((*jp, "position"), j["position"])
        heading = r.value(jp, "join", j, "heading")
        events.append(
            Join(time, sp, position, heading or 0.0, where=r.loc.where((*jp, "position")))
        )
    schedule = Schedule(tuple(events))
    if team is not None:
        check_fits(schedule, team)
    return schedule


def check_fits(schedule: Schedule, team: int, context: str = "") -> None:
    """Refuse a schedule that a team of ``team`` robots cannot play, located at the failure.

    ``context`` is added to the message (e.g. the study's team size).

    Raises
    ------
    ScenarioError
        A robot that fails does not exist by then, fails twice, or is the last one working.
    """
    problem = schedule.problem(team)
    if problem is not None:
        k, reason = problem
        raise ScenarioError(
            f"expected a working robot, found: {reason}{context}", where=schedule.events[k].where
        )


def _at(r: Reader, path: Path, key: str) -> str:
    return r.loc.where((*path, key))


def _items(r: Reader, path: Path, t: dict[str, Any], section: str, name: str, what: str) -> Any:
    """The list ``name`` of the mapping ``t`` at ``path``, of the length its key allows."""
    key = SECTIONS[section].key(name)
    return r.sequence(
        (*path, name), t[name], min_len=key.min_items, max_len=key.max_items or 0, what=what
    )


def moving_density(r: Reader, path: Path, t: dict[str, Any], arena: Arena) -> MovingDensity:
    """The ``density`` of kind ``moving`` (its table already checked)."""
    from terracover.scenario.parse import checked_gaussian

    out = []
    comps = _items(r, path, t, "density.moving", "components", "a list of components")
    for i, c in enumerate(comps):
        cp: Path = (*path, "components", i)
        ct = r.table(cp, c, "moving_component")
        rows = _items(r, cp, ct, "moving_component", "path", "a list of waypoints")
        waypoints: list[Waypoint] = []
        for j, w in enumerate(rows):
            wp: Path = (*cp, "path", j)
            wt = r.table(wp, w, "waypoint")
            time = float(r.value(wp, "waypoint", wt, "time"))
            if waypoints and time <= waypoints[-1].time:
                raise r.fail(
                    (*wp, "time"),
                    f"expected a time after the previous waypoint's ({waypoints[-1].time:g} s), "
                    f"found {time:g}",
                )
            mean = r.point((*wp, "mean"), wt["mean"], SECTIONS["waypoint"].key("mean").maximum)
            waypoints.append(Waypoint(time, mean, float(r.value(wp, "waypoint", wt, "weight"))))
        g = checked_gaussian(r, cp, {"mean": list(waypoints[0].mean), **ct}, arena)
        try:
            out.append(MovingComponent(g.covariance, tuple(waypoints)))
        except ArgumentError as exc:
            raise r.fail(cp, exc.message) from None
    return MovingDensity(tuple(out))
