"""The scenario file: its sections, their validation, and the way back to plain data.

A scenario describes a deployment: ``arena``, ``geometry``, ``terrains``, ``species``,
``density``, ``team``, ``controller``, ``filter`` and ``simulation`` (see ``docs/scenarios.md``
for every key, its unit and default). Every key is declared once, in :data:`SECTIONS`; the
reader below, the JSON Schema (:mod:`terracover.scenario.jsonschema`) and the documentation's
tables all follow that declaration.

Every value is checked where it enters; an error names the file, line and column, and the key
path (``team[3].position``), and says what was expected and what was found. Unknown keys are
refused with a "did you mean" hint. Checks that need the geometry (terrains that overlap or
leave a hole, robots on the wrong terrain) run when :attr:`Scenario.world` is first built and
in :meth:`Scenario.locate_team`; their errors are located the same way.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path as FsPath
from typing import Any

import numpy as np
from numpy.typing import NDArray

from terracover.control.alpha import Alpha, Cubic, Linear
from terracover.control.filter import FilterConfig
from terracover.dynamics import SingleIntegrator, Unicycle
from terracover.errors import (
    ExpressionError,
    PartitionError,
    PlacementError,
    ScenarioError,
    TerracoverError,
    TerrainError,
)
from terracover.expr import MAX_LENGTH, Inequality, parse_inequality
from terracover.partition.grid import DEFAULT_SHAPE
from terracover.scenario.yamlsource import Located, Path, path_text
from terracover.simulate import SimulationConfig
from terracover.world.arena import ROBOTARIUM, Arena
from terracover.world.density import Density, Gaussian, GaussianMixture, Uniform
from terracover.world.polygonize import DEFAULT_RESOLUTION, DEFAULT_TOLERANCE
from terracover.world.species import Species
from terracover.world.terrain import TerrainSpec
from terracover.world.world import World, build_world

__all__ = [
    "LIMITS",
    "NAME_PATTERN",
    "SECTIONS",
    "Key",
    "RobotSpec",
    "Scenario",
    "Section",
    "density_to_data",
    "parse_scenario",
]

#: Counts beyond which a scenario is refused as absurd (documented in docs/scenarios.md).
LIMITS: dict[str, int] = {
    "robots": 100_000,
    "steps": 1_000_000,
    "terrains": 64,
    "regions": 256,  # in all terrains together
    "inequalities": 64,  # in one region
    "inequalities_total": 256,  # in all terrains together
    "boundary_curves": 256,  # pieces of terrain boundary on the geometry grid, all together
    "species": 64,
    "mixture_components": 256,
    "grid_cells": 25_000_000,
    "expression_length": MAX_LENGTH,
    "name_length": 64,
    "description_length": 10_000,
}

#: Largest absolute arena coordinate (m), Gaussian mean coordinate (m), covariance entry (m^2)
#: and mixture weight or uniform value.
MAX_COORDINATE = 1e6
MAX_MEAN = 1e9
MAX_COVARIANCE = 1e12
MAX_WEIGHT = 1e12
#: Smallest arena side (m).
MIN_ARENA_SIDE = 1e-3
#: Lower bounds relative to the arena's longer side L: geometry tolerance, the Gaussians'
#: standard deviations, and the quadrature's ``max_edge``.
MIN_TOLERANCE_RATIO = 1e-7
MIN_SIGMA_RATIO = 1e-3
MIN_MAX_EDGE_RATIO = 1e-4
#: A density whose mass in the arena is below this fraction of its total mass has "no mass".
MIN_MASS_FRACTION = 1e-12
#: Two robots closer than this (m) are "on top of each other".
MIN_SEPARATION = 1e-6

#: Species and terrain names: letters, digits, '_' and '-', starting with a letter or '_'.
NAME_PATTERN = r"^[A-Za-z_][A-Za-z0-9_-]{0,63}$"
#: Scenario names: 1-64 characters, no control characters, no space at either end.
LABEL_PATTERN = (
    r"^[^\s\u0000-\u001f\u007f](?:[^\u0000-\u001f\u007f]{0,62}[^\s\u0000-\u001f\u007f])?$"
)
_NAME = re.compile(NAME_PATTERN)
_LABEL = re.compile(LABEL_PATTERN)

_SIM = SimulationConfig()
_FILTER = FilterConfig()
_UNICYCLE = Unicycle()


# --- the declaration of every key ---------------------------------------------------------


@dataclass(frozen=True)
class Key:
    """One key of a section: its kind, meaning, unit, default and bounds.

    ``kind`` is one of ``number``, ``integer``, ``boolean``, ``string``, ``choice``, ``name``
    (a species or terrain name), ``label`` (the scenario name), ``point`` (``[x, y]``),
    ``matrix`` (2 x 2), ``shape`` (two integers), ``names`` (a list of names), ``regions``,
    ``section`` (a mapping described by the section ``ref``), ``list`` (a list of those),
    ``map`` (names to those) or ``variant`` (a mapping whose ``kind`` picks the section
    ``ref.<kind>``). ``positive`` is short for ``minimum=0, exclusive_minimum=True``.
    ``default`` ``None`` means "none" (the key is optional and its absence has
    the meaning given in ``doc``). For ``point`` and ``matrix``, ``maximum`` bounds the
    absolute value of each entry; for lists and maps ``min_items``/``max_items`` bound the
    length, for strings ``max_items`` bounds the number of characters.
    """

    name: str
    kind: str
    doc: str
    unit: str = ""
    default: Any = None
    required: bool = False
    minimum: float | None = None
    exclusive_minimum: bool = False
    maximum: float | None = None
    choices: tuple[str, ...] = ()
    ref: str = ""
    min_items: int = 0
    max_items: int | None = None
    positive: bool = False

    def __post_init__(self) -> None:
        if self.positive:  # shorthand for "> 0"
            object.__setattr__(self, "minimum", 0.0)
            object.__setattr__(self, "exclusive_minimum", True)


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


def _kind_key(choices: Sequence[str], doc: str) -> Key:
    return Key("kind", "choice", doc, required=True, choices=tuple(choices))


_SECTION_LIST = [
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
                choices=("gaussian", "mixture", "uniform"),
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
                "dynamics",
                "variant",
                "How the robots move; default {kind: single-integrator} (the paper's).",
                ref="dynamics",
                choices=("single-integrator", "unicycle"),
            ),
            Key("controller", "section", "The coverage controller.", ref="controller"),
            Key("filter", "section", "The safety filter (barrier functions).", ref="filter"),
            Key("simulation", "section", "How to run the simulation.", ref="simulation"),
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
                "A GeoJSON FeatureCollection (.geojson, .json) or a WKT geometry (.wkt), "
                "relative to the scenario file.",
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
                "relative to the scenario file; row 0 is the top.",
                required=True,
            ),
            Key("colors", "colors", "PNG: terrain name -> colour '#rrggbb'."),
            Key("values", "labels", ".npy: terrain name -> integer value."),
            Key("extent", "section", "Where the image lies (default: the arena).", ref="arena"),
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
        "dynamics.single-integrator",
        "dynamics (kind: single-integrator)",
        "dp/dt = u, the paper's model.",
        (_kind_key(("single-integrator",), "'single-integrator'."),),
    ),
    Section(
        "dynamics.unicycle",
        "dynamics (kind: unicycle)",
        "Differential-drive robots (x, y, theta), steered by a look-ahead point; the filter "
        "keeps that point lookahead + body_radius inside its terrain and the walls.",
        (
            _kind_key(("unicycle",), "'unicycle'."),
            Key(
                "lookahead",
                "number",
                "Look-ahead (projection) distance.",
                "m",
                default=_UNICYCLE.lookahead,
                positive=True,
                maximum=1.0,
            ),
            Key(
                "body_radius",
                "number",
                "Radius of the robot's body.",
                "m",
                default=_UNICYCLE.body_radius,
                positive=True,
                maximum=1.0,
            ),
            Key(
                "max_linear",
                "number",
                "Largest linear speed.",
                "m/s",
                default=_UNICYCLE.max_linear,
                positive=True,
            ),
            Key(
                "max_angular",
                "number",
                "Largest angular speed.",
                "rad/s",
                default=_UNICYCLE.max_angular,
                positive=True,
            ),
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
            Key(
                "covariance",
                "matrix",
                "Covariance, as for a Gaussian density.",
                "m^2",
                required=True,
                maximum=MAX_COVARIANCE,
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
    Section(
        "controller",
        "controller",
        "The coverage controller u_i = -k (p_i - c_i) (paper, eq. 3).",
        (Key("gain", "number", "The gain k.", "1/s", default=1.0, positive=True),),
    ),
    Section(
        "filter",
        "filter",
        "The safety filter (paper, eq. 4).",
        (
            Key(
                "alpha",
                "variant",
                "The class-K function of the barrier condition dh/dt >= -alpha(h); "
                "default {kind: cubic, coefficient: 100}.",
                ref="alpha",
                choices=("cubic", "linear"),
            ),
            Key(
                "speed_limit",
                "number",
                "Largest robot speed, imposed inside the filter.",
                "m/s",
                default=_FILTER.speed_limit,
                positive=True,
            ),
            Key(
                "combine",
                "choice",
                "'each': one constraint per terrain inequality; 'min': the paper's min over them.",
                default=_FILTER.combine,
                choices=("each", "min"),
            ),
            Key("walls", "boolean", "The arena walls are barriers too.", default=_FILTER.walls),
            Key(
                "on_infeasible",
                "choice",
                "When the filter has no solution: 'hold' the robot still, or 'raise' an error.",
                default=_FILTER.on_infeasible,
                choices=("hold", "raise"),
            ),
            Key(
                "collisions",
                "boolean",
                "Pairwise collision barriers between robots (one coupled QP per cluster).",
                default=_FILTER.collisions,
            ),
            Key(
                "safety_distance",
                "number",
                "Closest two robots may come (the Robotarium's 0.17 m).",
                "m",
                default=_FILTER.safety_distance,
                minimum=0.0,
                maximum=10.0,
            ),
            Key(
                "margin",
                "number",
                "Keep robots this far inside their terrain and the walls (unicycles: at least "
                "lookahead + body_radius, raised to that automatically).",
                "m",
                default=_FILTER.margin,
                minimum=0.0,
                maximum=1.0,
            ),
            Key(
                "terrain_barriers",
                "choice",
                "'auto': the terrain's inequalities where it has them, else synthesised from "
                "its polygon; 'synthesised': always synthesised.",
                default=_FILTER.terrain_barriers,
                choices=("auto", "synthesised"),
            ),
            Key(
                "smoothing",
                "number",
                "Smoothing of synthesised barriers (default max(2 speed_limit dt, 10 mm)).",
                "m",
                minimum=0.0,
                maximum=1.0,
            ),
            Key(
                "enabled",
                "boolean",
                "false passes the coverage input through (only scaled to the speed limit).",
                default=_FILTER.enabled,
            ),
        ),
    ),
    Section(
        "alpha.cubic",
        "filter.alpha (kind: cubic)",
        "alpha(h) = coefficient * h^3 (the paper's choice).",
        (
            _kind_key(("cubic",), "'cubic'."),
            Key(
                "coefficient",
                "number",
                "The coefficient.",
                "1/(s h^2)",
                default=100.0,
                positive=True,
            ),
        ),
    ),
    Section(
        "alpha.linear",
        "filter.alpha (kind: linear)",
        "alpha(h) = gamma * h.",
        (
            _kind_key(("linear",), "'linear'."),
            Key("gamma", "number", "The slope.", "1/s", default=1.0, positive=True),
        ),
    ),
    Section(
        "simulation",
        "simulation",
        "How to run.",
        (
            Key("dt", "number", "Time step.", "s", default=_SIM.dt, positive=True),
            Key(
                "steps",
                "integer",
                "Most steps to run.",
                "steps",
                default=_SIM.steps,
                minimum=0,
                maximum=LIMITS["steps"],
            ),
            Key(
                "tolerance",
                "number",
                "Converged when every robot is this close to its cell's centroid.",
                "m",
                default=_SIM.tolerance,
                minimum=0.0,
            ),
            Key(
                "partition",
                "choice",
                "Cell definition that drives the robots.",
                default=_SIM.definition,
                choices=("capable", "paper"),
            ),
            Key(
                "backend",
                "choice",
                "Geometry backend of the partition.",
                default=_SIM.backend,
                choices=("exact", "grid"),
            ),
            Key(
                "record_both",
                "boolean",
                "Also record the other cell definition's cost.",
                default=_SIM.record_both,
            ),
            Key(
                "grid",
                "shape",
                f"Raster cells [nx, ny] of the grid backend (at most {LIMITS['grid_cells']} "
                "in all).",
                "cells",
                default=list(DEFAULT_SHAPE),
                minimum=1,
                maximum=100_000,
            ),
            Key(
                "max_edge",
                "number",
                "Longest sub-edge of the exact backend's boundary quadrature (default: "
                "automatic, from the density's length scale); at least "
                f"{MIN_MAX_EDGE_RATIO:g} times the arena's longer side.",
                "m",
                positive=True,
            ),
            Key(
                "order",
                "integer",
                "Gauss-Legendre points per sub-edge of the exact backend.",
                default=_SIM.order,
                minimum=1,
                maximum=64,
            ),
        ),
    ),
]

#: Every section of a scenario file by name (``"simulation"``, ``"density.gaussian"``...).
SECTIONS: dict[str, Section] = {s.name: s for s in _SECTION_LIST}


# --- the validated scenario ----------------------------------------------------------------


@dataclass(frozen=True)
class RobotSpec:
    """One robot of the team: its species, start position (m) and optional own gain (1/s).

    Raises
    ------
    ScenarioError
        An empty species name, a position that is not two finite numbers, or a gain that is
        not a positive finite number.
    """

    species: str
    position: tuple[float, float]
    gain: float | None = None
    heading: float | None = None
    #: Where the robot was given (``team.csv:4``), for error messages; not part of its value.
    where: str | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.species, str) or not self.species:
            raise ScenarioError(f"a robot needs a species name, got {self.species!r}", self.where)
        try:
            x, y = (float(v) for v in self.position)
        except (TypeError, ValueError):
            raise ScenarioError(
                f"a robot's position must be two numbers, got {self.position!r}", self.where
            ) from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ScenarioError(f"a robot's position must be finite, got ({x}, {y})", self.where)
        object.__setattr__(self, "position", (x, y))
        if self.gain is not None:
            g = self.gain
            if isinstance(g, bool) or not isinstance(g, int | float) or not 0 < g < math.inf:
                raise ScenarioError(
                    f"a robot's gain must be a positive finite number, got {g!r}", self.where
                )
            object.__setattr__(self, "gain", float(g))
        if self.heading is not None:
            h = self.heading
            if isinstance(h, bool) or not isinstance(h, int | float) or not math.isfinite(h):
                raise ScenarioError(f"a robot's heading must be a finite number, got {h!r}")
            object.__setattr__(self, "heading", float(h))


@dataclass(frozen=True, eq=False)
class Scenario:
    """A validated scenario. ``world`` and ``team`` are built (and checked) on first use.

    Build it with :func:`parse_scenario` (or :func:`terracover.scenario.load.load_scenario`),
    which checks every value; the constructor itself only checks the team and the gain.
    """

    name: str
    description: str
    arena: Arena
    tolerance: float
    resolution: int
    terrains: tuple[TerrainSpec, ...]
    species: tuple[Species, ...]
    density: Density
    team: tuple[RobotSpec, ...]
    gain: float
    filter: FilterConfig
    simulation: SimulationConfig
    source: str = "<scenario>"
    located: Located | None = field(default=None, repr=False)
    #: Whether the team is the one of ``located`` (so that its key paths have line numbers).
    team_located: bool = field(default=True, repr=False)
    dynamics: SingleIntegrator | Unicycle = field(default_factory=SingleIntegrator)
    #: Where map terrains came from, as scenario data: ``{"raster": {...}}`` or
    #: ``{"map": {terrain: {...}}}`` (for :meth:`to_data`).
    sources: dict[str, Any] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if not self.team:
            raise ScenarioError("the team is empty", self.source)
        if len(self.team) > LIMITS["robots"]:
            raise ScenarioError(
                f"at most {LIMITS['robots']} robots, found {len(self.team)}", self.source
            )
        if not all(isinstance(r, RobotSpec) for r in self.team):
            raise ScenarioError("the team must be RobotSpec objects", self.source)
        g = self.gain
        if isinstance(g, bool) or not isinstance(g, int | float) or not 0 < g < math.inf:
            raise ScenarioError(f"controller.gain must be positive and finite, got {g!r}")

    @cached_property
    def world(self) -> World:
        """The world, built and checked (terrains tile the arena, each with some area).

        Raises
        ------
        ScenarioError
            Located at the terrain (or region) at fault.
        """
        try:
            # Tracing boundaries near singular points (a zero gradient, x/y at y = 0) overflows
            # harmlessly (such Newton steps are dropped); no floating-point warning may reach a
            # user's terminal, whose stderr holds one line per error.
            with np.errstate(all="ignore"):
                self._check_boundary_curves()
                return build_world(
                    self.terrains,
                    self.species,
                    self.density,
                    self.arena,
                    tolerance=self.tolerance,
                    resolution=self.resolution,
                )
        except TerrainError as exc:
            raise self._error(_terrain_path(str(exc), self.terrains), str(exc)) from None

    @property
    def species_of_team(self) -> tuple[str, ...]:
        return tuple(r.species for r in self.team)

    @property
    def positions(self) -> NDArray[np.float64]:
        """``(n, 2)`` start positions (m)."""
        return np.array([r.position for r in self.team], dtype=float).reshape(-1, 2)

    @property
    def headings(self) -> NDArray[np.float64]:
        """``(n,)`` start headings (rad) of unicycles (0 where none is given)."""
        return np.array([r.heading or 0.0 for r in self.team], dtype=float)

    @property
    def gains(self) -> NDArray[np.float64]:
        """``(n,)`` controller gains (1/s): each robot's own, else ``controller.gain``."""
        return np.array([self.gain if r.gain is None else r.gain for r in self.team], dtype=float)

    def locate_team(self) -> NDArray[np.intp]:
        """Each robot's accessible domain; errors name the robot's entry in the file.

        Raises
        ------
        ScenarioError
            A robot outside the arena or on a terrain its species cannot use.
        """
        try:
            return self.world.locate(self.species_of_team, self.positions)
        except PlacementError as exc:
            raise self.robot_error(exc) from None

    def robot_error(self, exc: PlacementError) -> ScenarioError:
        """A placement error located at the robot's entry (file line, or team CSV line)."""
        if exc.robot is not None and self.team[exc.robot].where is not None:
            return ScenarioError(str(exc), where=self.team[exc.robot].where)
        path: Path = ("team", exc.robot, "position") if exc.robot is not None else ("team",)
        return self._error(path, str(exc))

    def with_team(self, team: Sequence[RobotSpec]) -> Scenario:
        """The same scenario with another team (e.g. from a team CSV); the world is shared.

        Raises
        ------
        ScenarioError
            An empty or too large team, an unknown species or two robots on top of each other.
        """
        team = tuple(team)
        if not team:
            raise ScenarioError("the team is empty")
        if len(team) > LIMITS["robots"]:
            raise ScenarioError(f"at most {LIMITS['robots']} robots, found {len(team)}")
        known = [s.name for s in self.species]
        for i, robot in enumerate(team):
            if not isinstance(robot, RobotSpec):
                raise ScenarioError(f"robot {i} must be a RobotSpec, got {type(robot).__name__}")
            if robot.species not in known:
                raise ScenarioError(
                    f"robot {i} has unknown species {robot.species!r} (species: "
                    f"{', '.join(known)}){_hint(robot.species, known)}",
                    where=robot.where,
                )
        check_separation(
            np.array([r.position for r in team]),
            lambda i, j, d: ScenarioError(
                f"robot {j} is on top of robot {i} ({d:.3g} m apart; robots must be at least "
                f"{MIN_SEPARATION:g} m apart)",
                where=team[j].where,
            ),
        )
        new = dataclasses.replace(self, team=team, team_located=False)
        if "world" in self.__dict__:
            new.__dict__["world"] = self.__dict__["world"]
        return new

    def _error(self, path: Path, message: str) -> ScenarioError:
        if self.located is not None and (self.team_located or path[:1] != ("team",)):
            return self.located.error(path, message)
        return ScenarioError(message, where=f"{self.source}: {path_text(path)}")

    def _check_boundary_curves(self) -> None:
        """Refuse terrains whose boundaries have too many pieces, before tracing them."""
        import contourpy

        a = self.arena
        h = max(a.width, a.height) / self.resolution
        xs = np.arange(a.xmin - 2 * h, a.xmax + 2.5 * h, h)
        ys = np.arange(a.ymin - 2 * h, a.ymax + 2.5 * h, h)
        gx, gy = np.meshgrid(xs, ys)
        points = np.column_stack([gx.ravel(), gy.ravel()])
        total = 0
        for i, t in enumerate(self.terrains):
            for j, region in enumerate(t.regions):
                for k, ineq in enumerate(region):
                    z = ineq.value(points).reshape(gx.shape)
                    if not (np.any(z < 0) and np.any(z >= 0)):
                        continue
                    gen = contourpy.contour_generator(xs, ys, z, line_type="ChunkCombinedOffset")
                    lines: Any = gen.lines(0.0)  # ([points], [offsets]): one chunk
                    offsets: list[Any] = list(lines[1])
                    total += sum(len(o) - 1 for o in offsets if o is not None)
                    if total > LIMITS["boundary_curves"]:
                        raise self._error(
                            ("terrains", i, "regions", j, k),
                            f"the terrain boundaries have more than "
                            f"{LIMITS['boundary_curves']} pieces on the geometry grid (found "
                            f"{total} so far); expected fewer, larger regions",
                        )

    def _terrain_data(self) -> dict[str, Any]:
        if "raster" in self.sources:
            return {"raster": self.sources["raster"]}
        maps = self.sources.get("map", {})
        out = []
        for t in self.terrains:
            if t.rest:
                out.append({"name": t.name, "rest": True})
            elif t.name in maps:
                out.append({"name": t.name, "map": maps[t.name]})
            else:
                out.append({"name": t.name, "regions": [[q.text for q in r] for r in t.regions]})
        return {"terrains": out}

    def to_data(self) -> dict[str, Any]:
        """Plain data that :func:`parse_scenario` turns back into an equal scenario."""
        return {
            "name": self.name,
            "description": self.description,
            "arena": {k: getattr(self.arena, k) for k in ("xmin", "xmax", "ymin", "ymax")},
            "geometry": {"tolerance": self.tolerance, "resolution": self.resolution},
            **self._terrain_data(),
            "species": {s.name: {"terrains": list(s.terrains)} for s in self.species},
            "density": density_to_data(self.density),
            "team": [
                {"species": r.species, "position": list(r.position)}
                | ({} if r.gain is None else {"gain": r.gain})
                | ({} if r.heading is None else {"heading": r.heading})
                for r in self.team
            ],
            "dynamics": dynamics_to_data(self.dynamics),
            "controller": {"gain": self.gain},
            "filter": {
                "alpha": alpha_to_data(self.filter.alpha),
                "speed_limit": self.filter.speed_limit,
                "combine": self.filter.combine,
                "walls": self.filter.walls,
                "on_infeasible": self.filter.on_infeasible,
                "collisions": self.filter.collisions,
                "safety_distance": self.filter.safety_distance,
                "margin": self.filter.margin,
                "terrain_barriers": self.filter.terrain_barriers,
                "enabled": self.filter.enabled,
            }
            | ({} if self.filter.smoothing is None else {"smoothing": self.filter.smoothing}),
            "simulation": simulation_to_data(self.simulation),
        }


