"""Density rasters from files: grayscale PNG, ``.npy`` arrays and GeoTIFF.

:func:`read_density_raster` reads the pixel values (row 0 at the top of the image, as for the
terrain label images of :mod:`terracover.io.maps`) and, where the file carries them, the
extent and CRS name; :class:`~terracover.world.raster_density.RasterDensity` checks the values.
Which function reads a file is chosen by its suffix in :data:`READERS`; GeoTIFF reading is
:mod:`terracover.geo`'s and is looked up in :func:`read_geotiff_density`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from terracover.errors import ArgumentError, ScenarioError
from terracover.world.arena import Arena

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


def read_geotiff_density(path: Path) -> DensityImage:
    """A GeoTIFF's first band, with its extent and CRS: the reader of :mod:`terracover.geo`.

    Raises
    ------
    ScenarioError
        Always, until the GeoTIFF reader of :mod:`terracover.geo` is installed here.
    """
    raise ScenarioError(
        "GeoTIFF densities need terracover's GeoTIFF reader (terracover.geo), which this "
        "version does not have; save the raster as .npy or a grayscale PNG",
        str(path),
    )


#: The reader of each file suffix (lower case).
READERS: dict[str, Callable[[Path], DensityImage]] = {
    ".png": _png,
    ".npy": _npy,
    ".tif": read_geotiff_density,
    ".tiff": read_geotiff_density,
}


def read_density_raster(path: str | Path) -> DensityImage:
    """The pixel values of a density raster file (row 0 at the top), by its suffix.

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
    return reader(path)
