"""Density rasters from files: grayscale PNG, ``.npy`` arrays and GeoTIFF.

:func:`read_density_raster` reads the pixel values (row 0 at the top of the image, as for the
terrain label images of :mod:`terracover.io.maps`) and, where the file carries them, the
extent and CRS name; :class:`~terracover.world.raster_density.RasterDensity` checks the values.
Which function reads a file is chosen by its suffix in :data:`READERS`; a GeoTIFF is read by
:mod:`terracover.geo` and placed in a geographic site's frame (:func:`read_geotiff_density`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from terracover.errors import ArgumentError, ScenarioError
from terracover.world.arena import Arena

if TYPE_CHECKING:
    from terracover.geo.frame import GeoFrame

__all__ = ["READERS", "DensityImage", "read_density_raster", "read_geotiff_density"]


@dataclass(frozen=True, eq=False)
class DensityImage:
    """What a density file holds: pixel values, and the extent and CRS if it says them."""

    values: NDArray[np.float64]
    extent: Arena | None = None
    crs: str | None = None


def _npy(path: Path) -> DensityImage:
    source = str(path)
    try:
        arr = np.load(path, allow_pickle=False)
    except (ValueError, OSError) as exc:
        raise ScenarioError(f"not a readable .npy array: {exc}", source) from None
    if arr.ndim != 2 or not (np.issubdtype(arr.dtype, np.number) or arr.dtype == np.bool_):
        raise ScenarioError(
            f"expected a 2-D array of real numbers (rows, columns), found {arr.dtype} {arr.shape}",
            source,
        )
    if np.issubdtype(arr.dtype, np.complexfloating):
        raise ScenarioError(f"expected real numbers, found {arr.dtype}", source)
    return DensityImage(arr.astype(np.float64))


def _png(path: Path) -> DensityImage:
    """A grayscale image's values as they are stored (8 or 16 bits, or float): no scaling."""
    from PIL import Image, UnidentifiedImageError

    source = str(path)
    try:
        with Image.open(path) as img:
            mode = img.mode
            if mode in ("L", "LA", "I", "F") or mode.startswith("I;16"):
                arr = np.asarray(img.getchannel(0) if mode == "LA" else img)
            else:
                arr = np.asarray(img.convert("RGB"))
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        raise ScenarioError(f"image does not load: {exc}", source) from None
    if arr.ndim == 3:  # colour: accepted only if every pixel is a grey
        grey = (arr[..., 0] == arr[..., 1]) & (arr[..., 1] == arr[..., 2])
        if not grey.all():
            row, col = (int(v) for v in np.argwhere(~grey)[0])
            c = "#{:02x}{:02x}{:02x}".format(*(int(v) for v in arr[row, col]))
            raise ScenarioError(
                f"expected a grayscale image, found the colour {c} at row {row}, column {col}",
                source,
            )
        arr = arr[..., 0]
    return DensityImage(arr.astype(np.float64))


def read_geotiff_density(path: Path, frame: GeoFrame | None = None) -> DensityImage:
    """A GeoTIFF's first band placed in a geographic site's ``frame`` (its extent in frame
    metres, its CRS).

    The pixels stay rectangles only in the CRS they were made in, so the GeoTIFF must be in the
    frame's projected CRS (``geo.crs``: e.g. its UTM zone, or the same EPSG code), with
    axis-aligned pixels; no-data pixels weigh 0.

    Raises
    ------
    ScenarioError
        No ``frame`` (a scenario without ``geo``), a file GDAL cannot read, rotated pixels, or
        a CRS other than the frame's.
    """
    source = str(path)
    if frame is None:
        raise ScenarioError("a GeoTIFF density needs a 'geo' section (the site's frame)", source)
    from terracover.geo.frame import geo_module
    from terracover.geo.geotiff import read_geotiff

    raster = read_geotiff(path)
    if not raster.axis_aligned:
        raise ScenarioError("the GeoTIFF's pixels are rotated or sheared; warp it first", source)
    pyproj = geo_module("pyproj")
    if pyproj.CRS.from_user_input(raster.crs) != pyproj.CRS.from_user_input(frame.projected):
        raise ScenarioError(
            f"the GeoTIFF is in {raster.crs}, the site's frame in {frame.projected}: its pixels "
            "are rectangles only in its own CRS; set geo.crs to it, or reproject the file "
            "(gdalwarp -t_srs)",
            source,
        )
    values = np.asarray(raster.values, dtype=np.float64)
    if raster.nodata is not None:
        values = np.where(values == raster.nodata, 0.0, values)
    a, _, _, _, e, _ = raster.transform
    values = values[:, ::-1] if a < 0 else values
    values = values[::-1] if e > 0 else values  # row 0 at the top (north)
    left, bottom, right, top = raster.bounds
    dx, dy = (float(v) for v in frame.offset)
    extent = Arena(left - dx, right - dx, bottom - dy, top - dy)
    return DensityImage(np.ascontiguousarray(values), extent, raster.crs)


#: The reader of each file suffix (lower case).
READERS: dict[str, Callable[[Path, GeoFrame | None], DensityImage]] = {
    ".png": lambda path, frame: _png(path),
    ".npy": lambda path, frame: _npy(path),
    ".tif": read_geotiff_density,
    ".tiff": read_geotiff_density,
}


def read_density_raster(path: str | Path, frame: GeoFrame | None = None) -> DensityImage:
    """The pixel values of a density raster file (row 0 at the top), by its suffix; a GeoTIFF
    is placed in a geographic site's ``frame`` (:func:`read_geotiff_density`).

    Raises
    ------
    ScenarioError
        The file is missing, of an unknown kind, unreadable, or not a 2-D grayscale raster.
    ArgumentError
        ``path`` is not a path.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     np.save(f"{tmp}/heat.npy", np.array([[0, 1], [2, 3]]))
    ...     read_density_raster(f"{tmp}/heat.npy").values.tolist()
    [[0.0, 1.0], [2.0, 3.0]]
    """
    if not isinstance(path, str | Path):
        raise ArgumentError(f"a density file's path must be a str or Path, got {path!r}")
    path = Path(path)
    source = str(path)
    reader = READERS.get(path.suffix.lower())
    if reader is None:
        raise ScenarioError(
            f"expected a density raster ending in {', '.join(READERS)}, found {path.name!r}",
            source,
        )
    if not path.is_file():
        raise ScenarioError("density file does not exist", source)
    return reader(path, frame)