def dynamics_to_data(d: SingleIntegrator | Unicycle) -> dict[str, Any]:
    """Dynamics as scenario data."""
    if isinstance(d, Unicycle):
        return {
            "kind": "unicycle",
            "lookahead": d.lookahead,
            "body_radius": d.body_radius,
            "max_linear": d.max_linear,
            "max_angular": d.max_angular,
        }
    return {"kind": "single-integrator"}


def _terrain_path(message: str, terrains: Sequence[TerrainSpec]) -> Path:
    """The key path a :class:`TerrainError` of :func:`build_world` is about."""
    names = [t.name for t in terrains]
    m = re.match(r"terrain '([^']+)', region (\d+) ", message)
    if m and m[1] in names:
        return ("terrains", names.index(m[1]), "regions", int(m[2]))
    m = re.match(r"terrains '([^']+)' and '([^']+)' overlap", message)
    if m and m[2] in names:
        return ("terrains", names.index(m[2]))
    m = re.match(r"terrain '([^']+)' \('the rest'\)", message)
    if m and m[1] in names:
        return ("terrains", names.index(m[1]), "rest")
    return ("terrains",)


# --- conversion back to data ------------------------------------------------------------


def density_to_data(d: Density) -> dict[str, Any]:
    """A density as scenario data (Gaussian, mixture or uniform)."""
    if isinstance(d, Gaussian):
        return {"kind": "gaussian", "mean": d.mean.tolist(), "covariance": d.covariance.tolist()}
    if isinstance(d, GaussianMixture):
        return {
            "kind": "mixture",
            "components": [
                {"weight": float(w), "mean": g.mean.tolist(), "covariance": g.covariance.tolist()}
                for w, g in zip(d.weights, d.components, strict=True)
            ],
        }
    if isinstance(d, Uniform):
        return {"kind": "uniform", "value": d.value}
    raise ScenarioError(f"density {d!r} cannot be written to a scenario file")


