"""Whole scenario sections as study parameters: ``schedule``, ``density``, and two knobs.

A study may give each run's ``schedule`` (robots that fail or join) or its ``density`` anew,
written as in a scenario file. Each value is read by the scenario reader of that section
(:func:`terracover.scenario.sections.read_section`) against the base scenario (its arena,
species and world): a value refused in a scenario file is refused in a study in the same words,
located in the study file (``grid.schedule[1][0].time``). A value is kept as the section's
canonical data (floats, a schedule's events in time order), so run keys do not depend on how
it was spelled. Whether a schedule's failures fit the team is checked against the smallest
team of the study (a larger team only adds robots, so a schedule that fits the smallest fits
every team; robots are numbered as in a run: the team from 0, then the joining robots).

``density.speed`` is the moving density's one natural knob, derived, not declared anew: the
paths of the run's density (the base's, or the study's ``density``) are kept and their waypoint
times scaled about ``t = 0`` so that the fastest mean moves at that speed
(:func:`terracover.scenario.sections.density_at_speed`); the scaled density is read back by the
``density`` reader, so its waypoint times obey their declared bounds. ``schedule.delay`` is the
schedule's: every event of the run's schedule (the base's, or the study's) that much later, so
that when a robot fails can be gridded or sampled as a number; the delayed times are read back
by the ``schedule`` reader. Every pair of a density and a speed, and of a schedule and a delay,
that the study can run is checked when the study is read; so is the base's schedule against
the study's teams when the study gives none.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from terracover.errors import ScenarioError
from terracover.scenario.keys import SECTIONS
from terracover.scenario.mission import check_fits
from terracover.scenario.reader import Reader
from terracover.scenario.sections import checked_density_at_speed, read_section, section_data
from terracover.scenario.yamlsource import Located, Path, path_text
from terracover.study.parameters import Check, Checker, ParamDef

if TYPE_CHECKING:
    from terracover.scenario import Scenario

__all__ = ["SECTION_PARAMS", "check_sections", "delayed", "run_sections", "section_label"]

SPEED = "density.speed"
DELAY = "schedule.delay"


def _section(name: str) -> Checker:
    def check(c: Check, path: Path, value: Any, species: tuple[str, ...]) -> Any:
        assert c.base is not None, "a section is read against the study's base scenario"
        return section_data(name, read_section(c.base, Reader(c.loc), path, name, value))

    return check


def _speed(c: Check, path: Path, value: Any, species: tuple[str, ...]) -> float:
    return c.number(path, value, low=0.0, open_=True)


def _delay(c: Check, path: Path, value: Any, species: tuple[str, ...]) -> float:
    return c.number(path, value)  # the delayed times are checked by the schedule's reader


def delayed(schedule: list[dict[str, Any]], delay: float) -> list[dict[str, Any]]:
    """A schedule's data with every event ``delay`` seconds later (earlier if negative).

    Examples
    --------
    >>> delayed([{"time": 1.0, "fail": 3}], 4.5)
    [{'time': 5.5, 'fail': 3}]
    """
    return [{**e, "time": e["time"] + delay} for e in schedule]


def section_label(name: str, value: Any) -> str:
    """A section's value as the results table writes it.

    A schedule in words (``none`` if empty); a density as its kind and the first 8 hex digits
    of the SHA-256 of its canonical JSON (the study's ``study.json`` maps each label to its
    data).

    Examples
    --------
    >>> section_label("schedule", [{"time": 8.0, "fail": 8},
    ...                            {"time": 20.0, "join": {"species": "turtle",
    ...                                                    "position": [1.2, 0.0]}}])
    'fail 8 at 8 s; join turtle (1.2, 0) at 20 s'
    >>> section_label("schedule", [])
    'none'
    >>> section_label("density", {"kind": "uniform", "value": 1.0})
    'uniform#95339af9'
    """
    if name == "schedule":
        words = []
        for e in value:
            if "fail" in e:
                words.append(f"fail {e['fail']} at {e['time']:g} s")
            else:
                j = e["join"]
                x, y = j["position"]
                heading = f", heading {j['heading']:g}" if "heading" in j else ""
                words.append(f"join {j['species']} ({x:g}, {y:g}{heading}) at {e['time']:g} s")
        return "; ".join(words) or "none"
    from terracover.study.spec import canonical_json

    digest = hashlib.sha256(canonical_json(value).encode("utf-8")).hexdigest()
    return f"{value['kind']}#{digest[:8]}"


_SCENARIO = SECTIONS["scenario"]

#: The section parameters, after the team's and before the settings' in the parameter table.
SECTION_PARAMS: tuple[ParamDef, ...] = (
    ParamDef(
        "schedule",
        "str",
        False,
        _SCENARIO.key("schedule").doc + " As in a scenario file: a list of {time, fail} and "
        "{time, join: {species, position}}; [] for none. Its failures must fit the smallest "
        "team of the study.",
        _section("schedule"),
        type_text="list of events (the scenario's `schedule`)",
        section=True,
    ),
    ParamDef(
        "density",
        "str",
        False,
        _SCENARIO.key("density").doc + " As in a scenario file (but not kind: raster).",
        _section("density"),
        type_text="mapping with `kind` (the scenario's `density`)",
        section=True,
    ),
    ParamDef(
        SPEED,
        "float",
        False,
        "The fastest speed of the moving density's means: the paths of the run's density (the "
        "base's, or the study's density) are kept and their waypoint times scaled about t = 0 "
        "so that the fastest mean moves at this speed.",
        _speed,
        type_text="number > 0",
        unit="m/s",
        section=True,
    ),
    ParamDef(
        DELAY,
        "float",
        False,
        "Added to the time of every event of the run's schedule (the base's, or the study's "
        "schedule): when the failures and joins happen, as a number to grid or sample. Every "
        "delayed time must be one the schedule allows.",
        _delay,
        type_text="number",
        unit="s",
        section=True,
    ),
)


def run_sections(base: Scenario, params: dict[str, Any]) -> dict[str, Any]:
    """The sections a run gives anew (for :meth:`Scenario.with_sections`), from its params."""
    out: dict[str, Any] = {k: params[k] for k in ("schedule", "density") if k in params}
    if SPEED in params:
        density = out.get("density", section_data("density", base.density))
        out["density"] = checked_density_at_speed(base, density, params[SPEED])
    if DELAY in params:
        schedule = out.get("schedule", section_data("schedule", base.schedule))
        out["schedule"] = delayed(schedule, params[DELAY])
    return out


def check_sections(
    c: Check, base: Scenario, named: dict[str, list[tuple[Path, Any]]], smallest_team: int
) -> None:
    """What one value cannot show: schedules against the smallest team, every delay with every
    schedule, and every speed with every density a run may have (``named``: each parameter's
    values and where they are).

    Raises
    ------
    ScenarioError
        Located at the schedule's event, the delay or the speed (or at ``base`` for a base
        schedule the study's teams cannot play).
    """
    context = f"; the study's smallest team has {smallest_team}"
    for path, _ in named.get("schedule", []):
        raw = _at(c.loc.data, path)
        check_fits(read_section(base, Reader(c.loc), path, "schedule", raw), smallest_team, context)
    schedules = [(f"the schedule of {path_text(p)}", v) for p, v in named.get("schedule", [])]
    if not schedules:  # every run has the base's schedule
        try:
            check_fits(base.schedule, smallest_team, context)
        except ScenarioError as exc:
            raise c.fail(("base",), f"the base scenario's schedule: {exc}") from None
        schedules.append(("the base scenario's schedule", section_data("schedule", base.schedule)))
    for path, delay in named.get(DELAY, []):
        for what, schedule in schedules:
            if not schedule:
                raise c.fail(path, f"{what} is empty: it has no events to delay")
            moved = delayed(schedule, delay)
            try:
                r = Reader(Located({"schedule": moved}, "the delayed schedule"))
                check_fits(read_section(base, r, ("schedule",), "schedule", moved), smallest_team)
            except ScenarioError as exc:
                raise c.fail(path, f"{what} delayed by {delay:g} s: {exc}") from None
    if SPEED not in named:
        return
    densities: list[tuple[str, Any]] = [
        (f"the density of {path_text(p)}", v) for p, v in named.get("density", [])
    ]
    if not densities:  # no run has a density of the study's: every run has the base's
        densities.append(("the base scenario's density", section_data("density", base.density)))
    for path, speed in named[SPEED]:
        for what, density in densities:
            try:
                checked_density_at_speed(base, density, speed)
            except ScenarioError as exc:
                raise c.fail(path, f"{what} at {speed:g} m/s: {exc}") from None


def _at(data: Any, path: Sequence[Any]) -> Any:
    for part in path:
        data = data[part]
    return data
