"""Every section and key of a scenario file, declared once.

The sections that configure a runtime object (``controller``, ``filter`` and its ``alpha``,
``simulation``, ``dynamics``) are derived from the settings declared on that object's fields
(:mod:`terracover.settings`); the sections that describe the world and the team (``arena``,
``terrains``, ``density``, ``team``...) are declared here. The reader
(:mod:`terracover.scenario.parse`), the JSON Schema and the documentation tables
(:mod:`terracover.scenario.jsonschema`) and the study parameters (:mod:`terracover.study.spec`)
all follow :data:`SECTIONS`; :func:`setting_paths` names every setting by its path
(``filter.speed_limit``) and short alias (``speed_limit``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from terracover.control.alpha import Cubic, Linear
from terracover.control.coverage import ControllerConfig
from terracover.control.filter import FilterConfig
from terracover.dynamics import SingleIntegrator, Unicycle
from terracover.geo.frame import GeoFrame
from terracover.mission.events import EventsConfig
from terracover.mission.schedule import MissionConfig
from terracover.scenario.limits import (
    LIMITS,
    MAX_COORDINATE,
    MAX_COVARIANCE,
    MAX_MEAN,
    MAX_WEIGHT,
    MIN_ARENA_SIDE,
    MIN_SEPARATION,
    MIN_SIGMA_RATIO,
    MIN_TOLERANCE_RATIO,
)
from terracover.settings import Key, keys_of
from terracover.simulate import SimulationConfig
from terracover.world.arena import ROBOTARIUM
from terracover.world.polygonize import DEFAULT_RESOLUTION, DEFAULT_TOLERANCE
from terracover.world.species import Species

__all__ = [
    "CONFIGS",
    "SECTIONS",
    "VARIANTS",
    "Section",
    "SettingPath",
    "rebuild_sections",
    "setting_paths",
]


@dataclass(frozen=True)
class Section:
    """A mapping of the scenario file: where it is (``team[i]``), what it is, and its keys."""

    name: str
    where: str
    doc: str
    keys: tuple[Key, ...]

    @property
    def allowed(self) -> tuple[str, ...]:
        return tuple(k.name for k in self.keys)

    @property
    def required(self) -> tuple[str, ...]:
        return tuple(k.name for k in self.keys if k.required)

    def key(self, name: str) -> Key:
        for k in self.keys:
            if k.name == name:
                return k
        raise KeyError(name)


#: The runtime objects configured by a section of the scenario file: section -> (the
#: :class:`~terracover.scenario.model.Scenario` field that holds it, its class, its doc).
CONFIGS: dict[str, tuple[str, type, str]] = {
    "controller": (
        "controller",
        ControllerConfig,
        "The coverage controller u_i = -k (p_i - c_i) (paper, eq. 3).",
    ),
    "filter": ("filter", FilterConfig, "The safety filter (paper, eq. 4)."),
    "simulation": ("simulation", SimulationConfig, "How to run."),
    "mission": ("mission", MissionConfig, "The metrics of a mission that changes."),
    "events": (
        "events",
        EventsConfig,
        "Events to service: Poisson arrivals drawn from a density, a service radius and a "
        "dispatch rule (see docs/scenarios.md#events).",
    ),
}

#: Keys whose value is a mapping with a ``kind``: family -> its classes (``cls.kind`` names
#: each), with the doc of each kind's section ``family.kind``.
VARIANTS: dict[str, dict[type[Any], str]] = {
    "dynamics": {
        SingleIntegrator: "dp/dt = u, the paper's model.",
        Unicycle: "Differential-drive robots (x, y, theta), steered by a look-ahead point; the "
        "filter keeps that point lookahead + body_radius inside its terrain and the walls.",
    },
    "alpha": {
        Cubic: "alpha(h) = coefficient * h^3 (the paper's choice).",
        Linear: "alpha(h) = gamma * h.",
    },
}
#: Where each variant family sits in the file (for error locations and docs).
_VARIANT_WHERE = {"dynamics": "dynamics", "alpha": "filter.alpha"}


def variant_class(family: str, kind: str) -> type:
    """The class of ``kind`` in a variant family (``variant_class("alpha", "cubic")``)."""
    for cls in VARIANTS[family]:
        if cls.kind == kind:
            return cls
    raise KeyError(kind)


def _kind_key(choices: Sequence[str], doc: str) -> Key:
    return Key("kind", "choice", doc, required=True, choices=tuple(choices))


def _declared(cls: type) -> tuple[Key, ...]:
    """The settings of ``cls``; variant keys learn their kinds from :data:`VARIANTS`."""
    out = []
    for key in keys_of(cls):
        if key.kind == "variant" and key.ref in VARIANTS:
            kinds = tuple(c.kind for c in VARIANTS[key.ref])
            key = dataclasses.replace(key, choices=kinds)
        out.append(key)
    return tuple(out)


def _derived() -> list[Section]:
    out = []
    for family, kinds in VARIANTS.items():
        for cls, doc in kinds.items():
            kind: str = cls.kind
            out.append(
                Section(
                    f"{family}.{kind}",
                    f"{_VARIANT_WHERE[family]} (kind: {kind})",
                    doc,
                    (_kind_key((kind,), f"'{kind}'."), *_declared(cls)),
                )
            )
    for name, (_, cls, doc) in CONFIGS.items():
        out.append(Section(name, name, doc, _declared(cls)))
    return out


#: The covariance of a mixture's component, moving or not.
_COVARIANCE = Key(
    "covariance",
    "matrix",
    "Covariance, as for a Gaussian density.",
    "m^2",
    required=True,
    maximum=MAX_COVARIANCE,
)

_STRUCTURE = [
    Section(
        "scenario",
        "(top level)",
        "A scenario file.",
        (
            Key("name", "label", "Name of the scenario (1-64 characters).", required=True),
            Key(
                "description",
                "string",
                "Free text.",
                default="",
                max_items=LIMITS["description_length"],
            ),
            Key("arena", "section", "The rectangle everything lives in.", ref="arena"),
            Key("geometry", "section", "Accuracy of the terrain polygons.", ref="geometry"),
            Key(
                "terrains",
                "list",
                "The terrain types; together they must tile the arena. Required unless "
                "'raster' gives them.",
                ref="terrain",
                min_items=1,
                max_items=LIMITS["terrains"],
            ),
            Key(
                "species",
                "map",
                "The species (mobility types) by name, and the terrains each can use.",
                required=True,
                ref="species",
                min_items=1,
                max_items=LIMITS["species"],
            ),
            Key(
                "density",
                "variant",
                "The density phi: how much each point of the arena matters.",
                required=True,
                ref="density",
                choices=("gaussian", "mixture", "uniform", "raster", "moving"),
            ),
            Key(
                "team",
                "list",
                "The robots and their start positions.",
                required=True,
                ref="robot",
                min_items=1,
                max_items=LIMITS["robots"],
            ),
            Key(
                "raster",
                "section",
                "Terrains from a label image instead of 'terrains' (one terrain per colour).",
                ref="raster",
            ),
            Key(
                "geo",
                "section",
                "A geographic site: maps in lon/lat (or a CRS) projected to a metric frame.",
                ref="geo",
            ),
            Key(
                "dynamics",
                "variant",
                "How the robots move; default {kind: single-integrator} (the paper's).",
                ref="dynamics",
                choices=tuple(c.kind for c in VARIANTS["dynamics"]),
            ),
            Key("controller", "section", "The coverage controller.", ref="controller"),
            Key("filter", "section", "The safety filter (barrier functions).", ref="filter"),
            Key("simulation", "section", "How to run the simulation.", ref="simulation"),
            Key(
                "schedule",
                "list",
                "Robots that fail or join during the run, each at a time.",
                ref="event",
                max_items=LIMITS["robots"],
            ),
            Key(
                "mission",
                "section",
                "The metrics of a mission that changes (a schedule, a moving density).",
                ref="mission",
            ),
            Key("events", "section", "Events to service (default: none).", ref="events"),
        ),
    ),
    Section(
        "event",
        "schedule[i]",
        "One event: at 'time', robot 'fail' stops, or a robot described by 'join' joins "
        "(exactly one of the two).",
        (
            Key("time", "number", "When it happens.", "s", required=True, minimum=0.0, maximum=1e9),
            Key(
                "fail",
                "integer",
                "The robot that fails: its row in the run (the team from 0, then the joining "
                "robots in the order they join).",
                minimum=0,
                maximum=LIMITS["robots"] * 2,
            ),
            Key("join", "section", "The robot that joins.", ref="join"),
        ),
    ),
    Section(
        "join",
        "schedule[i].join",
        "A robot that joins, validated like a start (arena, terrain, safe set, spacing to the "
        "working robots at that time).",
        (
            Key("species", "name", "Its species (a key of 'species').", required=True),
            Key("position", "point", "Where it appears [x, y].", "m", required=True),
            Key(
                "heading",
                "number",
                "Its heading, for a unicycle (default 0).",
                "rad",
                minimum=-10.0,
                maximum=10.0,
            ),
        ),
    ),
    Section(
        "arena",
        "arena",
        "An axis-aligned rectangle [xmin, xmax] x [ymin, ymax]; the Robotarium's by default. "
        f"Each side must be at least {MIN_ARENA_SIDE:g} m long.",
        tuple(
            Key(
                k,
                "number",
                f"{'Smallest' if k.endswith('min') else 'Largest'} {k[0]} of the arena.",
                "m",
                default=getattr(ROBOTARIUM, k),
                minimum=-MAX_COORDINATE,
                maximum=MAX_COORDINATE,
            )
            for k in ("xmin", "xmax", "ymin", "ymax")
        ),
    ),
    Section(
        "geometry",
        "geometry",
        "How terrain boundaries are turned into polygons.",
        (
            Key(
                "tolerance",
                "number",
                "Largest distance between a polygon edge and the true boundary curve; at "
                f"least {MIN_TOLERANCE_RATIO:g} times the arena's longer side (the default "
                "is raised to that when needed).",
                "m",
                default=DEFAULT_TOLERANCE,
                maximum=0.1,
                positive=True,
            ),
            Key(
                "resolution",
                "integer",
                "Grid cells along the arena's longer side used to find the boundary curves; "
                "features smaller than a cell may be missed.",
                "cells",
                default=DEFAULT_RESOLUTION,
                minimum=8,
                maximum=4000,
            ),
        ),
    ),
    Section(
        "terrain",
        "terrains[i]",
        "One terrain type: a union of regions, or the rest of the arena.",
        (
            Key("name", "name", "Name of the terrain.", required=True),
            Key(
                "regions",
                "regions",
                "A list of regions; a region is a list of inequalities in x and y (m) that "
                "must all hold (a region of one inequality may be written as a bare string). "
                "Required unless 'rest' is true.",
                min_items=1,
            ),
            Key(
                "rest",
                "boolean",
                "The terrain is everything no other terrain covers (at most one terrain).",
                default=False,
            ),
            Key(
                "map",
                "section",
                "The terrain's polygons from a GeoJSON or WKT file, instead of 'regions'.",
                ref="map",
            ),
        ),
    ),
    Section(
        "map",
        "terrains[i].map",
        "Polygons (with holes) of a terrain from a file; its barriers are synthesised.",
        (
            Key(
                "file",
                "string",
                "A GeoJSON FeatureCollection (.geojson, .json; lon/lat or its 'crs' in a geo "
                "site) or a WKT geometry (.wkt; not in a geo site), relative to the scenario "
                "file.",
                required=True,
            ),
            Key(
                "feature",
                "string",
                "GeoJSON: the value of the features' 'terrain' property to take (default: the "
                "terrain's name).",
            ),
        ),
    ),
    Section(
        "raster",
        "raster",
        "A label image placed in the arena: every pixel is a square of one terrain.",
        (
            Key(
                "file",
                "string",
                "A PNG (colours name terrains) or an .npy integer array (values name terrains), "
                "relative to the scenario file; row 0 is the top. In a geo site: a GeoTIFF "
                "(values name terrains; its CRS and transform place it).",
                required=True,
            ),
            Key("colors", "colors", "PNG: terrain name -> colour '#rrggbb'."),
            Key("values", "labels", ".npy, GeoTIFF: terrain name -> integer value."),
            Key(
                "extent",
                "section",
                "Where the image lies (default: the arena; not for a GeoTIFF).",
                ref="arena",
            ),
            Key(
                "connectivity",
                "integer",
                "4: pixels sharing an edge are connected; 8: also pixels sharing a corner.",
                default=4,
                minimum=4,
                maximum=8,
            ),
        ),
    ),
    Section(
        "geo",
        "geo",
        "The site's metric frame, and the arena when 'arena' is not given (in frame metres).",
        (
            *keys_of(GeoFrame),
            Key(
                "margin",
                "number",
                "Without 'arena' or 'area': the arena is the maps' bounds widened by this.",
                "m",
                default=0.0,
                minimum=0.0,
                maximum=MAX_COORDINATE,
            ),
            Key("area", "section", "The arena as a lon/lat box (instead of 'arena').", ref="area"),
        ),
    ),
    Section(
        "area",
        "geo.area",
        "A lon/lat box (WGS 84); the arena is the rectangle in frame metres around it.",
        tuple(
            Key(k, "number", f"{doc} of the box.", "deg", required=True, minimum=-lim, maximum=lim)
            for k, doc, lim in (
                ("west", "Smallest longitude", 180.0),
                ("east", "Largest longitude", 180.0),
                ("south", "Smallest latitude", 90.0),
                ("north", "Largest latitude", 90.0),
            )
        ),
    ),
    Section(
        "species",
        "species.<name>",
        "A species (mobility type), keyed by its name.",
        (
            Key(
                "terrains",
                "names",
                "Names of the terrains the species can operate on (each once).",
                required=True,
                min_items=1,
                max_items=LIMITS["terrains"],
            ),
            *keys_of(Species),
        ),
    ),
    Section(
        "density.gaussian",
        "density (kind: gaussian)",
        "A bivariate normal density (paper, eq. 5).",
        (
            _kind_key(("gaussian",), "'gaussian'."),
            Key("mean", "point", "Mean [x, y].", "m", required=True, maximum=MAX_MEAN),
            Key(
                "covariance",
                "matrix",
                "Covariance [[sxx, sxy], [sxy, syy]]: symmetric positive definite, standard "
                f"deviations at least {MIN_SIGMA_RATIO:g} times the arena's longer side.",
                "m^2",
                required=True,
                maximum=MAX_COVARIANCE,
            ),
        ),
    ),
    Section(
        "density.mixture",
        "density (kind: mixture)",
        "A weighted sum of Gaussians (weights need not sum to one).",
        (
            _kind_key(("mixture",), "'mixture'."),
            Key(
                "components",
                "list",
                "The Gaussians.",
                required=True,
                ref="component",
                min_items=1,
                max_items=LIMITS["mixture_components"],
            ),
        ),
    ),
    Section(
        "component",
        "density.components[i]",
        "One Gaussian of a mixture.",
        (
            Key(
                "weight",
                "number",
                "Weight of the component (relative).",
                default=1.0,
                maximum=MAX_WEIGHT,
                positive=True,
            ),
            Key("mean", "point", "Mean [x, y].", "m", required=True, maximum=MAX_MEAN),
            _COVARIANCE,
        ),
    ),
    Section(
        "density.moving",
        "density (kind: moving)",
        "A mixture of Gaussians whose means and weights move along piecewise-linear paths in "
        "time (held before the first and after the last waypoint); the controller tracks "
        "phi(t).",
        (
            _kind_key(("moving",), "'moving'."),
            Key(
                "components",
                "list",
                "The moving Gaussians.",
                required=True,
                ref="moving_component",
                min_items=1,
                max_items=LIMITS["mixture_components"],
            ),
        ),
    ),
    Section(
        "moving_component",
        "density.components[i] (kind: moving)",
        "One moving Gaussian: a fixed covariance and a path of waypoints.",
        (
            _COVARIANCE,
            Key(
                "path",
                "list",
                "Waypoints in increasing time; one waypoint: a still Gaussian.",
                required=True,
                ref="waypoint",
                min_items=1,
                max_items=LIMITS["mixture_components"],
            ),
        ),
    ),
    Section(
        "waypoint",
        "density.components[i].path[j]",
        "Where a moving Gaussian is at a time.",
        (
            Key("time", "number", "Its time.", "s", required=True, minimum=0.0, maximum=1e9),
            Key("mean", "point", "Mean [x, y] at that time.", "m", required=True, maximum=MAX_MEAN),
            Key(
                "weight",
                "number",
                "Weight at that time (relative).",
                default=1.0,
                maximum=MAX_WEIGHT,
                positive=True,
            ),
        ),
    ),
    Section(
        "density.uniform",
        "density (kind: uniform)",
        "A constant density.",
        (
            _kind_key(("uniform",), "'uniform'."),
            Key(
                "value",
                "number",
                "The constant (only ratios of densities matter).",
                "1/m^2",
                default=1.0,
                maximum=MAX_WEIGHT,
                positive=True,
            ),
        ),
    ),
    Section(
        "density.raster",
        "density (kind: raster)",
        "An importance map: every pixel is a rectangle of constant density (integrated "
        "exactly on both backends).",
        (
            _kind_key(("raster",), "'raster'."),
            Key(
                "file",
                "string",
                "A grayscale PNG (its stored values, 8 or 16 bits), an .npy 2-D array of numbers "
                "or a GeoTIFF (.tif), relative to the scenario file; row 0 is the top. Values "
                "must be finite and >= 0; only their ratios matter.",
                required=True,
            ),
            Key(
                "extent",
                "section",
                "Where the image lies (default: the GeoTIFF's own, else the arena); outside "
                "it the density is 0.",
                ref="arena",
            ),
        ),
    ),
    Section(
        "robot",
        "team[i]",
        "One robot.",
        (
            Key("species", "name", "Its species (a key of 'species').", required=True),
            Key(
                "position",
                "point",
                "Start position [x, y]: inside the arena, on a terrain of its species, at "
                f"least {MIN_SEPARATION:g} m from every other robot.",
                "m",
                required=True,
            ),
            Key(
                "gain",
                "number",
                "Its own controller gain (default: controller.gain).",
                "1/s",
                positive=True,
            ),
            Key(
                "heading",
                "number",
                "Start heading of a unicycle, counter-clockwise from +x (default 0).",
                "rad",
                minimum=-10.0,
                maximum=10.0,
            ),
        ),
    ),
]


#: Every section of a scenario file by name (``"simulation"``, ``"density.gaussian"``...).
SECTIONS: dict[str, Section] = {}


def rebuild_sections() -> None:
    """(Re)derive :data:`SECTIONS` in place from the declarations (after a class changed)."""
    SECTIONS.clear()
    SECTIONS.update({s.name: s for s in [*_STRUCTURE, *_derived()]})


rebuild_sections()


@dataclass(frozen=True)
class SettingPath:
    """A setting addressed by its path in the scenario file (``filter.alpha``)."""

    path: str
    section: str
    key: Key


def setting_paths() -> dict[str, SettingPath]:
    """Every setting of the configuring sections by path, and by alias where it has one.

    Variant families are settings too (``dynamics``: its kind), and so are the settings of
    their kinds (``dynamics.lookahead``, ``filter.alpha.coefficient``).

    Examples
    --------
    >>> paths = setting_paths()
    >>> paths["speed_limit"].path, paths["filter.speed_limit"].key.unit
    ('filter.speed_limit', 'm/s')
    """
    out: dict[str, SettingPath] = {}

    def add(path: str, section: str, key: Key) -> None:
        entry = SettingPath(path, section, key)
        out[path] = entry
        if key.alias:
            out[key.alias] = entry

    for name in CONFIGS:
        for key in SECTIONS[name].keys:
            add(f"{name}.{key.name}", name, key)
    dyn = SECTIONS["scenario"].key("dynamics")
    add("dynamics", "scenario", dataclasses.replace(dyn, alias="dynamics"))
    for family, kinds in VARIANTS.items():
        prefix = _VARIANT_WHERE[family]
        for cls in kinds:
            section = f"{family}.{cls.kind}"
            for key in SECTIONS[section].keys[1:]:  # after "kind"
                add(f"{prefix}.{key.name}", section, key)
    return out