def alpha_to_data(a: Alpha) -> dict[str, Any]:
    """The filter's class-K function as scenario data."""
    if isinstance(a, Cubic):
        return {"kind": "cubic", "coefficient": a.coefficient}
    if isinstance(a, Linear):
        return {"kind": "linear", "gamma": a.gamma}
    raise ScenarioError(f"alpha {a!r} cannot be written to a scenario file")


def simulation_to_data(s: SimulationConfig) -> dict[str, Any]:
    """The simulation settings as scenario data."""
    out: dict[str, Any] = {
        "dt": s.dt,
        "steps": s.steps,
        "tolerance": s.tolerance,
        "partition": s.definition,
        "backend": s.backend,
        "record_both": s.record_both,
        "grid": [int(v) for v in s.grid_shape],
    }
    if s.max_edge is not None:
        out["max_edge"] = s.max_edge
    out["order"] = s.order
    return out


# --- reading ------------------------------------------------------------------------------


def _hint(word: str, options: Sequence[str]) -> str:
    hint = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    return f"; did you mean {hint[0]!r}?" if hint else ""


def describe_value(value: Any) -> str:
    """What a value is, for "found ..." in error messages (also used by study files)."""
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"a boolean ({str(value).lower()})"
    if isinstance(value, int | float):
        return f"a number ({_show(value)})"
    if isinstance(value, str):
        return f"a string ({value[:40]!r})"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "a mapping"
    return type(value).__name__


