"""Terrain types (the paper's subdomains D_w) and their connected components D_{w,c}.

A terrain is a union of regions; a region is an intersection of inequalities such as
``2*x**2 - y**2 - 1 >= 0`` and ``x < 0``. One terrain may instead be *the rest of the arena*.
Terrains must tile the arena: no two overlap and together they leave no hole (paper, Section II:
``D = ∪ D_w`` with disjoint interiors).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import shapely
from shapely.geometry.base import BaseGeometry

from terracover.errors import ArgumentError, TerrainError
from terracover.expr import Inequality
from terracover.world.arena import Arena
from terracover.world.polygonize import (
    DEFAULT_RESOLUTION,
    DEFAULT_TOLERANCE,
    _polygonal,
    check_geometry_settings,
    intersection_set,
)

__all__ = ["Region", "Terrain", "TerrainComponent", "TerrainSpec", "build_terrains"]


@dataclass(frozen=True)
class TerrainSpec:
    """What a user says of one terrain: a name and one of regions, ``rest=True`` or a map.

    ``regions`` are intersections of inequalities; ``geometry`` is a (multi)polygon from a map
    (GeoJSON, WKT, a classified image), whose barriers are synthesised; ``components``, for
    raster maps labelled with 8-connectivity, fixes the connected components instead of taking
    the polygon's parts.

    Examples
    --------
    >>> from terracover.expr import parse_inequality
    >>> TerrainSpec("ground", regions=((parse_inequality("x >= 0"),),)).rest
    False
    """

    name: str
    regions: tuple[tuple[Inequality, ...], ...] = ()
    rest: bool = False
    geometry: BaseGeometry | None = None
    components: tuple[BaseGeometry, ...] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise TerrainError(f"a terrain needs a non-empty name, got {self.name!r}")
        self._check_types()
        given = sum([bool(self.regions), self.rest, self.geometry is not None])
        if given != 1:
            raise TerrainError(
                f"terrain {self.name!r} needs exactly one of: regions, 'rest', a map geometry",
                terrain=self.name,
            )
        if self.geometry is not None and not shapely.is_valid(self.geometry):
            reason = shapely.is_valid_reason(self.geometry)
            raise TerrainError(
                f"terrain {self.name!r}: invalid polygon ({reason})", terrain=self.name, key="map"
            )

    def _check_types(self) -> None:
        """Refuse values of the wrong type (API misuse) before anything looks at them."""
        what = f"terrain {self.name!r}"
        if not isinstance(self.rest, bool):
            raise ArgumentError(f"{what}: rest must be True or False, got {self.rest!r}")
        regions = self.regions
        if isinstance(regions, str) or not isinstance(regions, Sequence):
            raise ArgumentError(
                f"{what}: regions must be a sequence of regions (each a sequence of parsed "
                f"inequalities), got {regions!r}"
            )
        for k, region in enumerate(regions):
            if isinstance(region, str) or not isinstance(region, Sequence) or not region:
                raise ArgumentError(
                    f"{what}: region {k} must be a non-empty sequence of parsed inequalities "
                    f"(terracover.parse_inequality), got {region!r}"
                )
            for q in region:
                if not isinstance(q, Inequality):
                    raise ArgumentError(
                        f"{what}: region {k} holds {q!r}, not a parsed inequality "
                        "(terracover.parse_inequality)"
                    )
        object.__setattr__(self, "regions", tuple(tuple(r) for r in regions))
        if self.geometry is not None and not isinstance(self.geometry, BaseGeometry):
            raise ArgumentError(
                f"{what}: geometry must be a shapely (multi)polygon, got {self.geometry!r}"
            )
        if self.components is not None:
            if isinstance(self.components, BaseGeometry) or not isinstance(
                self.components, Sequence
            ):
                raise ArgumentError(
                    f"{what}: components must be a sequence of shapely polygons, got "
                    f"{self.components!r}"
                )
            if not all(isinstance(c, BaseGeometry) for c in self.components):
                raise ArgumentError(f"{what}: components must all be shapely polygons")
            object.__setattr__(self, "components", tuple(self.components))

    @property
    def kind(self) -> str:
        """``"inequalities"``, ``"rest"`` or ``"map"``."""
        return "rest" if self.rest else ("map" if self.geometry is not None else "inequalities")


@dataclass(frozen=True, eq=False)
class Region:
    """One intersection of inequalities, as given, and its polygon inside the arena."""

    terrain: str
    index: int
    inequalities: tuple[Inequality, ...]
    geometry: BaseGeometry


@dataclass(frozen=True, eq=False)
class TerrainComponent:
    """A connected component ``D_{w,c}`` of a terrain.

    ``name`` is ``"<terrain>.<c>"`` with ``c`` counted from 1 in order of the component's
    representative point (left to right, then bottom to top): stable across runs and readable.
    ``region`` is the index of the terrain's region that holds the component, or ``None`` when the
    component is 'the rest of the arena' or straddles several regions.
    """

    name: str
    terrain: str
    index: int
    geometry: shapely.Polygon
    region: int | None

    @property
    def area(self) -> float:
        return float(self.geometry.area)


@dataclass(frozen=True, eq=False)
class Terrain:
    """A terrain type: its regions, its geometry in the arena and its components."""

    name: str
    rest: bool
    regions: tuple[Region, ...]
    geometry: BaseGeometry
    components: tuple[TerrainComponent, ...] = field(default=())
    kind: str = "inequalities"

    @property
    def area(self) -> float:
        return float(self.geometry.area)


def _components(
    name: str,
    geom: BaseGeometry,
    regions: Sequence[Region],
    tol: float,
    given: Sequence[BaseGeometry] | None = None,
) -> tuple[TerrainComponent, ...]:
    if given is not None:
        parts = [g for g in given if g.area > 0]
    else:
        parts = [p for p in shapely.get_parts(geom) if p.geom_type == "Polygon" and p.area > 0]
    keys = []
    for p in parts:
        rp = p.representative_point()
        keys.append((round(rp.x, 9), round(rp.y, 9)))
    order = sorted(range(len(parts)), key=lambda k: keys[k])
    out = []
    for c, k in enumerate(order, start=1):
        poly = parts[k]
        holders = [r.index for r in regions if _covers(r.geometry, poly, tol)]
        out.append(
            TerrainComponent(
                name=f"{name}.{c}",
                terrain=name,
                index=c - 1,
                geometry=poly,
                region=holders[0] if len(holders) == 1 else None,
            )
        )
    return tuple(out)


def _covers(a: BaseGeometry, b: BaseGeometry, tol: float) -> bool:
    return bool(shapely.difference(b, a).area <= tol * max(b.length, 1.0))


def _point(geom: BaseGeometry) -> str:
    p = shapely.point_on_surface(geom)
    return f"({p.x:.4g}, {p.y:.4g})"


def _solid(geom: BaseGeometry, tol: float) -> BaseGeometry:
    """What is left of a geometry once slivers thinner than ``tol`` are eroded away."""
    return _polygonal(shapely.buffer(geom, -tol, join_style="mitre"))


def build_terrains(
    specs: Sequence[TerrainSpec],
    arena: Arena,
    *,
    tolerance: float = DEFAULT_TOLERANCE,
    resolution: int = DEFAULT_RESOLUTION,
) -> tuple[Terrain, ...]:
    """Build every terrain's geometry and components, and check that they tile the arena.

    Raises
    ------
    TerrainError
        Duplicate names; more than one 'rest' terrain; a terrain or region with no area in the
        arena; two terrains that overlap; or a part of the arena covered by none (each names the
        terrains and a point where it happens).
    """
    _check_arguments(specs, arena, tolerance, resolution)
    if not specs:
        raise TerrainError("at least one terrain is needed")
    names = [s.name for s in specs]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise TerrainError(
            f"terrain names must be unique; repeated: {', '.join(dupes)}", terrain=dupes[0]
        )
    rests = [s.name for s in specs if s.rest]
    if len(rests) > 1:
        # Located at the second: the first one is the rest, the second is one too many.
        raise TerrainError(
            f"only one terrain can be 'the rest of the arena'; got {rests}",
            terrain=rests[1],
            key="rest",
        )
    # Slivers below this width come from the polylines' tolerance, not from the user.
    sliver = 10.0 * tolerance + 1e-9

    regions: dict[str, tuple[Region, ...]] = {}
    geoms: dict[str, BaseGeometry] = {}
    for spec in specs:
        if spec.rest:
            continue
        if spec.geometry is not None:
            g = _polygonal(shapely.intersection(spec.geometry, arena.polygon))
            if _solid(g, sliver).is_empty:
                raise TerrainError(
                    f"terrain {spec.name!r}: its map has no area in the arena",
                    terrain=spec.name,
                    key="map",
                )
            regions[spec.name] = ()
            geoms[spec.name] = g
            continue
        rs = []
        for k, ineqs in enumerate(spec.regions):
            try:
                g = intersection_set(ineqs, arena, tolerance=tolerance, resolution=resolution)
            except TerrainError as exc:
                if exc.terrain is not None:
                    raise
                # A boundary that cannot be traced: the message names the inequality; the
                # fields add whose region it is.
                raise TerrainError(
                    exc.message, terrain=spec.name, region=k, key="regions"
                ) from None
            if _solid(g, sliver).is_empty:
                text = " and ".join(i.text for i in ineqs)
                raise TerrainError(
                    f"terrain {spec.name!r}, region {k} ({text}) has no area in the arena",
                    terrain=spec.name,
                    region=k,
                    key="regions",
                )
            rs.append(Region(spec.name, k, tuple(ineqs), g))
        regions[spec.name] = tuple(rs)
        geoms[spec.name] = _polygonal(shapely.unary_union([r.geometry for r in rs]))

    explicit = list(geoms)
    for i, a in enumerate(explicit):
        for b in explicit[i + 1 :]:
            overlap = _solid(shapely.intersection(geoms[a], geoms[b]), sliver)
            if not overlap.is_empty:
                # Located at the later terrain, the one that overlaps what came before.
                raise TerrainError(
                    f"terrains {a!r} and {b!r} overlap, for example at {_point(overlap)}"
                    f" (area {overlap.area:.3g} m^2)",
                    terrain=b,
                )
    union = shapely.unary_union(list(geoms.values())) if geoms else shapely.Polygon()
    left = _polygonal(shapely.difference(arena.polygon, union))
    if rests:
        if _solid(left, sliver).is_empty:
            raise TerrainError(
                f"terrain {rests[0]!r} ('the rest') has no area in the arena",
                terrain=rests[0],
                key="rest",
            )
        geoms[rests[0]] = left
        regions[rests[0]] = ()
    else:
        hole = _solid(left, sliver)
        if not hole.is_empty:
            raise TerrainError(
                f"terrains {', '.join(map(repr, names))} leave part of the arena uncovered, "
                f"for example at {_point(hole)} (area {hole.area:.3g} m^2); "
                "add a terrain with 'rest: true'"
            )

    out = []
    for spec in specs:
        geom = geoms[spec.name]
        given = None
        if spec.components is not None:
            given = [_polygonal(shapely.intersection(c, arena.polygon)) for c in spec.components]
        comps = _components(spec.name, geom, regions[spec.name], sliver, given)
        out.append(Terrain(spec.name, spec.rest, regions[spec.name], geom, comps, spec.kind))
    return tuple(out)


def _check_arguments(specs: object, arena: object, tolerance: object, resolution: object) -> None:
    """Refuse arguments of :func:`build_terrains` that are not what it takes (API misuse)."""
    if isinstance(specs, str) or not isinstance(specs, Sequence):
        raise ArgumentError(f"terrains must be a sequence of TerrainSpec, got {specs!r}")
    for k, spec in enumerate(specs):
        if not isinstance(spec, TerrainSpec):
            raise ArgumentError(f"terrains[{k}] must be a TerrainSpec, got {spec!r}")
    if not isinstance(arena, Arena):
        raise ArgumentError(f"arena must be an Arena, got {arena!r}")
    check_geometry_settings(tolerance, resolution, arena)


def component_table(terrains: Sequence[Terrain]) -> tuple[TerrainComponent, ...]:
    """Every terrain component of every terrain, in terrain order then component order."""
    return tuple(c for t in terrains for c in t.components)
