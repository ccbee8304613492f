"""Whole sections of a scenario given anew: its ``schedule`` and its ``density``.

A study varies when and which robot fails, or how the density moves, by giving these sections
anew for each run. :func:`read_section` reads one with the scenario reader's own checks
(:func:`~terracover.scenario.mission.schedule_section`, the ``density`` reader), against a
scenario's arena, species and world, with errors located wherever the value was written (a
study file's ``grid.schedule[1][0].time``); join positions are placed in the world at once.
:func:`section_data` gives a section's canonical data (what :meth:`Scenario.to_data` writes:
floats, events in time order), so equal sections have equal hashes however they were spelled.
:meth:`Scenario.with_sections <terracover.scenario.Scenario.with_sections>` replaces them.

:func:`density_at_speed` is the moving density's one natural knob: its paths kept, its
waypoint times scaled so that its fastest mean moves at a given speed.
"""

from __future__ import annotations

import dataclasses
import json
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any
from weakref import WeakKeyDictionary

from terracover.errors import ArgumentError, PlacementError, ScenarioError
from terracover.scenario.mission import check_fits, schedule_section
from terracover.scenario.reader import Reader
from terracover.scenario.yamlsource import Located, Path
from terracover.world.density import Density
from terracover.world.motion import MovingComponent, MovingDensity, Waypoint
from terracover.world.world import World

if TYPE_CHECKING:
    from terracover.scenario.model import RobotSpec, Scenario

__all__ = [
    "SECTION_NAMES",
    "checked_density_at_speed",
    "density_at_speed",
    "read_section",
    "section_data",
    "with_sections",
]

#: The sections that can be given anew.
SECTION_NAMES: tuple[str, ...] = ("schedule", "density")


def read_section(scenario: Scenario, r: Reader, path: Path, name: str, value: Any) -> Any:
    """The runtime object of section ``name`` written at ``path`` of ``r``'s data.

    A ``schedule`` is read as in a scenario file of ``scenario``'s species, and its join
    positions placed in its world (arena, terrain); whether its failures fit a team is
    :func:`~terracover.scenario.mission.check_fits`'s to say, once the team is known. A
    ``density`` is read as in a scenario file of ``scenario``'s arena (not ``raster``: its
    image belongs with the base scenario).

    Raises
    ------
    ScenarioError
        The first problem, located at ``path`` (or inside it).
    """
    if name == "schedule":
        schedule = schedule_section(r, value, [s.name for s in scenario.species], None, path)
        for join in schedule.joins:
            try:
                scenario.world.locate([join.species], [join.position])
            except PlacementError as exc:
                message = str(exc).replace("robot 0 ", "the robot that joins ", 1)
                raise ScenarioError(message, where=join.where) from None
        return schedule
    if name == "density":
        from terracover.scenario.parse import density_section

        t = r.mapping(path, value)
        if t.get("kind") == "raster":
            raise r.fail(
                (*path, "kind"),
                "a raster density cannot be given anew (its image file belongs with the "
                "scenario); give it in the base scenario",
            )
        return density_section(r, path, t, scenario.arena)
    raise ArgumentError(f"no section {name!r} can be given anew (sections: {SECTION_NAMES})")


def section_data(name: str, value: Any) -> Any:
    """A section's canonical data (a schedule's events in time order; ``[]``: none).

    Examples
    --------
    >>> from terracover.mission.schedule import Fail, Join, Schedule
    >>> section_data("schedule", Schedule((Join(5, "turtle", (0.0, 1)), Fail(2, 0))))
    [{'time': 2, 'fail': 0}, {'time': 5, 'join': {'species': 'turtle', 'position': [0.0, 1]}}]
    """
    from terracover.scenario.model import density_to_data, schedule_data

    if name == "schedule":
        return schedule_data(value).get("schedule", [])
    if name == "density":
        return density_to_data(value)
    raise ArgumentError(f"no section {name!r} can be given anew (sections: {SECTION_NAMES})")