def _show(value: Any) -> str:
    """A number as YAML would write it (``.nan``, ``.inf``), shortened if huge."""
    if isinstance(value, float) and not math.isfinite(value):
        return ".nan" if math.isnan(value) else (".inf" if value > 0 else "-.inf")
    text = repr(value)
    return text if len(text) <= 24 else f"{text[:12]}...({len(text)} digits)"


def _bounds(key: Key) -> str:
    low, high = key.minimum, key.maximum
    if low is not None and high is not None and not key.exclusive_minimum:
        return f"from {low:g} to {high:g}"
    parts = []
    if low is not None:
        parts.append(f"{'>' if key.exclusive_minimum else '>='} {low:g}")
    if high is not None:
        parts.append(f"<= {high:g}")
    return " and ".join(parts)


class _Reader:
    """Typed access to located data; every failure names the key path and its line."""

    def __init__(self, located: Located) -> None:
        self.loc = located

    def fail(self, path: Path, message: str, *, key: bool = False) -> ScenarioError:
        return self.loc.error(path, message, key=key)

    # -- mappings
    def mapping(self, path: Path, value: Any) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(path, f"expected a mapping (key: value), found {describe_value(value)}")
        return value

    def table(self, path: Path, value: Any, section: str) -> dict[str, Any]:
        """The mapping at ``path``, checked against the keys of ``section``."""
        spec = SECTIONS[section]
        t = self.mapping(path, value)
        for key in t:
            if key not in spec.allowed:
                raise self.fail(
                    (*path, key),
                    f"unknown key {key!r} (allowed: {', '.join(spec.allowed)})"
                    f"{_hint(key, spec.allowed)}",
                    key=True,
                )
        for key in spec.required:
            if key not in t:
                raise self.fail(path, f"missing required key {key!r}")
        return t

    def value(self, path: Path, section: str, t: dict[str, Any], name: str) -> Any:
        """The scalar ``name`` of the mapping ``t`` at ``path`` (or its default), checked."""
        key = SECTIONS[section].key(name)
        if name not in t:
            return key.default
        raw = t[name]
        p: Path = (*path, name)
        kind = key.kind
        if kind == "number":
            return self.number(p, raw, key)
        if kind == "integer":
            return self.integer(p, raw, key)
        if kind == "boolean":
            return self.boolean(p, raw)
        if kind == "choice":
            return self.choice(p, raw, key.choices)
        if kind == "name":
            return self.name(p, raw)
        if kind == "label":
            return self.label(p, raw)
        if kind == "string":
            return self.string(p, raw)
        raise KeyError(f"{section}.{name} is not a scalar")  # a bug of SECTIONS, not of input

    # -- scalars
    def number(self, path: Path, value: Any, key: Key | None = None) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            extra = ""
            if isinstance(value, str):
                try:
                    float(value)
                    extra = "; write it without quotes"
                except ValueError:
                    pass
            raise self.fail(path, f"expected a number, found {describe_value(value)}{extra}")
        try:
            x = float(value)
        except OverflowError:
            raise self.fail(path, f"expected a number, found {_show(value)} (too large)") from None
        if not math.isfinite(x):
            raise self.fail(path, f"expected a finite number, found {_show(value)}")
        if key is not None:
            low, high = key.minimum, key.maximum
            if (low is not None and (x <= low if key.exclusive_minimum else x < low)) or (
                high is not None and x > high
            ):
                raise self.fail(path, f"expected a number {_bounds(key)}, found {_show(value)}")
        return x

    def integer(self, path: Path, value: Any, key: Key) -> int:
        low, high = int(key.minimum or 0), int(key.maximum or 0)
        expected = f"expected an integer from {low} to {high}"
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(path, f"{expected}, found {describe_value(value)}")
        ok = isinstance(value, int) or (math.isfinite(value) and float(value).is_integer())
        if not ok or not low <= value <= high:
            raise self.fail(path, f"{expected}, found {_show(value)}")
        return int(value)

    def string(self, path: Path, value: Any, what: str = "a string") -> str:
        if not isinstance(value, str):
            raise self.fail(path, f"expected {what}, found {describe_value(value)}")
        return value

    def choice(self, path: Path, value: Any, choices: Sequence[str]) -> str:
        expected = f"expected one of {', '.join(choices)}"
        if not isinstance(value, str):
            raise self.fail(path, f"{expected}, found {describe_value(value)}")
        if value not in choices:
            raise self.fail(path, f"{expected}, found {value[:40]!r}{_hint(value, choices)}")
        return value

    def name(self, path: Path, value: Any) -> str:
        expected = (
            "expected a name (1-64 letters, digits, '_' or '-', starting with a letter or '_')"
        )
        if not isinstance(value, str):
            raise self.fail(path, f"{expected}, found {describe_value(value)}")
        if not _NAME.fullmatch(value):
            raise self.fail(path, f"{expected}, found {value[:70]!r}")
        return value

    def label(self, path: Path, value: Any) -> str:
        expected = (
            "expected a name of 1-64 characters, without control characters or spaces at the ends"
        )
        s = self.string(path, value)
        if not _LABEL.fullmatch(s):
            raise self.fail(path, f"{expected}, found {s[:70]!r}")
        return s

    def boolean(self, path: Path, value: Any) -> bool:
        if not isinstance(value, bool):
            raise self.fail(path, f"expected true or false, found {describe_value(value)}")
        return value

    # -- lists
    def sequence(
        self, path: Path, value: Any, *, min_len: int = 0, max_len: int, what: str = "a list"
    ) -> list[Any]:
        if not isinstance(value, list):
            raise self.fail(path, f"expected {what}, found {describe_value(value)}")
        if len(value) < min_len:
            raise self.fail(
                path,
                f"expected at least {min_len} entr{'y' if min_len == 1 else 'ies'}, found "
                f"{len(value)}",
            )
        if len(value) > max_len:
            raise self.fail(path, f"expected at most {max_len} entries, found {len(value)}")
        return value

    def point(self, path: Path, value: Any, limit: float | None = None) -> tuple[float, float]:
        what = "a point [x, y] of two numbers"
        if not isinstance(value, list) or len(value) != 2:
            raise self.fail(path, f"expected {what}, found {describe_value(value)}")
        x, y = (self._entry((*path, i), v, limit) for i, v in enumerate(value))
        return (x, y)

    def matrix(self, path: Path, value: Any, limit: float | None = None) -> list[list[float]]:
        what = "a 2 x 2 matrix [[a, b], [c, d]]"
        if not isinstance(value, list) or len(value) != 2:
            raise self.fail(path, f"expected {what}, found {describe_value(value)}")
        rows = []
        for i, row in enumerate(value):
            if not isinstance(row, list) or len(row) != 2:
                raise self.fail(
                    (*path, i), f"expected a row [a, b] of {what}, found {describe_value(row)}"
                )
            rows.append([self._entry((*path, i, j), v, limit) for j, v in enumerate(row)])
        return rows

    def _entry(self, path: Path, value: Any, limit: float | None) -> float:
        x = self.number(path, value)
        if limit is not None and abs(x) > limit:
            raise self.fail(path, f"expected a number from {-limit:g} to {limit:g}, found {x!r}")
        return x


