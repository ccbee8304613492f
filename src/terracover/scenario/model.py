"""The validated scenario: its team, its settings, and the way back to plain data.

:class:`Scenario` holds what a scenario file says, as runtime objects (``Arena``,
``TerrainSpec``, ``FilterConfig``...); its world is built and checked on first use, and
geometry errors are located at the key at fault. :meth:`Scenario.to_data` gives the data that
reads back into an equal scenario; :meth:`Scenario.with_settings` changes settings by their
path (``filter.speed_limit``), as studies and :func:`terracover.simulate` overrides do.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from terracover.control.coverage import ControllerConfig
from terracover.control.filter import FilterConfig
from terracover.dynamics import SingleIntegrator, Unicycle
from terracover.errors import (
    ArgumentError,
    PlacementError,
    ScenarioError,
    TerracoverError,
    TerrainError,
)
from terracover.geo.frame import GeoFrame
from terracover.mission.events import EventsConfig
from terracover.mission.schedule import Fail, MissionConfig, Schedule
from terracover.scenario.keys import CONFIGS
from terracover.scenario.limits import LIMITS, MIN_SEPARATION
from terracover.scenario.yamlsource import Located, Path, path_text
from terracover.settings import hint, to_data, variant_data
from terracover.simulate import SimulationConfig
from terracover.world.arena import Arena
from terracover.world.density import Density, Gaussian, GaussianMixture, Uniform
from terracover.world.motion import MovingDensity
from terracover.world.raster_density import RasterDensity
from terracover.world.species import Species
from terracover.world.terrain import TerrainSpec
from terracover.world.world import World, build_world

if TYPE_CHECKING:
    from terracover.control.controller import Controller
    from terracover.mission.run import MissionRun

__all__ = ["RobotSpec", "Scenario", "check_separation", "density_to_data"]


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
    controller: ControllerConfig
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
    #: A geographic site's metric frame (its maps were projected into it), or ``None``.
    frame: GeoFrame | None = None
    #: Robots that fail or join during the run, and the settings of the metrics of such runs.
    schedule: Schedule = field(default_factory=Schedule)
    mission: MissionConfig = field(default_factory=MissionConfig)
    #: The ``events`` section (none arrive by default).
    events: EventsConfig = field(default_factory=EventsConfig)

    def __post_init__(self) -> None:
        if not self.team:
            raise ScenarioError("the team is empty", self.source)
        if len(self.team) > LIMITS["robots"]:
            raise ScenarioError(
                f"at most {LIMITS['robots']} robots, found {len(self.team)}", self.source
            )
        if not all(isinstance(r, RobotSpec) for r in self.team):
            raise ScenarioError("the team must be RobotSpec objects", self.source)
        for name, (attr, cls, _) in CONFIGS.items():
            if not isinstance(getattr(self, attr), cls):
                raise ArgumentError(f"Scenario.{attr} must be a {cls.__name__} ({name} section)")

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
                    frame=self.frame,
                )
        except TerrainError as exc:
            raise self._error(self._terrain_path(exc), str(exc)) from None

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
    def start_poses(self) -> NDArray[np.float64]:
        """The team's start: ``(n, 2)`` positions, or ``(n, 3)`` ``(x, y, theta)`` of unicycles."""
        if isinstance(self.dynamics, Unicycle):
            return np.column_stack([self.positions, self.headings])
        return self.positions

    @property
    def gains(self) -> NDArray[np.float64]:
        """``(n,)`` controller gains (1/s): each robot's own, else ``controller.gain``."""
        k = self.controller.gain
        return np.array([k if r.gain is None else r.gain for r in self.team], dtype=float)

    @property
    def communication_radii(self) -> NDArray[np.float64] | None:
        """``(n,)`` communication radii (m): the species' own, else ``controller``'s.

        ``inf`` for a robot that hears all; ``None`` if every robot does (centralised).
        """
        default = self.controller.communication_radius
        own = {s.name: s.communication_radius for s in self.species}
        r = [own.get(t.species) or default for t in self.team]
        if all(v is None for v in r):
            return None
        return np.array([np.inf if v is None else v for v in r], dtype=float)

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
            An empty or too large team, an unknown species, two robots on top of each other, or
            a team the schedule's failures do not fit (a robot it fails does not exist).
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
                    f"{', '.join(known)}){hint(robot.species, known)}",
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
        problem = self.schedule.problem(len(team))
        if problem is not None:
            raise ScenarioError(
                f"the schedule does not fit a team of {len(team)}: event {problem[0]}: "
                f"{problem[1]}",
                where=self.schedule.events[problem[0]].where,
            )
        new = dataclasses.replace(self, team=team, team_located=False)
        if "world" in self.__dict__:
            new.__dict__["world"] = self.__dict__["world"]
        return new

    def with_settings(self, settings: Mapping[str, Any] | None = None, **more: Any) -> Scenario:
        """The same scenario with settings changed by path or alias; the world is shared.

        ``settings`` maps paths (``"filter.speed_limit"``) or aliases (``"speed_limit"``) to
        values, as in a file or as runtime objects; keyword arguments add aliases.

        Raises
        ------
        ArgumentError
            An unknown setting (with a "did you mean"), or a value its declaration refuses.

        Examples
        --------
        >>> from terracover.scenario.load import load_scenario
        >>> s = load_scenario("paper-exp2").with_settings({"filter.speed_limit": 0.1}, steps=5)
        >>> s.filter.speed_limit, s.simulation.steps
        (0.1, 5)
        """
        from terracover.scenario.overrides import apply_settings

        changes = {**(settings or {}), **more}
        if not changes:
            return self
        attrs = [attr for attr, _, _ in CONFIGS.values()] + ["dynamics"]
        new = dataclasses.replace(
            self, **apply_settings({a: getattr(self, a) for a in attrs}, changes)
        )
        if "world" in self.__dict__:
            new.__dict__["world"] = self.__dict__["world"]
        return new

    def with_sections(
        self, sections: Mapping[str, Any], team: Sequence[RobotSpec] | None = None
    ) -> Scenario:
        """The same scenario with whole sections (``schedule``, ``density``) given anew as
        data, read exactly as in a scenario file, and with ``team`` if given; the terrains are
        shared (see :mod:`terracover.scenario.sections`).

        Raises
        ------
        ScenarioError
            A section refused by its reader, or a schedule the team cannot play.
        ArgumentError
            A section that cannot be given anew.

        Examples
        --------
        >>> from terracover.scenario.load import load_scenario
        >>> s = load_scenario("paper-exp2").with_sections({"schedule": [{"time": 1, "fail": 9}]})
        >>> s.schedule.fails[0].robot, s.schedule.fails[0].time
        (9, 1.0)
        """
        from terracover.scenario.sections import with_sections

        return with_sections(self, sections, team)

    def _error(self, path: Path, message: str) -> ScenarioError:
        if self.located is not None and (self.team_located or path[:1] != ("team",)):
            return self.located.error(path, message)
        return ScenarioError(message, where=f"{self.source}: {path_text(path)}")

    def _terrain_path(self, exc: TerrainError) -> Path:
        """The key path a :class:`TerrainError` of :func:`build_world` is about."""
        names = [t.name for t in self.terrains]
        if exc.terrain not in names:
            return ("terrains",)
        path: Path = ("terrains", names.index(exc.terrain))
        if exc.region is not None:
            return (*path, "regions", exc.region)
        return (*path, exc.key) if exc.key in ("rest", "map") else path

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
        return (
            {
                "name": self.name,
                "description": self.description,
                "arena": {k: getattr(self.arena, k) for k in ("xmin", "xmax", "ymin", "ymax")},
                "geometry": {"tolerance": self.tolerance, "resolution": self.resolution},
                **self._terrain_data(),
                "species": {
                    s.name: {"terrains": list(s.terrains)} | to_data(s) for s in self.species
                },
                "density": density_to_data(self.density, self.sources.get("density")),
                "team": [
                    {"species": r.species, "position": list(r.position)}
                    | ({} if r.gain is None else {"gain": r.gain})
                    | ({} if r.heading is None else {"heading": r.heading})
                    for r in self.team
                ],
                **({"geo": to_data(self.frame)} if self.frame is not None else {}),
                "dynamics": variant_data(self.dynamics),
                "controller": to_data(self.controller),
                "filter": to_data(self.filter),
                "simulation": to_data(self.simulation),
                "mission": to_data(self.mission),
            }
            | schedule_data(self.schedule)
            | self._events_data()
        )

    def _events_data(self) -> dict[str, Any]:
        if self.events == EventsConfig():
            return {}
        data = to_data(self.events)
        if self.events.density is not None:
            data["density"] = density_to_data(self.events.density)
        return {"events": data}

    def mission_run(self, ctrl: Controller) -> MissionRun | None:
        """The schedule played on ``ctrl`` (``None`` without one or a moving density); join
        errors are located.

        Raises
        ------
        ScenarioError
            A join position off its species' terrains or outside the arena.
        """
        if not self.schedule and not self.density.settles:
            return None
        from terracover.mission.run import MissionRun

        try:
            return MissionRun(ctrl, self.schedule, self.mission)
        except PlacementError as exc:
            join = self.schedule.joins[(exc.robot or 0) - len(self.team)]
            raise ScenarioError(str(exc), where=join.where) from None


def schedule_data(schedule: Schedule) -> dict[str, Any]:
    """A schedule as scenario data (nothing if it is empty)."""
    if not schedule:
        return {}
    out: list[dict[str, Any]] = []
    for e in schedule.events:
        if isinstance(e, Fail):
            out.append({"time": e.time, "fail": e.robot})
        else:
            join = {"species": e.species, "position": list(e.position)}
            out.append(
                {"time": e.time, "join": join | ({"heading": e.heading} if e.heading else {})}
            )
    return {"schedule": out}


def density_to_data(d: Density, source: dict[str, Any] | None = None) -> dict[str, Any]:
    """A density as scenario data (Gaussian, mixture, uniform or moving; a raster as its
    ``source`` section, which names its file)."""
    if isinstance(d, RasterDensity) and source is not None:
        return dict(source)
    if isinstance(d, MovingDensity):
        return {
            "kind": "moving",
            "components": [
                {
                    "covariance": c.covariance.tolist(),
                    "path": [
                        {"time": w.time, "mean": list(w.mean), "weight": w.weight} for w in c.path
                    ],
                }
                for c in d.components
            ],
        }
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
