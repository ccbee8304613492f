"""Reading the terrains of a scenario: inequality regions, map files and label rasters.

Part of :func:`terracover.scenario.parse.parse_scenario`: ``terrains`` (each a union of
regions of inequalities, the rest of the arena, or polygons from a GeoJSON/WKT map) or a
``raster`` label image. Every error is located at the key at fault.
"""

from __future__ import annotations

from pathlib import Path as FsPath
from typing import TYPE_CHECKING, Any

from terracover.errors import ArgumentError, ExpressionError, ScenarioError, TerrainError
from terracover.expr import Inequality, parse_inequality
from terracover.scenario.limits import LIMITS
from terracover.scenario.reader import Reader
from terracover.scenario.yamlsource import Path
from terracover.settings import Key
from terracover.world.arena import Arena
from terracover.world.terrain import TerrainSpec

if TYPE_CHECKING:
    from terracover.scenario.site import GeoSite

__all__ = ["raster_extent", "raster_section", "terrains_section"]


def _inequality(r: Reader, path: Path, value: Any) -> Inequality:
    text = r.string(path, value, "an inequality such as 'x >= 0' (a string)")
    try:
        return parse_inequality(text)
    except ExpressionError as exc:
        raise r.fail(path, f"invalid inequality: {exc}") from None


def _map_file(r: Reader, path: Path, value: Any, base: FsPath | None) -> FsPath:
    text = r.string(path, value, "a file name")
    if base is None:
        raise r.fail(path, "map files need a scenario file to be relative to; load it from a file")
    return base / text


def _map_terrain(
    r: Reader,
    p: Path,
    name: str,
    value: Any,
    base: FsPath | None,
    sources: dict[str, Any],
    site: GeoSite | None = None,
) -> TerrainSpec:
    from terracover.io.maps import read_vector_map

    mp: Path = (*p, "map")
    t = r.table(mp, value, "map")
    file = _map_file(r, (*mp, "file"), t["file"], base)
    feature = r.value(mp, "map", t, "feature")
    if site is not None:  # a geographic site: the map is in lon/lat (or its own CRS)
        maps = site.read_vector(r, (*mp, "file"), file, name)
    else:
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


def raster_extent(r: Reader, p: Path, t: dict[str, Any], arena: Arena) -> Arena:
    """Where the raster of section ``p`` lies: its ``extent`` (sides default to the arena's)."""
    if "extent" not in t:
        return arena
    e = r.table((*p, "extent"), t["extent"], "arena")
    vals = {
        k: r.number((*p, "extent", k), e.get(k, getattr(arena, k)))
        for k in ("xmin", "xmax", "ymin", "ymax")
    }
    try:
        return Arena(**vals)
    except ArgumentError as exc:
        raise r.fail((*p, "extent"), exc.message) from None


def raster_section(
    r: Reader,
    value: Any,
    arena: Arena | None,
    base: FsPath | None,
    sources: dict[str, Any],
    site: GeoSite | None = None,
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
    if site is not None and "extent" in t:
        raise r.fail((*p, "extent"), "expected no 'extent' in a geo site (the GeoTIFF places it)")
    extent = raster_extent(r, p, t, arena) if arena is not None else None
    connectivity = r.value(p, "raster", t, "connectivity")
    if connectivity not in (4, 8):
        raise r.fail((*p, "connectivity"), f"expected 4 or 8, found {connectivity}")
    if site is not None:
        labels, names, extent = site.read_raster(r, (*p, "file"), file, values)
    elif file.suffix.lower() in (".tif", ".tiff"):
        raise r.fail((*p, "file"), "a GeoTIFF label map needs a 'geo' section (the site's frame)")
    try:
        if site is None:
            labels, names = load_label_image(file, colors=colors, values=values)
        assert extent is not None
        specs = raster_terrains(labels, names, extent, connectivity=connectivity, source=str(file))
    except ScenarioError as exc:
        raise r.fail((*p, "file"), exc.message) from None
    sources["raster"] = dict(t)
    return tuple(specs)


def terrains_section(
    r: Reader,
    value: Any,
    base: FsPath | None = None,
    sources: dict[str, Any] | None = None,
    site: GeoSite | None = None,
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
            out.append(_map_terrain(r, p, name, t["map"], base, sources, site))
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