def parse_scenario(located: Located, base: FsPath | None = None) -> Scenario:
    """Validate located data (from :func:`terracover.scenario.yamlsource.load_yaml`).

    ``base`` is the folder that map files are relative to (the scenario file's folder); map
    terrains are refused without it.

    Raises
    ------
    ScenarioError
        The first problem found, with its location.
    """
    r = _Reader(located)
    top = r.table((), located.data, "scenario")
    name = r.value((), "scenario", top, "name")
    description = r.value((), "scenario", top, "description")
    longest = SECTIONS["scenario"].key("description").max_items or 0
    if len(description) > longest:
        raise r.fail(
            ("description",), f"expected at most {longest} characters, found {len(description)}"
        )
    arena = _arena(r, top.get("arena", {}))
    tolerance, resolution = _geometry(r, top.get("geometry", {}), arena)
    sources: dict[str, Any] = {}
    if "raster" in top and "terrains" in top:
        raise r.fail(("raster",), "expected either 'terrains' or 'raster', found both")
    if "raster" in top:
        terrains = _raster(r, top["raster"], arena, base, sources)
    elif "terrains" in top:
        terrains = _terrains(r, top["terrains"], base, sources)
    else:
        raise r.fail((), "missing required key 'terrains' (or 'raster')")
    species = _species(r, top["species"], [t.name for t in terrains])
    density = _density(r, ("density",), top["density"], arena)
    controller = r.table(("controller",), top.get("controller", {}), "controller")
    gain = r.value(("controller",), "controller", controller, "gain")
    team = _team(r, top["team"], [s.name for s in species])
    filt = _filter(r, top.get("filter", {}))
    sim = _simulation(r, top.get("simulation", {}), arena)
    dynamics = _dynamics(r, top.get("dynamics", {"kind": "single-integrator"}))
    return Scenario(
        name,
        description,
        arena,
        tolerance,
        resolution,
        terrains,
        species,
        density,
        team,
        gain,
        filt,
        sim,
        located.source,
        located,
        dynamics=dynamics,
        sources=sources,
    )


