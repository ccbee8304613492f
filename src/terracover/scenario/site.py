"""Reading a geographic site: the ``geo`` section, maps in lon/lat or a CRS, and the arena.

Part of :func:`terracover.scenario.parse.parse_scenario`. With a ``geo`` section, map terrains
(GeoJSON) and a label ``raster`` (GeoTIFF) are read in their own CRS, the frame's origin is
the centre of their lon/lat bounds unless ``geo`` gives it, and each map is projected into the
frame (:mod:`terracover.geo.place`). The arena is ``arena`` (frame metres) if given, else
``geo.area`` (a lon/lat box; the arena is the rectangle around it in metres), else the maps'
bounds in metres widened by ``geo.margin``. A map that does not overlap the arena is refused.
Inequality regions, the team and the density are in frame metres (x east, y north from the
origin).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from terracover.errors import ArgumentError, ScenarioError, TerrainError
from terracover.geo.frame import LONLAT, GeoFrame, transform_points
from terracover.geo.geotiff import GEOTIFF_SUFFIXES, read_geotiff
from terracover.geo.place import (
    SEGMENT,
    crs_of_geojson,
    geojson_crs_bounds,
    project_geometry,
    raster_extent,
)
from terracover.io.maps import read_vector_map, value_labels
from terracover.scenario.reader import Reader
from terracover.scenario.yamlsource import Path
from terracover.settings import SettingError, keys_of
from terracover.world.arena import Arena
from terracover.world.terrain import TerrainSpec

__all__ = ["GeoSite"]


@dataclass
class GeoSite:
    """The ``geo`` section while a scenario is read: its frame and where each map came from."""

    frame: GeoFrame
    margin: float
    area: dict[str, float] | None
    #: terrain name -> (the CRS of its geometry, the key path of its file)
    origins: dict[str, tuple[str, Path]] = field(default_factory=dict)

    @classmethod
    def read(cls, r: Reader, value: Any) -> GeoSite:
        p: Path = ("geo",)
        t = r.table(p, value, "geo")
        kwargs = {k.field: r.value(p, "geo", t, k.name) for k in keys_of(GeoFrame)}
        try:
            frame = GeoFrame(**kwargs)
        except SettingError as exc:
            raise r.fail((*p, exc.field), exc.reason) from None
        except ArgumentError as exc:
            raise r.fail(p, exc.message) from None
        area = None
        if "area" in t:
            ap: Path = (*p, "area")
            a = r.table(ap, t["area"], "area")
            area = {k: r.value(ap, "area", a, k) for k in ("west", "east", "south", "north")}
            for low, high in (("west", "east"), ("south", "north")):
                if not area[low] < area[high]:
                    raise r.fail(
                        (*ap, high),
                        f"expected {high} > {low}, found {high} {area[high]!r} and {low} "
                        f"{area[low]!r}",
                    )
        return cls(frame, r.value(p, "geo", t, "margin"), area)

    # -- the maps, read in their own CRS (hooks of terracover.scenario.terrains)
    def read_vector(self, r: Reader, path: Path, file: FsPath, terrain: str) -> dict[str, Any]:
        """The polygons of a GeoJSON map by terrain, remembering its CRS for ``terrain``."""
        if file.suffix.lower() == ".wkt":
            raise r.fail(path, "expected a GeoJSON map in a geo site (a WKT file has no CRS)")
        try:
            maps = read_vector_map(file)
            crs = crs_of_geojson(file)
            geojson_crs_bounds(maps, crs, file.name)
        except ScenarioError as exc:
            raise r.fail(path, exc.message + (f" ({exc.where})" if exc.where else "")) from None
        except ArgumentError as exc:  # no pyproj
            raise r.fail(path, exc.message) from None
        self.origins[terrain] = (crs, path)
        return maps

    def read_raster(
        self, r: Reader, path: Path, file: FsPath, values: dict[str, int] | None
    ) -> tuple[Any, list[str], Arena]:
        """A GeoTIFF's labels, terrain names and extent in its CRS (remembered per terrain)."""
        if file.suffix.lower() not in GEOTIFF_SUFFIXES:
            raise r.fail(
                path,
                "expected a GeoTIFF (.tif) label map in a geo site (its CRS "
                f"places it), found {file.name!r}",
            )
        if not values:
            raise r.fail(path[:-1], "a GeoTIFF map needs 'values' (terrain: integer)")
        try:
            raster = read_geotiff(file)
            extent, grid = raster_extent(raster, file.name)
            labels, names = value_labels(grid, values, file.name)
        except (ScenarioError, ArgumentError) as exc:
            raise r.fail(path, exc.message) from None
        for name in names:
            self.origins[name] = (raster.crs, path)
        return labels, names, extent

    # -- the frame, the maps in it, and the arena
    def place(
        self, r: Reader, terrains: tuple[TerrainSpec, ...], arena: Arena | None
    ) -> tuple[GeoFrame, Arena, tuple[TerrainSpec, ...]]:
        """The frame (with its origin), the arena, and the terrains in frame metres."""
        try:
            frame = self._frame(terrains)
            placed = tuple(self._project(r, t, frame) for t in terrains)
            arena = self._arena(r, arena, frame, placed)
        except ArgumentError as exc:
            raise r.fail(("geo",), exc.message) from None
        for t in placed:
            if t.name in self.origins and t.geometry is not None:
                inside = shapely.intersection(t.geometry, arena.polygon).area
                if not inside > 0:
                    x0, y0, x1, y1 = t.geometry.bounds
                    raise r.fail(
                        self.origins[t.name][1],
                        f"the map of terrain {t.name!r} does not overlap the arena: it lies in "
                        f"x {x0:.6g}..{x1:.6g}, y {y0:.6g}..{y1:.6g} m, the arena in x "
                        f"{arena.xmin:.6g}..{arena.xmax:.6g}, y {arena.ymin:.6g}..{arena.ymax:.6g}"
                        " m (frame metres)",
                    )
        return frame, arena, placed

    def _frame(self, terrains: tuple[TerrainSpec, ...]) -> GeoFrame:
        if self.frame.lon is not None:
            return self.frame
        corners = [
            transform_points(_corners(t.geometry), self.origins[t.name][0], LONLAT)
            for t in terrains
            if t.name in self.origins and t.geometry is not None
        ]
        if not corners:
            raise ArgumentError("expected lon and lat of the origin (there is no map to centre on)")
        pts = np.vstack(corners)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        return self.frame.with_origin(*(0.5 * (lo + hi)).tolist())

    def _project(self, r: Reader, spec: TerrainSpec, frame: GeoFrame) -> TerrainSpec:
        if spec.name not in self.origins or spec.geometry is None:
            return spec
        crs, path = self.origins[spec.name]

        def move(g: BaseGeometry) -> BaseGeometry:
            return project_geometry(g, frame, crs)

        try:
            components = None if spec.components is None else tuple(map(move, spec.components))
            return TerrainSpec(spec.name, geometry=move(spec.geometry), components=components)
        except (ArgumentError, TerrainError) as exc:
            raise r.fail(path, str(exc)) from None

    def _arena(
        self, r: Reader, arena: Arena | None, frame: GeoFrame, placed: tuple[TerrainSpec, ...]
    ) -> Arena:
        if arena is not None:
            if self.area is not None:
                raise r.fail(("geo", "area"), "expected either 'arena' or 'geo.area', found both")
            return arena
        if self.area is not None:
            a = self.area
            box = shapely.box(a["west"], a["south"], a["east"], a["north"])
            edge = frame.to_metres(shapely.get_coordinates(shapely.segmentize(box, SEGMENT["deg"])))
            x0, y0 = edge.min(axis=0)
            x1, y1 = edge.max(axis=0)
            return Arena(float(x0), float(x1), float(y0), float(y1))
        maps = [t.geometry for t in placed if t.name in self.origins and t.geometry is not None]
        if not maps:
            raise r.fail(
                ("geo",), "expected 'arena' or 'geo.area' (there is no map to take the arena from)"
            )
        x0, y0, x1, y1 = shapely.unary_union(maps).bounds
        m = self.margin
        return Arena(x0 - m, x1 + m, y0 - m, y1 + m)


def _corners(geom: BaseGeometry) -> Any:
    x0, y0, x1, y1 = geom.bounds
    return np.array([[x0, y0], [x1, y0], [x0, y1], [x1, y1]])
