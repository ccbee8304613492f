"""GeoTIFF rasters: values whose pixels a CRS and an affine transform place on the Earth.

:func:`read_geotiff` reads band 1 of a GeoTIFF with rasterio (imported only here; ``pip install
'terracover[geo]'``) into a :class:`GeoRaster`: the values (row 0 the first row of the file,
the north edge of a north-up raster), the transform (rasterio's ``a, b, c, d, e, f``: pixel
``(col, row)`` corner at ``(a col + b row + c, d col + e row + f)``), the bounds and the CRS.
Label maps (terrain rasters) and raster densities both start from it.

Examples
--------
>>> import tempfile, pathlib, numpy as np
>>> path = pathlib.Path(tempfile.mkdtemp()) / "labels.tif"
>>> write_geotiff(path, np.array([[1, 2], [3, 4]], dtype=np.uint8),
...               (10.0, 0.0, 500000.0, 0.0, -10.0, 5000020.0), "EPSG:32631")
>>> r = read_geotiff(path)
>>> r.values.tolist(), r.bounds, r.crs
([[1, 2], [3, 4]], (500000.0, 5000000.0, 500020.0, 5000020.0), 'EPSG:32631')
>>> r.centres()[0].tolist()
[500005.0, 5000015.0]
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from terracover.errors import ArgumentError, ScenarioError
from terracover.geo.frame import geo_module

__all__ = ["GeoRaster", "read_geotiff", "write_geotiff"]

#: File suffixes read as GeoTIFF.
GEOTIFF_SUFFIXES = (".tif", ".tiff")


@dataclass(frozen=True, eq=False)
class GeoRaster:
    """Band 1 of a GeoTIFF and where its pixels are.

    ``values`` is ``(rows, cols)``; ``transform`` the six affine coefficients ``(a, b, c, d,
    e, f)`` taking (col, row) pixel corners to CRS coordinates; ``crs`` the CRS as text
    (``EPSG:nnnn`` where it has a code, else WKT); ``nodata`` the no-data value, if any.
    """

    values: NDArray[np.generic]
    transform: tuple[float, float, float, float, float, float]
    crs: str
    nodata: float | None = None

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.values.shape[0]), int(self.values.shape[1]))

    @property
    def axis_aligned(self) -> bool:
        """Whether the pixels are axis-aligned rectangles in the CRS (no rotation, no shear)."""
        a, b, _, d, e, _ = self.transform
        return b == 0.0 and d == 0.0 and a != 0.0 and e != 0.0

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(left, bottom, right, top)`` in CRS units: the box around every pixel corner."""
        rows, cols = self.shape
        corners = self.corners(np.array([0, cols, 0, cols]), np.array([0, 0, rows, rows]))
        return (
            float(corners[:, 0].min()),
            float(corners[:, 1].min()),
            float(corners[:, 0].max()),
            float(corners[:, 1].max()),
        )

    def corners(self, cols: NDArray[np.generic], rows: NDArray[np.generic]) -> NDArray[np.float64]:
        """``(n, 2)`` CRS coordinates of pixel corners ``(cols[k], rows[k])``."""
        a, b, c, d, e, f = self.transform
        col = np.asarray(cols, dtype=float)
        row = np.asarray(rows, dtype=float)
        return np.column_stack([a * col + b * row + c, d * col + e * row + f])

    def centres(self) -> NDArray[np.float64]:
        """``(rows * cols, 2)`` CRS coordinates of every pixel's centre, row by row."""
        rows, cols = self.shape
        rr, cc = np.mgrid[0:rows, 0:cols]
        return self.corners(cc.ravel() + 0.5, rr.ravel() + 0.5)


def read_geotiff(path: str | Path) -> GeoRaster:
    """Band 1 of the GeoTIFF at ``path`` with its transform and CRS.

    Raises
    ------
    ScenarioError
        The file is missing, not a GeoTIFF, or has no CRS or no transform.
    ArgumentError
        ``path`` not a path, or rasterio not installed (naming the ``geo`` extra).
    """
    if not isinstance(path, str | Path):
        raise ArgumentError(f"a GeoTIFF's path must be a str or Path, got {path!r}")
    path = Path(path)
    source = str(path)
    if not path.exists():
        raise ScenarioError("map file does not exist", source)
    rasterio = geo_module("rasterio")
    try:
        with rasterio.open(path) as src:
            values = src.read(1)
            crs = src.crs
            transform = tuple(float(v) for v in tuple(src.transform)[:6])
            nodata = src.nodata
            georeferenced = src.transform != rasterio.Affine.identity()
    except rasterio.errors.RasterioError as exc:
        raise ScenarioError(f"not a readable GeoTIFF: {exc}", source) from None
    if crs is None:
        raise ScenarioError("the GeoTIFF has no CRS (nothing says where its pixels are)", source)
    if not georeferenced:
        raise ScenarioError("the GeoTIFF has no transform (nothing places its pixels)", source)
    epsg = crs.to_epsg()
    text = f"EPSG:{epsg}" if epsg is not None else crs.to_wkt()
    a, b, c, d, e, f = transform
    return GeoRaster(values, (a, b, c, d, e, f), text, None if nodata is None else float(nodata))


def write_geotiff(
    path: str | Path,
    values: NDArray[np.generic],
    transform: tuple[float, float, float, float, float, float],
    crs: str,
) -> None:
    """Write a one-band GeoTIFF (deflate-compressed), e.g. a label map made by a script."""
    rasterio = geo_module("rasterio")
    arr = np.asarray(values)
    if arr.ndim != 2:
        raise ArgumentError(f"values must be a 2-D array, got shape {arr.shape}")
    with rasterio.open(
        Path(path),
        "w",
        driver="GTiff",
        height=arr.shape[0],
        width=arr.shape[1],
        count=1,
        dtype=arr.dtype,
        crs=crs,
        transform=rasterio.Affine(*transform),
        compress="deflate",
    ) as dst:
        dst.write(arr, 1)