def _longer_side(arena: Arena) -> float:
    return max(arena.width, arena.height)


def _arena(r: _Reader, value: Any) -> Arena:
    p: Path = ("arena",)
    t = r.table(p, value, "arena")
    v = {k: r.value(p, "arena", t, k) for k in ("xmin", "xmax", "ymin", "ymax")}
    for low, high in (("xmin", "xmax"), ("ymin", "ymax")):
        if not v[high] - v[low] >= MIN_ARENA_SIDE:
            raise r.fail(
                (*p, high),
                f"expected {high} >= {low} + {MIN_ARENA_SIDE:g} (an arena side at least "
                f"{MIN_ARENA_SIDE:g} m long), found {high} {v[high]!r} and {low} {v[low]!r}",
            )
    return Arena(**v)


def _geometry(r: _Reader, value: Any, arena: Arena) -> tuple[float, int]:
    p: Path = ("geometry",)
    t = r.table(p, value, "geometry")
    smallest = MIN_TOLERANCE_RATIO * _longer_side(arena)
    tol = r.value(p, "geometry", t, "tolerance")
    if "tolerance" not in t:
        tol = max(tol, smallest)
    elif tol < smallest:
        raise r.fail(
            (*p, "tolerance"),
            f"expected at least {MIN_TOLERANCE_RATIO:g} times the arena's longer side "
            f"({smallest:.3g} m), found {tol!r}",
        )
    return tol, r.value(p, "geometry", t, "resolution")


def _inequality(r: _Reader, path: Path, value: Any) -> Inequality:
    text = r.string(path, value, "an inequality such as 'x >= 0' (a string)")
    try:
        return parse_inequality(text)
    except ExpressionError as exc:
        raise r.fail(path, f"invalid inequality: {exc}") from None


def _map_file(r: _Reader, path: Path, value: Any, base: FsPath | None) -> FsPath:
    text = r.string(path, value, "a file name")
    if base is None:
        raise r.fail(path, "map files need a scenario file to be relative to; load it from a file")
    return base / text


def _map_terrain(
    r: _Reader, p: Path, name: str, value: Any, base: FsPath | None, sources: dict[str, Any]
) -> TerrainSpec:
    from terracover.io.maps import read_vector_map

    mp: Path = (*p, "map")
    t = r.table(mp, value, "map")
    file = _map_file(r, (*mp, "file"), t["file"], base)
    feature = r.value(mp, "map", t, "feature")
    try:
        maps = read_vector_map(file)
    except ScenarioError as exc:
        raise r.fail(
            (*mp, "file"), exc.message + (f" ({exc.where})" if exc.where else "")
        ) from None
    key = "" if "" in maps else (feature if feature is not None else name)
    if key not in maps:
        found = ", ".join(sorted(maps)) or "none"
        raise r.fail(
            (*mp, "feature"), f"expected features of terrain {key!r} in {file.name}, found: {found}"
        )
    sources.setdefault("map", {})[name] = dict(t)
    try:
        return TerrainSpec(name, geometry=maps[key])
    except TerrainError as exc:
        raise r.fail(mp, str(exc)) from None


def _raster(
    r: _Reader, value: Any, arena: Arena, base: FsPath | None, sources: dict[str, Any]
) -> tuple[TerrainSpec, ...]:
    from terracover.io.maps import load_label_image, raster_terrains

    p: Path = ("raster",)
    t = r.table(p, value, "raster")
    file = _map_file(r, (*p, "file"), t["file"], base)
    colors = values = None
    if "colors" in t:
        colors = {
            r.name((*p, "colors", k), k): r.string((*p, "colors", k), v, "a colour '#rrggbb'")
            for k, v in r.mapping((*p, "colors"), t["colors"]).items()
        }
    if "values" in t:
        values = {
            r.name((*p, "values", k), k): r.integer(
                (*p, "values", k), v, Key("v", "integer", "", minimum=-(2**31), maximum=2**31)
            )
            for k, v in r.mapping((*p, "values"), t["values"]).items()
        }
    extent = arena
    if "extent" in t:
        e = r.table((*p, "extent"), t["extent"], "arena")
        vals = {
            k: r.number((*p, "extent", k), e.get(k, getattr(arena, k)))
            for k in ("xmin", "xmax", "ymin", "ymax")
        }
        try:
            extent = Arena(**vals)
        except ScenarioError as exc:
            raise r.fail((*p, "extent"), exc.message) from None
    connectivity = r.value(p, "raster", t, "connectivity")
    if connectivity not in (4, 8):
        raise r.fail((*p, "connectivity"), f"expected 4 or 8, found {connectivity}")
    try:
        labels, names = load_label_image(file, colors=colors, values=values)
        specs = raster_terrains(labels, names, extent, connectivity=connectivity, source=str(file))
    except ScenarioError as exc:
        raise r.fail((*p, "file"), exc.message) from None
    sources["raster"] = dict(t)
    return tuple(specs)


