"""The scenario file: its sections, their validation, and the way back to plain data.

A scenario describes a deployment: ``arena``, ``geometry``, ``terrains``, ``species``,
``density``, ``team``, ``controller``, ``filter`` and ``simulation`` (see ``docs/scenarios.md``
for every key, its unit and default). Every value is checked where it enters; an error names the
file, line and column, and the key path (``team[3].position``), and says what was expected and
what was found. Unknown keys are refused with a "did you mean" hint.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from terracover.control.alpha import Alpha, Cubic, Linear
from terracover.control.filter import FilterConfig
from terracover.errors import (
    ExpressionError,
    PlacementError,
    ScenarioError,
    TerracoverError,
    TerrainError,
)
from terracover.expr import Inequality, parse_inequality
from terracover.scenario.yamlsource import Located, Path, path_text
from terracover.simulate import SimulationConfig
from terracover.world.arena import Arena
from terracover.world.density import Density, Gaussian, GaussianMixture, Uniform
from terracover.world.polygonize import DEFAULT_RESOLUTION, DEFAULT_TOLERANCE
from terracover.world.species import Species
from terracover.world.terrain import TerrainSpec
from terracover.world.world import World, build_world

__all__ = [
    "LIMITS",
    "RobotSpec",
    "Scenario",
    "density_to_data",
    "parse_scenario",
]

#: Sizes beyond which a scenario is refused as absurd (documented in docs/scenarios.md).
LIMITS = {
    "robots": 100_000,
    "steps": 1_000_000,
    "terrains": 64,
    "regions": 256,
    "inequalities": 64,
    "species": 64,
    "mixture_components": 256,
    "grid_cells": 25_000_000,
}

#: Two robots closer than this (m) are "on top of each other".
MIN_SEPARATION = 1e-6


@dataclass(frozen=True)
class RobotSpec:
    """One robot of the team: its species, start position (m) and optional own gain."""

    species: str
    position: tuple[float, float]
    gain: float | None = None
    #: Where the robot was given (``team.csv:4``), for error messages; not part of its value.
    where: str | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True, eq=False)
class Scenario:
    """A validated scenario. ``world`` and ``team`` are built (and checked) on first use."""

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

    @cached_property
    def world(self) -> World:
        """The world, built and checked (terrains tile the arena, species name real terrains)."""
        try:
            return build_world(
                self.terrains,
                self.species,
                self.density,
                self.arena,
                tolerance=self.tolerance,
                resolution=self.resolution,
            )
        except TerrainError as exc:
            raise self._error(("terrains",), str(exc)) from None

    @property
    def species_of_team(self) -> tuple[str, ...]:
        return tuple(r.species for r in self.team)

    @property
    def positions(self) -> NDArray[np.float64]:
        """``(n, 2)`` start positions."""
        return np.array([r.position for r in self.team], dtype=float).reshape(-1, 2)

    @property
    def gains(self) -> NDArray[np.float64]:
        return np.array([self.gain if r.gain is None else r.gain for r in self.team], dtype=float)

    def locate_team(self) -> NDArray[np.intp]:
        """Each robot's accessible domain; errors name the robot's entry in the file."""
        try:
            return self.world.locate(self.species_of_team, self.positions)
        except PlacementError as exc:
            if exc.robot is not None and self.team[exc.robot].where is not None:
                raise ScenarioError(str(exc), where=self.team[exc.robot].where) from None
            path: Path = ("team", exc.robot, "position") if exc.robot is not None else ("team",)
            raise self._error(path, str(exc)) from None

    def with_team(self, team: Sequence[RobotSpec]) -> Scenario:
        """The same scenario with another team (e.g. from a team CSV).

        Raises
        ------
        ScenarioError
            An empty team, an unknown species or two robots on top of each other.
        """
        team = tuple(team)
        if not team:
            raise ScenarioError("the team is empty")
        known = [s.name for s in self.species]
        for i, robot in enumerate(team):
            if robot.species not in known:
                hint = difflib.get_close_matches(robot.species, known, n=1, cutoff=0.6)
                extra = f"; did you mean {hint[0]!r}?" if hint else ""
                raise ScenarioError(
                    f"robot {i} has unknown species {robot.species!r} (species: "
                    f"{', '.join(known)}){extra}",
                    where=robot.where,
                )
        check_separation(
            np.array([r.position for r in team]),
            lambda i, j, d: ScenarioError(
                f"robot {j} is on top of robot {i} ({d:.3g} m apart)", where=team[j].where
            ),
        )
        return Scenario(
            self.name,
            self.description,
            self.arena,
            self.tolerance,
            self.resolution,
            self.terrains,
            self.species,
            self.density,
            tuple(team),
            self.gain,
            self.filter,
            self.simulation,
            self.source,
            None,
        )

    def _error(self, path: Path, message: str) -> ScenarioError:
        if self.located is not None:
            return self.located.error(path, message)
        return ScenarioError(message, where=f"{self.source}: {path_text(path)}")

    def to_data(self) -> dict[str, Any]:
        """Plain data that :func:`parse_scenario` turns back into an equal scenario."""
        return {
            "name": self.name,
            "description": self.description,
            "arena": {k: getattr(self.arena, k) for k in ("xmin", "xmax", "ymin", "ymax")},
            "geometry": {"tolerance": self.tolerance, "resolution": self.resolution},
            "terrains": [
                {"name": t.name, "rest": True}
                if t.rest
                else {"name": t.name, "regions": [[q.text for q in r] for r in t.regions]}
                for t in self.terrains
            ],
            "species": {s.name: {"terrains": list(s.terrains)} for s in self.species},
            "density": density_to_data(self.density),
            "team": [
                {"species": r.species, "position": list(r.position)}
                | ({} if r.gain is None else {"gain": r.gain})
                for r in self.team
            ],
            "controller": {"gain": self.gain},
            "filter": {
                "alpha": alpha_to_data(self.filter.alpha),
                "speed_limit": self.filter.speed_limit,
                "combine": self.filter.combine,
                "walls": self.filter.walls,
                "on_infeasible": self.filter.on_infeasible,
                "enabled": self.filter.enabled,
            },
            "simulation": simulation_to_data(self.simulation),
        }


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
    if isinstance(a, Cubic):
        return {"kind": "cubic", "coefficient": a.coefficient}
    if isinstance(a, Linear):
        return {"kind": "linear", "gamma": a.gamma}
    raise ScenarioError(f"alpha {a!r} cannot be written to a scenario file")


def simulation_to_data(s: SimulationConfig) -> dict[str, Any]:
    out: dict[str, Any] = {
        "dt": s.dt,
        "steps": s.steps,
        "tolerance": s.tolerance,
        "partition": s.definition,
        "backend": s.backend,
        "record_both": s.record_both,
    }
    out["grid"] = list(s.grid_shape)
    if s.max_edge is not None:
        out["max_edge"] = s.max_edge
    out["order"] = s.order
    return out


# --- reading ------------------------------------------------------------------------------


class _Reader:
    """Typed access to located data; every failure names the key path and its line."""

    def __init__(self, located: Located) -> None:
        self.loc = located

    def fail(self, path: Path, message: str) -> ScenarioError:
        return self.loc.error(path, message)

    def get(self, path: Path) -> Any:
        value = self.loc.data
        for part in path:
            value = value[part]
        return value

    def table(
        self, path: Path, value: Any, required: Sequence[str], optional: Sequence[str]
    ) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(path, f"expected a mapping (key: value), found {_kind(value)}")
        allowed = [*required, *optional]
        for key in value:
            if key not in allowed:
                hint = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
                extra = f"; did you mean {hint[0]!r}?" if hint else ""
                raise self.fail(
                    (*path, key), f"unknown key {key!r} (allowed: {', '.join(allowed)}){extra}"
                )
        for key in required:
            if key not in value:
                raise self.fail(path, f"missing required key {key!r}")
        return value

    def number(
        self,
        path: Path,
        value: Any,
        *,
        low: float | None = None,
        low_open: bool = False,
        integer: bool = False,
    ) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(path, f"expected a number, found {_kind(value)}")
        if integer and not (isinstance(value, int) or float(value).is_integer()):
            raise self.fail(path, f"expected an integer, found {value!r}")
        try:
            x = float(value)
        except OverflowError:
            raise self.fail(path, f"number {value} is too large") from None
        if not math.isfinite(x):
            raise self.fail(path, f"expected a finite number, found {value!r}")
        if low is not None and (x <= low if low_open else x < low):
            raise self.fail(path, f"must be {'>' if low_open else '>='} {low:g}, found {value!r}")
        return x

    def integer(self, path: Path, value: Any, *, low: int, high: int) -> int:
        x = self.number(path, value, integer=True)
        if x < low or x > high:
            raise self.fail(path, f"must be an integer from {low} to {high}, found {value!r}")
        return int(x)

    def string(self, path: Path, value: Any, choices: Sequence[str] | None = None) -> str:
        if not isinstance(value, str):
            raise self.fail(path, f"expected a string, found {_kind(value)}")
        if choices is not None and value not in choices:
            hint = difflib.get_close_matches(value, choices, n=1, cutoff=0.6)
            extra = f"; did you mean {hint[0]!r}?" if hint else ""
            raise self.fail(path, f"expected one of {', '.join(choices)}, found {value!r}{extra}")
        return value

    def name(self, path: Path, value: Any) -> str:
        s = self.string(path, value)
        if not s.strip() or len(s) > 64 or any(c in s for c in "+\n\t"):
            raise self.fail(
                path, f"a name must be 1-64 characters without '+' or tabs, found {s!r}"
            )
        return s

    def boolean(self, path: Path, value: Any) -> bool:
        if not isinstance(value, bool):
            raise self.fail(path, f"expected true or false, found {_kind(value)}")
        return value

    def sequence(self, path: Path, value: Any, *, min_len: int = 0, max_len: int) -> list[Any]:
        if not isinstance(value, list):
            raise self.fail(path, f"expected a list, found {_kind(value)}")
        if not min_len <= len(value) <= max_len:
            raise self.fail(path, f"expected {min_len} to {max_len} entries, found {len(value)}")
        return value

    def vector(self, path: Path, value: Any) -> tuple[float, float]:
        items = self.sequence(path, value, min_len=2, max_len=2)
        return (self.number((*path, 0), items[0]), self.number((*path, 1), items[1]))

    def matrix(self, path: Path, value: Any) -> list[list[float]]:
        rows = self.sequence(path, value, min_len=2, max_len=2)
        return [list(self.vector((*path, i), r)) for i, r in enumerate(rows)]


def _kind(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"a boolean ({value})"
    if isinstance(value, int | float):
        return f"a number ({value!r})"
    if isinstance(value, str):
        return f"a string ({value[:40]!r})"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "a mapping"
    return type(value).__name__


_TOP_REQUIRED = ("name", "terrains", "species", "density", "team")
_TOP_OPTIONAL = ("description", "arena", "geometry", "controller", "filter", "simulation")


def parse_scenario(located: Located) -> Scenario:
    """Validate located data (from :func:`terracover.scenario.yamlsource.load_yaml`).

    Raises
    ------
    ScenarioError
        The first problem found, with its location.
    """
    r = _Reader(located)
    top = r.table((), located.data, _TOP_REQUIRED, _TOP_OPTIONAL)
    name = r.name(("name",), top["name"])
    description = r.string(("description",), top.get("description", ""))
    arena = _arena(r, top.get("arena", {}))
    tolerance, resolution = _geometry(r, top.get("geometry", {}))
    terrains = _terrains(r, top["terrains"])
    species = _species(r, top["species"], [t.name for t in terrains])
    density = _density(r, ("density",), top["density"])
    controller = r.table(("controller",), top.get("controller", {}), (), ("gain",))
    gain = r.number(("controller", "gain"), controller.get("gain", 1.0), low=0.0)
    team = _team(r, top["team"], [s.name for s in species])
    filt = _filter(r, top.get("filter", {}))
    sim = _simulation(r, top.get("simulation", {}))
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
    )


def _arena(r: _Reader, value: Any) -> Arena:
    t = r.table(("arena",), value, (), ("xmin", "xmax", "ymin", "ymax"))
    default = Arena()
    vals = {k: r.number(("arena", k), t.get(k, getattr(default, k))) for k in t or {}}
    try:
        return Arena(**vals)
    except ScenarioError as exc:
        raise r.fail(("arena",), exc.message) from None


def _geometry(r: _Reader, value: Any) -> tuple[float, int]:
    t = r.table(("geometry",), value, (), ("tolerance", "resolution"))
    tol = r.number(
        ("geometry", "tolerance"), t.get("tolerance", DEFAULT_TOLERANCE), low=0.0, low_open=True
    )
    if tol > 0.1:
        raise r.fail(("geometry", "tolerance"), f"must be at most 0.1 m, found {tol!r}")
    res = r.integer(
        ("geometry", "resolution"), t.get("resolution", DEFAULT_RESOLUTION), low=8, high=4000
    )
    return tol, res


def _inequality(r: _Reader, path: Path, value: Any) -> Inequality:
    text = r.string(path, value)
    try:
        return parse_inequality(text)
    except ExpressionError as exc:
        raise r.fail(path, str(exc)) from None


def _terrains(r: _Reader, value: Any) -> tuple[TerrainSpec, ...]:
    items = r.sequence(("terrains",), value, min_len=1, max_len=LIMITS["terrains"])
    out = []
    for i, item in enumerate(items):
        p: Path = ("terrains", i)
        t = r.table(p, item, ("name",), ("regions", "rest"))
        name = r.name((*p, "name"), t["name"])
        rest = r.boolean((*p, "rest"), t.get("rest", False))
        if rest and "regions" in t:
            raise r.fail(p, f"terrain {name!r} has both 'rest: true' and 'regions'")
        if not rest and "regions" not in t:
            raise r.fail(p, f"terrain {name!r} needs 'regions' (or 'rest: true')")
        regions: list[tuple[Inequality, ...]] = []
        if not rest:
            regs = r.sequence((*p, "regions"), t["regions"], min_len=1, max_len=LIMITS["regions"])
            for j, reg in enumerate(regs):
                rp: Path = (*p, "regions", j)
                if isinstance(reg, str):
                    reg = [reg]  # a region of one inequality may be written as a bare string
                ineqs = r.sequence(rp, reg, min_len=1, max_len=LIMITS["inequalities"])
                regions.append(tuple(_inequality(r, (*rp, k), q) for k, q in enumerate(ineqs)))
        try:
            out.append(TerrainSpec(name, tuple(regions), rest))
        except TerrainError as exc:
            raise r.fail(p, str(exc)) from None
    names = [t.name for t in out]
    for i, n in enumerate(names):
        if n in names[:i]:
            raise r.fail(("terrains", i, "name"), f"terrain name {n!r} is used twice")
    if sum(t.rest for t in out) > 1:
        i = [k for k, t in enumerate(out) if t.rest][1]
        raise r.fail(("terrains", i, "rest"), "only one terrain can be 'the rest of the arena'")
    return tuple(out)


def _species(r: _Reader, value: Any, terrains: list[str]) -> tuple[Species, ...]:
    t = r.table(("species",), value, (), tuple(value) if isinstance(value, dict) else ())
    if not t:
        raise r.fail(("species",), "at least one species is needed")
    if len(t) > LIMITS["species"]:
        raise r.fail(("species",), f"at most {LIMITS['species']} species, found {len(t)}")
    out = []
    for name, spec in t.items():
        p: Path = ("species", name)
        r.name(p, name)
        s = r.table(p, spec, ("terrains",), ())
        ts = r.sequence((*p, "terrains"), s["terrains"], min_len=1, max_len=LIMITS["terrains"])
        names = []
        for k, tn in enumerate(ts):
            tn = r.string((*p, "terrains", k), tn)
            if tn not in terrains:
                hint = difflib.get_close_matches(tn, terrains, n=1, cutoff=0.6)
                extra = f"; did you mean {hint[0]!r}?" if hint else ""
                raise r.fail(
                    (*p, "terrains", k),
                    f"unknown terrain {tn!r} (terrains: {', '.join(terrains)}){extra}",
                )
            if tn in names:
                raise r.fail((*p, "terrains", k), f"terrain {tn!r} is named twice")
            names.append(tn)
        out.append(Species(name, tuple(names)))
    return tuple(out)


def _gaussian(r: _Reader, path: Path, t: dict[str, Any]) -> Gaussian:
    mean = r.vector((*path, "mean"), t["mean"])
    cov = r.matrix((*path, "covariance"), t["covariance"])
    try:
        return Gaussian(mean, cov)
    except (ScenarioError, ValueError) as exc:
        raise r.fail((*path, "covariance"), getattr(exc, "message", str(exc))) from None


def _density(r: _Reader, path: Path, value: Any) -> Density:
    base = r.table(path, value, ("kind",), ("mean", "covariance", "components", "value"))
    kind = r.string((*path, "kind"), base["kind"], ("gaussian", "mixture", "uniform"))
    if kind == "gaussian":
        t = r.table(path, value, ("kind", "mean", "covariance"), ())
        return _gaussian(r, path, t)
    if kind == "uniform":
        t = r.table(path, value, ("kind",), ("value",))
        v = r.number((*path, "value"), t.get("value", 1.0), low=0.0, low_open=True)
        return Uniform(v)
    t = r.table(path, value, ("kind", "components"), ())
    comps = r.sequence(
        (*path, "components"), t["components"], min_len=1, max_len=LIMITS["mixture_components"]
    )
    weights, gaussians = [], []
    for i, c in enumerate(comps):
        cp: Path = (*path, "components", i)
        ct = r.table(cp, c, ("mean", "covariance"), ("weight",))
        weights.append(r.number((*cp, "weight"), ct.get("weight", 1.0), low=0.0, low_open=True))
        gaussians.append(_gaussian(r, cp, ct))
    return GaussianMixture(weights, tuple(gaussians))


def _team(r: _Reader, value: Any, species: list[str]) -> tuple[RobotSpec, ...]:
    items = r.sequence(("team",), value, min_len=1, max_len=LIMITS["robots"])
    out = []
    for i, item in enumerate(items):
        p: Path = ("team", i)
        t = r.table(p, item, ("species", "position"), ("gain",))
        sp = r.string((*p, "species"), t["species"])
        if sp not in species:
            hint = difflib.get_close_matches(sp, species, n=1, cutoff=0.6)
            extra = f"; did you mean {hint[0]!r}?" if hint else ""
            raise r.fail(
                (*p, "species"), f"unknown species {sp!r} (species: {', '.join(species)}){extra}"
            )
        pos = r.vector((*p, "position"), t["position"])
        gain = r.number((*p, "gain"), t["gain"], low=0.0) if "gain" in t else None
        out.append(RobotSpec(sp, pos, gain, where=located_where(r, (*p, "position"))))
    check_separation(
        np.array([o.position for o in out]),
        lambda i, j, d: r.fail(
            ("team", j, "position"),
            f"robot {j} is on top of robot {i} ({d:.3g} m apart; robots must "
            f"be at least {MIN_SEPARATION:g} m apart)",
        ),
    )
    return tuple(out)


def located_where(r: _Reader, path: Path) -> str:
    return r.loc.where(path)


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
    t = r.table(
        p, value, (), ("alpha", "speed_limit", "combine", "walls", "on_infeasible", "enabled")
    )
    alpha: Alpha = Cubic()
    if "alpha" in t:
        a = r.table((*p, "alpha"), t["alpha"], ("kind",), ("coefficient", "gamma"))
        kind = r.string((*p, "alpha", "kind"), a["kind"], ("cubic", "linear"))
        if kind == "cubic":
            a = r.table((*p, "alpha"), t["alpha"], ("kind",), ("coefficient",))
            alpha = Cubic(
                r.number(
                    (*p, "alpha", "coefficient"),
                    a.get("coefficient", 100.0),
                    low=0.0,
                    low_open=True,
                )
            )
        else:
            a = r.table((*p, "alpha"), t["alpha"], ("kind",), ("gamma",))
            alpha = Linear(
                r.number((*p, "alpha", "gamma"), a.get("gamma", 1.0), low=0.0, low_open=True)
            )
    return FilterConfig(
        alpha=alpha,
        speed_limit=r.number(
            (*p, "speed_limit"), t.get("speed_limit", 0.2), low=0.0, low_open=True
        ),
        combine=r.string((*p, "combine"), t.get("combine", "each"), ("each", "min")),
        walls=r.boolean((*p, "walls"), t.get("walls", True)),
        on_infeasible=r.string(
            (*p, "on_infeasible"), t.get("on_infeasible", "hold"), ("hold", "raise")
        ),
        enabled=r.boolean((*p, "enabled"), t.get("enabled", True)),
    )


def _simulation(r: _Reader, value: Any) -> SimulationConfig:
    p: Path = ("simulation",)
    t = r.table(
        p,
        value,
        (),
        (
            "dt",
            "steps",
            "tolerance",
            "partition",
            "backend",
            "record_both",
            "grid",
            "max_edge",
            "order",
        ),
    )
    opts: dict[str, Any] = {}
    if "grid" in t:
        nx, ny = (
            r.integer((*p, "grid", k), v, low=1, high=100_000)
            for k, v in enumerate(r.sequence((*p, "grid"), t["grid"], min_len=2, max_len=2))
        )
        if nx * ny > LIMITS["grid_cells"]:
            raise r.fail((*p, "grid"), f"at most {LIMITS['grid_cells']} cells, found {nx * ny}")
        opts["grid_shape"] = (nx, ny)
    if "max_edge" in t:
        opts["max_edge"] = r.number((*p, "max_edge"), t["max_edge"], low=0.0, low_open=True)
    if "order" in t:
        opts["order"] = r.integer((*p, "order"), t["order"], low=1, high=64)
    return SimulationConfig(
        dt=r.number((*p, "dt"), t.get("dt", 0.033), low=0.0, low_open=True),
        steps=r.integer((*p, "steps"), t.get("steps", 1000), low=0, high=LIMITS["steps"]),
        tolerance=r.number((*p, "tolerance"), t.get("tolerance", 1e-3), low=0.0),
        definition=r.string((*p, "partition"), t.get("partition", "capable"), ("capable", "paper")),
        backend=r.string((*p, "backend"), t.get("backend", "exact"), ("exact", "grid")),
        record_both=r.boolean((*p, "record_both"), t.get("record_both", True)),
        **opts,
    )