def with_sections(
    scenario: Scenario, sections: Mapping[str, Any], team: Sequence[RobotSpec] | None = None
) -> Scenario:
    """``scenario`` with whole sections given anew as data (and with ``team``, if given).

    See :meth:`Scenario.with_sections <terracover.scenario.Scenario.with_sections>`.
    """
    unknown = [k for k in sections if k not in SECTION_NAMES]
    if unknown:
        raise ArgumentError(
            f"no section {unknown[0]!r} can be given anew (sections: {', '.join(SECTION_NAMES)})"
        )
    r = Reader(Located(dict(sections), f"{scenario.name} (sections given anew)"))
    changes = {k: read_section(scenario, r, (k,), k, v) for k, v in sections.items()}
    world = scenario.__dict__.get("world")
    if world is not None and "density" in changes:
        world = _world_with(world, changes["density"])
        changes["density"] = world.density
    new = dataclasses.replace(scenario, **changes)
    if world is not None:  # the terrains are the same (and so are their barriers' caches)
        new.__dict__["world"] = world
    if team is not None:
        return new.with_team(team)  # which checks the schedule against the new team
    check_fits(new.schedule, len(new.team))
    return new


#: The worlds of a world with other densities, by the density's canonical JSON: runs with the
#: same density share one world, and so the barriers synthesised for it (cached by world).
_WITH_DENSITY: WeakKeyDictionary[World, OrderedDict[str, World]] = WeakKeyDictionary()
_KEEP = 8


def _world_with(world: World, density: Density) -> World:
    """``world`` with ``density``: the same object for the same density data (a few kept)."""
    key = json.dumps(section_data("density", density), sort_keys=True)
    memo = _WITH_DENSITY.setdefault(world, OrderedDict())
    if key not in memo:
        memo[key] = dataclasses.replace(world, density=density)
        while len(memo) > _KEEP:
            memo.popitem(last=False)
    memo.move_to_end(key)
    return memo[key]


def density_at_speed(density: Density, speed: float) -> MovingDensity:
    """A moving density whose fastest mean moves at ``speed`` (m/s), along the same paths.

    Every waypoint time ``t`` becomes ``t * v0 / speed``, ``v0`` the density's largest speed:
    the paths, weights and covariances are kept, the times scaled about ``t = 0``. Speeds are
    distance over time, so every leg's speed is multiplied by ``speed / v0`` and the fastest
    becomes ``speed``; the order of the waypoints, and which are simultaneous, are kept.

    Raises
    ------
    ArgumentError
        ``density`` does not move (not a moving density, or one whose means stay still), or
        ``speed`` is not a positive finite number.

    Examples
    --------
    >>> import numpy as np
    >>> path = (Waypoint(0.0, (0.0, 0.0)), Waypoint(10.0, (1.0, 0.0)))
    >>> phi = MovingDensity((MovingComponent(np.eye(2) * 0.1, path),))
    >>> fast = density_at_speed(phi, 0.5)
    >>> fast.speed, [w.time for w in fast.components[0].path]
    (0.5, [0.0, 2.0])
    """
    if isinstance(speed, bool) or not isinstance(speed, int | float) or not 0 < speed < 1e300:
        raise ArgumentError(f"speed must be a positive finite number (m/s), got {speed!r}")
    moving = density if isinstance(density, MovingDensity) else None
    v0 = moving.speed if moving is not None else 0.0
    if moving is None or v0 <= 0:
        raise ArgumentError(
            "the density does not move (its means stay still), so it has no speed to set; "
            "give a density of kind 'moving' whose means move"
        )
    scale = v0 / float(speed)
    return MovingDensity(
        tuple(
            MovingComponent(
                c.covariance, tuple(Waypoint(w.time * scale, w.mean, w.weight) for w in c.path)
            )
            for c in moving.components
        )
    )


def checked_density_at_speed(scenario: Scenario, density: Any, speed: float) -> Any:
    """:func:`density_at_speed` of a density's data, as data, re-read by the ``density`` reader
    (so that scaled times obey the waypoints' declared bounds).

    Raises
    ------
    ScenarioError
        The density does not move, or a scaled time is refused (located in the scaled data).
    """
    base = read_section(scenario, Reader(Located(density, "density")), (), "density", density)
    try:
        moved = density_at_speed(base, speed)
    except ArgumentError as exc:
        raise ScenarioError(exc.message) from None
    data = section_data("density", moved)
    read_section(scenario, Reader(Located(data, "the density")), (), "density", data)
    return data