def _dynamics(r: _Reader, value: Any) -> SingleIntegrator | Unicycle:
    p: Path = ("dynamics",)
    d = r.mapping(p, value)
    kinds = SECTIONS["scenario"].key("dynamics").choices
    if "kind" not in d:
        raise r.fail(p, f"missing required key 'kind' (one of {', '.join(kinds)})")
    kind = r.choice((*p, "kind"), d["kind"], kinds)
    section = f"dynamics.{kind}"
    r.table(p, d, section)
    if kind == "single-integrator":
        return SingleIntegrator()
    return Unicycle(
        **{k: r.value(p, section, d, k) for k in SECTIONS[section].allowed if k != "kind"}
    )


def _terrains(
    r: _Reader, value: Any, base: FsPath | None = None, sources: dict[str, Any] | None = None
) -> tuple[TerrainSpec, ...]:
    sources = sources if sources is not None else {}
    items = r.sequence(("terrains",), value, min_len=1, max_len=LIMITS["terrains"])
    out = []
    n_regions = n_inequalities = 0
    for i, item in enumerate(items):
        p: Path = ("terrains", i)
        t = r.table(p, item, "terrain")
        name = r.value(p, "terrain", t, "name")
        rest = r.value(p, "terrain", t, "rest")
        if "map" in t:
            if rest or "regions" in t:
                raise r.fail(
                    (*p, "map"),
                    f"expected one of 'regions', 'rest: true' or 'map' in terrain {name!r}, "
                    "found more",
                )
            out.append(_map_terrain(r, p, name, t["map"], base, sources))
            continue
        if rest and "regions" in t:
            raise r.fail(
                (*p, "regions"),
                f"expected either 'regions' or 'rest: true', found both in terrain {name!r}",
            )
        if not rest and "regions" not in t:
            raise r.fail(p, f"missing required key 'regions' (or 'rest: true') in terrain {name!r}")
        regions: list[tuple[Inequality, ...]] = []
        if not rest:
            regs = r.sequence(
                (*p, "regions"),
                t["regions"],
                min_len=1,
                max_len=LIMITS["regions"],
                what="a list of regions",
            )
            n_regions += len(regs)
            if n_regions > LIMITS["regions"]:
                raise r.fail(
                    (*p, "regions"),
                    f"expected at most {LIMITS['regions']} regions in all terrains, found "
                    f"{n_regions} so far",
                )
            for j, reg in enumerate(regs):
                rp: Path = (*p, "regions", j)
                if isinstance(reg, str):
                    reg = [reg]  # a region of one inequality may be written as a bare string
                ineqs = r.sequence(
                    rp,
                    reg,
                    min_len=1,
                    max_len=LIMITS["inequalities"],
                    what="a region (a list of inequalities, or one inequality)",
                )
                n_inequalities += len(ineqs)
                if n_inequalities > LIMITS["inequalities_total"]:
                    raise r.fail(
                        rp,
                        f"expected at most {LIMITS['inequalities_total']} inequalities in all "
                        f"terrains, found {n_inequalities} so far",
                    )
                regions.append(tuple(_inequality(r, (*rp, k), q) for k, q in enumerate(ineqs)))
        out.append(TerrainSpec(name, tuple(regions), rest))
    names = [t.name for t in out]
    for i, n in enumerate(names):
        if n in names[:i]:
            raise r.fail(
                ("terrains", i, "name"),
                f"expected a new terrain name, found {n!r} (terrains[{names.index(n)}] has it)",
            )
    rests = [k for k, t in enumerate(out) if t.rest]
    if len(rests) > 1:
        raise r.fail(
            ("terrains", rests[1], "rest"),
            f"expected one terrain with 'rest: true' at most, found another (terrains"
            f"[{rests[0]}] is the rest of the arena)",
        )
    return tuple(out)


def _species(r: _Reader, value: Any, terrains: list[str]) -> tuple[Species, ...]:
    t = r.mapping(("species",), value)
    if not t:
        raise r.fail(("species",), "expected at least 1 species, found none")
    if len(t) > LIMITS["species"]:
        raise r.fail(("species",), f"expected at most {LIMITS['species']} species, found {len(t)}")
    out = []
    for name, spec in t.items():
        p: Path = ("species", name)
        if not _NAME.fullmatch(name):
            r.name(p, name)
        s = r.table(p, spec, "species")
        key = SECTIONS["species"].key("terrains")
        ts = r.sequence(
            (*p, "terrains"),
            s["terrains"],
            min_len=key.min_items,
            max_len=key.max_items or 0,
            what="a list of terrain names",
        )
        names: list[str] = []
        for k, tn in enumerate(ts):
            tp: Path = (*p, "terrains", k)
            tn = r.string(tp, tn, "a terrain name")
            if tn not in terrains:
                raise r.fail(
                    tp,
                    f"expected one of the terrains ({', '.join(terrains)}), found {tn[:40]!r}"
                    f"{_hint(tn, terrains)}",
                )
            if tn in names:
                raise r.fail(tp, f"expected each terrain once, found {tn!r} twice")
            names.append(tn)
        out.append(Species(name, tuple(names)))
    return tuple(out)


def _gaussian(r: _Reader, path: Path, t: dict[str, Any], arena: Arena) -> Gaussian:
    mean = r.point((*path, "mean"), t["mean"], MAX_MEAN)
    cp: Path = (*path, "covariance")
    cov = np.array(r.matrix(cp, t["covariance"], MAX_COVARIANCE))
    scale = float(np.abs(cov).max())
    if abs(cov[0, 1] - cov[1, 0]) > 1e-12 * scale:
        raise r.fail(cp, f"expected a symmetric matrix (sxy == syx), found {cov.tolist()}")
    det = float(cov[0, 0] * cov[1, 1] - cov[0, 1] * cov[1, 0])
    if not (cov[0, 0] > 0 and cov[1, 1] > 0 and det > 0):
        raise r.fail(
            cp,
            f"expected a positive-definite matrix (sxx > 0, syy > 0, determinant > 0), found "
            f"{cov.tolist()} (determinant {det:.3g})",
        )
    sigma = math.sqrt(max(float(np.linalg.eigvalsh(0.5 * (cov + cov.T))[0]), 0.0))
    smallest = MIN_SIGMA_RATIO * _longer_side(arena)
    if sigma < smallest:
        raise r.fail(
            cp,
            f"expected standard deviations of at least {MIN_SIGMA_RATIO:g} times the arena's "
            f"longer side ({smallest:.3g} m), found {sigma:.3g} m",
        )
    try:
        return Gaussian(mean, cov)
    except ScenarioError as exc:
        raise r.fail(cp, exc.message) from None


