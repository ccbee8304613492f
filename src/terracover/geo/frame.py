"""The local metric frame of a geographic site: WGS 84 longitude/latitude <-> metres.

A :class:`GeoFrame` is a projected CRS in metres (``crs``) shifted so that its origin
(``lon``, ``lat``) is ``(0, 0)``: x east, y north, in metres, as every other part of terracover
expects. ``crs: local`` is the azimuthal equidistant projection centred on the origin (distances
from the origin are true; over a site of a few kilometres every distance is within a few parts
per million of the true one), ``crs: utm`` the UTM zone of the origin (``EPSG:326zz`` north,
``EPSG:327zz`` south; zone ``floor((lon + 180) / 6) + 1``), and any other value a projected CRS
in metres that pyproj knows (``EPSG:32630``, ``EPSG:2056``...), whose coordinates pass through
with only the origin's shift.

pyproj is imported only when a frame transforms points; without it (``pip install
'terracover[geo]'``) a frame is refused with one error saying so.

Examples
--------
>>> import numpy as np
>>> frame = GeoFrame(lon=-4.5, lat=48.3)
>>> xy = frame.to_metres([[-4.5, 48.3], [-4.5, 48.309]])
>>> np.round(xy, 3).tolist()
[[0.0, 0.0], [0.0, 1000.766]]
>>> back = frame.to_lonlat(xy)
>>> bool(np.abs(back - [[-4.5, 48.3], [-4.5, 48.309]]).max() < 1e-12)
True
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from terracover.errors import ArgumentError
from terracover.settings import SettingError, setting, validate

__all__ = [
    "GEO_EXTRA",
    "LONLAT",
    "GeoFrame",
    "check_lonlat",
    "crs_code",
    "geo_module",
    "is_lonlat",
    "transform_points",
]

#: What to install for geographic input.
GEO_EXTRA = "pip install 'terracover[geo]'"
#: WGS 84 longitude/latitude (the CRS of GeoJSON, RFC 7946), in (lon, lat) order.
LONLAT = "OGC:CRS84"


def geo_module(name: str) -> Any:
    """Import ``pyproj`` or ``rasterio``, or raise one error naming the ``geo`` extra."""
    import importlib

    try:
        return importlib.import_module(name)
    except ImportError:
        raise ArgumentError(
            f"geographic maps need {name}, which is not installed: {GEO_EXTRA}"
        ) from None


@functools.lru_cache(maxsize=64)
def _crs(text: str) -> Any:
    pyproj = geo_module("pyproj")
    try:
        return pyproj.CRS.from_user_input(text)
    except pyproj.exceptions.CRSError as exc:
        raise ArgumentError(f"unknown CRS {text!r}: {exc}") from None


@functools.lru_cache(maxsize=64)
def _transformer(source: str, target: str) -> Any:
    pyproj = geo_module("pyproj")
    return pyproj.Transformer.from_crs(_crs(source), _crs(target), always_xy=True)


def transform_points(points: ArrayLike, source: str, target: str) -> NDArray[np.float64]:
    """``(n, 2)`` points from CRS ``source`` to CRS ``target`` (x/lon first in both)."""
    pts = _point(points, "points")
    if source == target:
        return pts
    x, y = _transformer(source, target).transform(pts[:, 0], pts[:, 1])
    return np.column_stack([np.asarray(x, dtype=float), np.asarray(y, dtype=float)])


def crs_code(crs: str) -> int | None:
    """The EPSG code of ``crs`` (``"urn:ogc:def:crs:EPSG::32630"`` -> 32630), if it has one."""
    code = _crs(crs).to_epsg()
    return None if code is None else int(code)


def is_lonlat(crs: str) -> bool:
    """Whether ``crs`` is geographic (degrees of longitude and latitude)."""
    return bool(_crs(crs).is_geographic)


def _metric_reason(crs: str) -> str | None:
    """Why ``crs`` is not a projected CRS in metres, or ``None`` when it is one."""
    try:
        c = _crs(crs)
    except ArgumentError as exc:
        return exc.message
    if not c.is_projected:
        return f"{crs!r} is not projected (it is in {c.axis_info[0].unit_name}s)"
    units = {a.unit_name for a in c.axis_info}
    if not units <= {"metre", "meter"}:
        return f"{crs!r} is in {', '.join(sorted(units))}, not metres"
    return None


def _point(value: ArrayLike, what: str) -> NDArray[np.float64]:
    try:
        arr = np.array(value, dtype=float).reshape(-1, 2)
    except (TypeError, ValueError) as exc:
        raise ArgumentError(f"{what} must be an (n, 2) array of numbers: {exc}") from None
    if not np.isfinite(arr).all():
        raise ArgumentError(f"{what} must be finite")
    return arr


def check_lonlat(points: ArrayLike) -> str | None:
    """Why ``points`` are not (lon, lat) degrees, or ``None`` if every one is in range.

    Examples
    --------
    >>> check_lonlat([[10.0, 45.0]]) is None
    True
    >>> check_lonlat([[512000.0, 5300000.0]])
    'longitude 512000 out of -180..180'
    """
    arr = _point(points, "points")
    for k, (name, limit) in enumerate((("longitude", 180.0), ("latitude", 90.0))):
        bad = np.flatnonzero(np.abs(arr[:, k]) > limit)
        if len(bad):
            return f"{name} {arr[bad[0], k]:g} out of {-limit:g}..{limit:g}"
    return None


@dataclass(frozen=True)
class GeoFrame:
    """A site's metric frame: a projected CRS in metres with its origin moved to (0, 0).

    Raises
    ------
    ArgumentError
        A ``crs`` that is not ``local``, ``utm`` or a projected CRS in metres, an origin out of
        range, or (when transforming) no origin or no pyproj.
    """

    crs: str = setting(
        "local",
        "The metric frame: 'local' (azimuthal equidistant centred on the origin), 'utm' (the "
        "UTM zone of the origin) or a projected CRS in metres ('EPSG:32630'), whose "
        "coordinates pass through shifted by the origin.",
        kind="string",
    )
    lon: float | None = setting(
        None,
        "Longitude of the frame's origin (x = y = 0); default: the centre of the maps' bounds.",
        unit="deg",
        kind="number",
        minimum=-180.0,
        maximum=180.0,
    )
    lat: float | None = setting(
        None,
        "Latitude of the frame's origin; default: the centre of the maps' bounds.",
        unit="deg",
        kind="number",
        minimum=-90.0,
        maximum=90.0,
    )
    lonlat: bool = setting(
        True,
        "Trajectory files get two more columns, lon and lat (deg, WGS 84), for GIS tools.",
    )

    def __post_init__(self) -> None:
        validate(self)
        if self.crs not in ("local", "utm"):
            reason = _metric_reason(self.crs)
            if reason is not None:
                raise SettingError(
                    type(self),
                    "crs",
                    f"expected 'local', 'utm' or a projected CRS in metres, found {reason}",
                )
        if (self.lon is None) != (self.lat is None):
            missing = "lat" if self.lat is None else "lon"
            raise SettingError(
                type(self), missing, "expected both lon and lat of the origin, or neither"
            )

    def with_origin(self, lon: float, lat: float) -> GeoFrame:
        """The same frame with its origin at (``lon``, ``lat``) if it has none yet."""
        if self.lon is not None:
            return self
        return dataclasses.replace(self, lon=float(lon), lat=float(lat))

    @property
    def origin(self) -> tuple[float, float]:
        """(lon, lat) of the origin (deg)."""
        if self.lon is None or self.lat is None:
            raise ArgumentError("the frame has no origin yet (give it lon and lat)")
        return (self.lon, self.lat)

    @property
    def projected(self) -> str:
        """The projected CRS (a PROJ string, or the given CRS) whose metres the frame shifts."""
        lon, lat = self.origin
        if self.crs == "local":
            return (
                f"+proj=aeqd +lat_0={lat!r} +lon_0={lon!r} +x_0=0 +y_0=0 +datum=WGS84 "
                "+units=m +no_defs +type=crs"
            )
        if self.crs == "utm":
            zone = min(math.floor((lon + 180.0) / 6.0) + 1, 60)
            return f"EPSG:{(32600 if lat >= 0 else 32700) + zone}"
        return self.crs

    @property
    def offset(self) -> NDArray[np.float64]:
        """The origin in the projected CRS (m): what is subtracted to give frame coordinates."""
        return _offset(self.projected, self.origin)

    def to_metres(self, lonlat: ArrayLike) -> NDArray[np.float64]:
        """``(n, 2)`` (lon, lat) degrees -> ``(n, 2)`` frame metres."""
        return self.from_crs(lonlat, LONLAT)

    def to_lonlat(self, xy: ArrayLike) -> NDArray[np.float64]:
        """``(n, 2)`` frame metres -> ``(n, 2)`` (lon, lat) degrees (WGS 84)."""
        return transform_points(_point(xy, "xy") + self.offset, self.projected, LONLAT)

    def from_crs(self, points: ArrayLike, crs: str) -> NDArray[np.float64]:
        """``(n, 2)`` points in ``crs`` -> frame metres (the frame's own CRS only shifts)."""
        return transform_points(points, crs, self.projected) - self.offset

    def metadata(self) -> dict[str, Any]:
        """The frame as JSON data for a run's outputs (``summary.json``, trajectory metadata)."""
        c = _crs(self.projected)
        epsg = c.to_epsg()
        return {
            "crs": self.crs,
            "projected_crs": self.projected,
            "epsg": epsg,
            "origin_lon": self.origin[0],
            "origin_lat": self.origin[1],
            "origin_projected": self.offset.tolist(),
            "axes": "x east, y north (m), from the origin",
        }


@functools.lru_cache(maxsize=64)
def _offset(projected: str, origin: tuple[float, float]) -> NDArray[np.float64]:
    x, y = _transformer(LONLAT, projected).transform(origin[0], origin[1])
    out = np.array([float(x), float(y)])
    out.setflags(write=False)
    return out
