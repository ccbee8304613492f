"""Reading a scenario file: located data in, a validated :class:`Scenario` out.

Every value is checked where it enters; an error names the file, line and column, and the key
path (``team[3].position``), and says what was expected and what was found. Unknown keys are
refused with a "did you mean" hint. The configuring sections (``controller``, ``filter``,
``simulation``, ``dynamics``) are read from their declarations alone
(:meth:`~terracover.scenario.reader.Reader.config`); this module reads the world and the team,
and checks what needs more than one key (an arena's sides, a tolerance relative to the arena).
Checks that need the geometry run when :attr:`Scenario.world` is first built and in
:meth:`Scenario.locate_team`; their errors are located the same way.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path as FsPath
from typing import TYPE_CHECKING, Any

import numpy as np

from terracover.errors import ArgumentError, PartitionError
from terracover.mission.events import EventsConfig
from terracover.scenario.density_raster import raster_density
from terracover.scenario.keys import SECTIONS
from terracover.scenario.limits import (
    LIMITS,
    MAX_COVARIANCE,
    MAX_MEAN,
    MIN_ARENA_SIDE,
    MIN_MASS_FRACTION,
    MIN_MAX_EDGE_RATIO,
    MIN_SEPARATION,
    MIN_SIGMA_RATIO,
    MIN_TOLERANCE_RATIO,
    NAME,
)
from terracover.scenario.mission import moving_density, schedule_section
from terracover.scenario.model import RobotSpec, Scenario, check_separation
from terracover.scenario.reader import Reader
from terracover.scenario.terrains import raster_section, terrains_section
from terracover.scenario.yamlsource import Located, Path
from terracover.settings import hint
from terracover.simulate import SimulationConfig
from terracover.world.arena import Arena
from terracover.world.density import Density, Gaussian, GaussianMixture, Uniform
from terracover.world.species import Species
from terracover.world.terrain import TerrainSpec

if TYPE_CHECKING:
    from terracover.geo.frame import GeoFrame
    from terracover.scenario.site import GeoSite

__all__ = ["parse_scenario"]


def parse_scenario(located: Located, base: FsPath | None = None) -> Scenario:
    """Validate located data (from :func:`terracover.scenario.yamlsource.load_yaml`).

    ``base`` is the folder that map files are relative to (the scenario file's folder); map
    terrains are refused without it.

    Raises
    ------
    ScenarioError
        The first problem found, with its location.
    """
    r = Reader(located)
    top = r.table((), located.data, "scenario")
    name = r.value((), "scenario", top, "name")
    description = r.value((), "scenario", top, "description")
    longest = SECTIONS["scenario"].key("description").max_items or 0
    if len(description) > longest:
        raise r.fail(
            ("description",), f"expected at most {longest} characters, found {len(description)}"
        )
    sources: dict[str, Any] = {}
    frame = None
    if "geo" in top:  # a geographic site: the maps place the frame and may give the arena
        from terracover.scenario.site import GeoSite

        site = GeoSite.read(r, top["geo"])
        given = _arena(r, top["arena"]) if "arena" in top else None
        terrains = _terrains(r, top, given, base, sources, site)
        frame, arena, terrains = site.place(r, terrains, given)
        tolerance, resolution = _geometry(r, top.get("geometry", {}), arena)
    else:
        arena = _arena(r, top.get("arena", {}))
        tolerance, resolution = _geometry(r, top.get("geometry", {}), arena)
        terrains = _terrains(r, top, arena, base, sources, None)
    species = _species(r, top["species"], [t.name for t in terrains])
    density = _density(r, ("density",), top["density"], arena, base, sources, frame)
    controller = r.config(("controller",), top.get("controller", {}), "controller")
    team = _team(r, top["team"], [s.name for s in species])
    filt = r.config(("filter",), top.get("filter", {}), "filter")
    sim = _simulation(r, top.get("simulation", {}), arena)
    schedule = schedule_section(r, top.get("schedule", []), [s.name for s in species], len(team))
    mission = r.config(("mission",), top.get("mission", {}), "mission")
    dynamics = r.variant(
        ("dynamics",),
        top.get("dynamics", {"kind": "single-integrator"}),
        "dynamics",
        SECTIONS["scenario"].key("dynamics").choices,
    )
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
        controller,
        filt,
        sim,
        located.source,
        located,
        dynamics=dynamics,
        sources=sources,
        frame=frame,
        schedule=schedule,
        mission=mission,
        events=_events(r, top.get("events", {}), arena),
    )


def _terrains(
    r: Reader,
    top: dict[str, Any],
    arena: Arena | None,
    base: FsPath | None,
    sources: dict[str, Any],
    site: GeoSite | None,
) -> tuple[TerrainSpec, ...]:
    if "raster" in top and "terrains" in top:
        raise r.fail(("raster",), "expected either 'terrains' or 'raster', found both")
    if "raster" in top:
        return raster_section(r, top["raster"], arena, base, sources, site)
    if "terrains" in top:
        return terrains_section(r, top["terrains"], base, sources, site)
    raise r.fail((), "missing required key 'terrains' (or 'raster')")


def _events(r: Reader, value: Any, arena: Arena) -> EventsConfig:
    """The ``events`` section: its settings, and the density its events are drawn from."""
    t = r.table(("events",), value, "events")
    config = r.config(("events",), {k: v for k, v in t.items() if k != "density"}, "events")
    if "density" not in t:
        return config
    density = _density(r, ("events", "density"), t["density"], arena)
    return dataclasses.replace(config, density=density)


def _longer_side(arena: Arena) -> float:
    return max(arena.width, arena.height)


def _arena(r: Reader, value: Any) -> Arena:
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


def _geometry(r: Reader, value: Any, arena: Arena) -> tuple[float, int]:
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
    if tol >= _longer_side(arena):
        raise r.fail(
            (*p, "tolerance"),
            f"expected less than the arena's longer side ({_longer_side(arena):.3g} m), "
            f"found {tol!r}",
        )
    return tol, r.value(p, "geometry", t, "resolution")


def _species(r: Reader, value: Any, terrains: list[str]) -> tuple[Species, ...]:
    t = r.mapping(("species",), value)
    if not t:
        raise r.fail(("species",), "expected at least 1 species, found none")
    if len(t) > LIMITS["species"]:
        raise r.fail(("species",), f"expected at most {LIMITS['species']} species, found {len(t)}")
    out = []
    for name, spec in t.items():
        p: Path = ("species", name)
        if not NAME.fullmatch(name):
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
                    f"{hint(tn, terrains)}",
                )
            if tn in names:
                raise r.fail(tp, f"expected each terrain once, found {tn!r} twice")
            names.append(tn)
        own = {
            k.field: r.check((*p, k.name), s[k.name], k)
            for k in SECTIONS["species"].keys[1:]  # after "terrains": Species' declared settings
            if k.name in s
        }
        out.append(Species(name, tuple(names), **own))
    return tuple(out)


def _gaussian(r: Reader, path: Path, t: dict[str, Any], arena: Arena) -> Gaussian:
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
    except ArgumentError as exc:
        raise r.fail(cp, exc.message) from None


checked_gaussian = _gaussian


def _density(
    r: Reader,
    path: Path,
    value: Any,
    arena: Arena,
    base: FsPath | None = None,
    sources: dict[str, Any] | None = None,
    frame: GeoFrame | None = None,
) -> Density:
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
    elif kind == "raster":
        density = raster_density(r, path, t, arena, base, {} if sources is None else sources, frame)
        total = density.total_mass
    elif kind == "moving":
        density = moving_density(r, path, t, arena)
        total = float(density.at(0.0).weights.sum())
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


density_section = _density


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


def _team(r: Reader, value: Any, species: list[str]) -> tuple[RobotSpec, ...]:
    items = r.sequence(("team",), value, min_len=1, max_len=LIMITS["robots"])
    out = []
    for i, item in enumerate(items):
        p: Path = ("team", i)
        t = r.table(p, item, "robot")
        sp = r.species((*p, "species"), t["species"], species)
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


def _simulation(r: Reader, value: Any, arena: Arena) -> SimulationConfig:
    p: Path = ("simulation",)
    sim: SimulationConfig = r.config(p, value, "simulation")
    smallest = MIN_MAX_EDGE_RATIO * _longer_side(arena)
    if sim.max_edge is not None and sim.max_edge < smallest:
        raise r.fail(
            (*p, "max_edge"),
            f"expected at least {MIN_MAX_EDGE_RATIO:g} times the arena's longer side "
            f"({smallest:.3g} m), found {sim.max_edge!r}",
        )
    return sim
