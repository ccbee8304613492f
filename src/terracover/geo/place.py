"""Maps placed in a site's frame: GeoJSON in lon/lat (or a named CRS) and GeoTIFF label maps.

GeoJSON is WGS 84 longitude/latitude (RFC 7946); a file may instead name a projected CRS in
metres with the older ``"crs": {"type": "name", "properties": {"name": "EPSG:32630"}}`` member.
A lon/lat file whose coordinates are out of range (metres, most likely) is refused with the
first coordinate at fault.

Projecting a polygon moves its vertices; its edges stay straight between them. A straight edge
in lon/lat is a slightly curved line in metres, so edges are first cut into pieces of at most
:data:`SEGMENT` (1e-4 deg, about 11 m, in lon/lat; 10 m in a projected CRS). Measured at 48.3 deg
N (``local`` frame; ``python -m benchmarks.geo``): an 1,800 m diagonal edge in lon/lat bows
67 mm from its chord, an 18 m one 7 micrometres; from UTM to ``local`` a 1,400 m edge bows
0.5 mm, a 14 m one 5e-8 m.
Coordinates already in the frame's own CRS are only shifted by its origin (no cutting).

Examples
--------
>>> import shapely
>>> from terracover.geo.frame import GeoFrame
>>> frame = GeoFrame(lon=10.0, lat=45.0)
>>> square = shapely.box(10.0, 45.0, 10.001, 45.001)
>>> placed = project_geometry(square, frame, "OGC:CRS84")
>>> round(placed.area), len(placed.exterior.coords) > 5
(8762, True)
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from terracover.errors import ArgumentError, ScenarioError
from terracover.geo.frame import LONLAT, GeoFrame, check_lonlat, crs_code, is_lonlat
from terracover.geo.geotiff import GeoRaster
from terracover.world.arena import Arena

__all__ = ["SEGMENT", "crs_of_geojson", "geojson_crs_bounds", "project_geometry", "raster_extent"]

#: Longest edge piece before projecting: in degrees for lon/lat, in metres otherwise.
SEGMENT = {"deg": 1e-4, "m": 10.0}


def crs_of_geojson(path: Path) -> str:
    """The CRS a GeoJSON file is in: its ``crs`` member's name, else WGS 84 lon/lat.

    Raises
    ------
    ScenarioError
        A ``crs`` member that names no CRS, or a lon/lat file with out-of-range coordinates.
    """
    source = str(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError):
        return LONLAT  # read_vector_map reports what is wrong with the file
    member = data.get("crs") if isinstance(data, dict) else None
    if member is None:
        return LONLAT
    name = member.get("properties", {}).get("name") if isinstance(member, dict) else None
    if not isinstance(name, str):
        raise ScenarioError(
            "expected 'crs' to be {type: name, properties: {name: 'EPSG:nnnn'}}", source
        )
    try:
        epsg = crs_code(name)
    except ArgumentError as exc:
        raise ScenarioError(exc.message, source) from None
    return name if epsg is None else f"EPSG:{epsg}"  # so that the frame's own CRS is seen


def geojson_crs_bounds(geoms: dict[str, BaseGeometry], crs: str, source: str) -> None:
    """Refuse geometries said to be lon/lat whose coordinates are not (naming the first)."""
    if not is_lonlat(crs):
        return
    for name, geom in geoms.items():
        reason = check_lonlat(shapely.get_coordinates(geom))
        if reason is not None:
            raise ScenarioError(
                f"the coordinates of terrain {name!r} are not longitude/latitude ({reason}); "
                "GeoJSON is WGS 84 lon/lat (RFC 7946): reproject the file, or name its "
                "projected CRS in a 'crs' member ({type: name, properties: {name: "
                "'EPSG:nnnn'}})",
                source,
            )


def project_geometry(geom: BaseGeometry, frame: GeoFrame, crs: str) -> BaseGeometry:
    """``geom`` (in ``crs``) in the frame's metres, edges cut to :data:`SEGMENT` first.

    Raises
    ------
    ArgumentError
        The projected polygon is not valid (a map far larger than a site), or no pyproj.
    """
    if crs != frame.projected:
        geom = shapely.segmentize(geom, SEGMENT["deg" if is_lonlat(crs) else "m"])

    def move(points: NDArray[np.float64]) -> NDArray[np.float64]:
        return frame.from_crs(points, crs)

    out = shapely.transform(geom, move)
    if not shapely.is_valid(out):
        raise ArgumentError(
            f"the map is not a valid polygon once projected: {shapely.is_valid_reason(out)}"
        )
    return out


def raster_extent(raster: GeoRaster, source: str) -> tuple[Arena, NDArray[Any]]:
    """Where an axis-aligned raster lies in its CRS, and its values turned north-up.

    Raises
    ------
    ScenarioError
        A rotated or sheared raster.
    """
    if not raster.axis_aligned:
        raise ScenarioError(
            f"expected a GeoTIFF with axis-aligned pixels, found the transform "
            f"{list(raster.transform)} (rotated or sheared)",
            source,
        )
    a, _, _, _, e, _ = raster.transform
    values = raster.values
    if a < 0:
        values = values[:, ::-1]
    if e > 0:
        values = values[::-1, :]
    left, bottom, right, top = raster.bounds
    return Arena(left, right, bottom, top), values