def _density(r: _Reader, path: Path, value: Any, arena: Arena) -> Density:
    t = r.mapping(path, value)
    kinds = SECTIONS["scenario"].key("density").choices
    if "kind" not in t:
        raise r.fail(path, f"missing required key 'kind' (one of {', '.join(kinds)})")
    kind = r.choice((*path, "kind"), t["kind"], kinds)
    section = f"density.{kind}"
    r.table(path, t, section)
    density: Density
    if kind == "gaussian":
        density = _gaussian(r, path, t, arena)
        total = 1.0
    elif kind == "uniform":
        return Uniform(r.value(path, section, t, "value"))
    else:
        key = SECTIONS[section].key("components")
        comps = r.sequence(
            (*path, "components"),
            t["components"],
            min_len=key.min_items,
            max_len=key.max_items or 0,
            what="a list of components",
        )
        weights, gaussians = [], []
        for i, c in enumerate(comps):
            cp: Path = (*path, "components", i)
            ct = r.table(cp, c, "component")
            weights.append(r.value(cp, "component", ct, "weight"))
            gaussians.append(_gaussian(r, cp, ct, arena))
        density = GaussianMixture(weights, tuple(gaussians))
        total = float(sum(weights))
    mass = _mass_in_arena(density, arena)
    if not (math.isfinite(mass) and mass > MIN_MASS_FRACTION * total):
        raise r.fail(
            path,
            f"expected a density with mass in the arena, found a mass of {mass:.3g} there, of "
            f"{total:.3g} in all (is its mean far outside the arena?)",
        )
    return density


def _mass_in_arena(density: Density, arena: Arena) -> float:
    from terracover.partition.quadrature import polygon_moments

    # Sub-edges of a fifth of the density's length scale integrate it exactly (the default's
    # cap of 0.1 m would make millions of them in a large arena).
    edge = 0.2 * min(density.length_scale, _longer_side(arena))
    try:
        with np.errstate(all="ignore"):
            return float(polygon_moments([arena.polygon], density, max_edge=edge).mass[0])
    except (PartitionError, ValueError):
        return math.nan


def _team(r: _Reader, value: Any, species: list[str]) -> tuple[RobotSpec, ...]:
    items = r.sequence(("team",), value, min_len=1, max_len=LIMITS["robots"])
    out = []
    for i, item in enumerate(items):
        p: Path = ("team", i)
        t = r.table(p, item, "robot")
        sp = r.string((*p, "species"), t["species"], "a species name")
        if sp not in species:
            raise r.fail(
                (*p, "species"),
                f"expected one of the species ({', '.join(species)}), found {sp[:40]!r}"
                f"{_hint(sp, species)}",
            )
        pos = r.point((*p, "position"), t["position"])
        gain = r.value(p, "robot", t, "gain")
        heading = r.value(p, "robot", t, "heading")
        out.append(RobotSpec(sp, pos, gain, heading, where=r.loc.where((*p, "position"))))
    check_separation(
        np.array([o.position for o in out]),
        lambda i, j, d: r.fail(
            ("team", j, "position"),
            f"expected robots at least {MIN_SEPARATION:g} m apart, found robot {j} on top of "
            f"robot {i} ({d:.3g} m apart)",
        ),
    )
    return tuple(out)


def check_separation(
    positions: NDArray[np.float64], error: Callable[[int, int, float], TerracoverError]
) -> None:
    """Raise ``error(i, j, distance)`` for the first pair closer than :data:`MIN_SEPARATION`."""
    from scipy.spatial import cKDTree

    if len(positions) < 2:
        return
    pairs = cKDTree(positions).query_pairs(MIN_SEPARATION, output_type="ndarray")
    if len(pairs):
        i, j = sorted(pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))][0])
        raise error(int(i), int(j), float(np.linalg.norm(positions[i] - positions[j])))


def _filter(r: _Reader, value: Any) -> FilterConfig:
    p: Path = ("filter",)
    t = r.table(p, value, "filter")
    alpha: Alpha = _FILTER.alpha
    if "alpha" in t:
        ap: Path = (*p, "alpha")
        a = r.mapping(ap, t["alpha"])
        kinds = SECTIONS["filter"].key("alpha").choices
        if "kind" not in a:
            raise r.fail(ap, f"missing required key 'kind' (one of {', '.join(kinds)})")
        kind = r.choice((*ap, "kind"), a["kind"], kinds)
        section = f"alpha.{kind}"
        r.table(ap, a, section)
        if kind == "cubic":
            alpha = Cubic(r.value(ap, section, a, "coefficient"))
        else:
            alpha = Linear(r.value(ap, section, a, "gamma"))
    return FilterConfig(
        alpha=alpha,
        **{k: r.value(p, "filter", t, k) for k in SECTIONS["filter"].allowed if k != "alpha"},
    )


def _simulation(r: _Reader, value: Any, arena: Arena) -> SimulationConfig:
    p: Path = ("simulation",)
    t = r.table(p, value, "simulation")
    spec = SECTIONS["simulation"]
    opts: dict[str, Any] = {}
    if "grid" in t:
        key = spec.key("grid")
        cells = t["grid"]
        if not isinstance(cells, list) or len(cells) != 2:
            raise r.fail(
                (*p, "grid"), f"expected two integers [nx, ny], found {describe_value(cells)}"
            )
        nx = r.integer((*p, "grid", 0), cells[0], key)
        ny = r.integer((*p, "grid", 1), cells[1], key)
        if nx * ny > LIMITS["grid_cells"]:
            raise r.fail(
                (*p, "grid"), f"expected at most {LIMITS['grid_cells']} cells, found {nx * ny}"
            )
        opts["grid_shape"] = (nx, ny)
    if "max_edge" in t:
        edge = r.value(p, "simulation", t, "max_edge")
        smallest = MIN_MAX_EDGE_RATIO * _longer_side(arena)
        if edge < smallest:
            raise r.fail(
                (*p, "max_edge"),
                f"expected at least {MIN_MAX_EDGE_RATIO:g} times the arena's longer side "
                f"({smallest:.3g} m), found {edge!r}",
            )
        opts["max_edge"] = edge
    if "order" in t:
        opts["order"] = r.value(p, "simulation", t, "order")
    return SimulationConfig(
        dt=r.value(p, "simulation", t, "dt"),
        steps=r.value(p, "simulation", t, "steps"),
        tolerance=r.value(p, "simulation", t, "tolerance"),
        definition=r.value(p, "simulation", t, "partition"),
        backend=r.value(p, "simulation", t, "backend"),
        record_both=r.value(p, "simulation", t, "record_both"),
        **opts,
    )
