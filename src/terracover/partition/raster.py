"""Owner rasters: a partition sampled on a regular grid, whichever backend made it.

A raster here is ``nx`` by ``ny`` equal rectangles covering an extent
``(xmin, xmax, ymin, ymax)`` (matplotlib's ``imshow`` order); its array is ``(ny, nx)`` with row
0 at ``ymin`` (``imshow(..., origin="lower")``). Raster cells are indexed like the ``grid``
backend's: centre of column ``c`` at ``xmin + hx (c + 1/2)`` with ``hx = (xmax - xmin) / nx``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray

from terracover.errors import ArgumentError

__all__ = [
    "DEFAULT_RASTER_CELLS",
    "Extent",
    "OwnerRaster",
    "check_shape",
    "default_shape",
    "pixel_boxes",
    "pixel_centres",
    "pixel_of",
]

#: ``(xmin, xmax, ymin, ymax)``, the order of matplotlib's ``imshow(extent=...)``.
Extent = tuple[float, float, float, float]

#: Raster cells along the longer side of the extent when no raster shape is asked for.
DEFAULT_RASTER_CELLS = 400


def check_shape(shape: object) -> tuple[int, int]:
    """``shape`` as ``(nx, ny)``, two positive integers, else an :class:`ArgumentError`.

    Examples
    --------
    >>> check_shape((4, 2))
    (4, 2)
    """
    values = tuple(shape) if isinstance(shape, tuple | list) else ()
    ok = len(values) == 2 and all(
        isinstance(v, int | np.integer) and not isinstance(v, bool) and v >= 1 for v in values
    )
    if not ok:
        raise ArgumentError(f"a raster shape is two positive integers (nx, ny), got {shape!r}")
    return int(values[0]), int(values[1])


def default_shape(extent: Extent, cells: int = DEFAULT_RASTER_CELLS) -> tuple[int, int]:
    """``(nx, ny)`` of about square raster cells, ``cells`` of them along the longer side.

    Examples
    --------
    >>> default_shape((-1.6, 1.6, -1.0, 1.0))
    (400, 250)
    """
    width, height = extent[1] - extent[0], extent[3] - extent[2]
    scale = cells / max(width, height)
    return max(1, round(width * scale)), max(1, round(height * scale))


def pixel_centres(extent: Extent, shape: tuple[int, int]) -> NDArray[np.float64]:
    """Centres of the raster cells, ``(ny * nx, 2)``, row by row from ``ymin`` (row-major).

    Examples
    --------
    >>> pixel_centres((0.0, 2.0, 0.0, 1.0), (2, 1)).tolist()
    [[0.5, 0.5], [1.5, 0.5]]
    """
    xmin, xmax, ymin, ymax = extent
    nx, ny = shape
    xs = xmin + (xmax - xmin) / nx * (np.arange(nx) + 0.5)
    ys = ymin + (ymax - ymin) / ny * (np.arange(ny) + 0.5)
    X, Y = np.meshgrid(xs, ys)
    return np.column_stack([X.ravel(), Y.ravel()])


def pixel_of(
    points: NDArray[np.float64], extent: Extent, shape: tuple[int, int]
) -> NDArray[np.intp]:
    """Row-major index of the raster cell under each point, ``-1`` outside the extent.

    A point on the edge between two raster cells is in the one above / to the right (the last
    row and column also hold the extent's top and right edges).

    Examples
    --------
    >>> pixel_of(np.array([[0.2, 0.2], [1.0, 0.9], [2.0, 1.0], [2.1, 0.5]]),
    ...          (0.0, 2.0, 0.0, 1.0), (2, 1)).tolist()
    [0, 1, 1, -1]
    """
    xmin, xmax, ymin, ymax = extent
    nx, ny = shape
    x, y = points[:, 0], points[:, 1]
    inside = (x >= xmin) & (x <= xmax) & (y >= ymin) & (y <= ymax)
    col = np.clip(np.floor((x - xmin) / ((xmax - xmin) / nx)), 0, nx - 1)
    row = np.clip(np.floor((y - ymin) / ((ymax - ymin) / ny)), 0, ny - 1)
    out = (row * nx + col).astype(np.intp)
    out[~inside] = -1
    return out


def pixel_boxes(
    image: NDArray[np.intp], extent: Extent
) -> tuple[NDArray[np.object_], NDArray[np.intp]]:
    """Boxes of the runs of equal values along the rows of ``image``, and the value of each.

    Runs of negative values are left out. The boxes of one value tile exactly the raster cells
    that hold it (neighbours share their corners bit for bit), so their union is pixel-exact.

    Examples
    --------
    >>> boxes, value = pixel_boxes(np.array([[0, 0, 1], [-1, 1, 1]]), (0.0, 3.0, 0.0, 2.0))
    >>> value.tolist(), shapely.area(boxes).tolist()
    ([0, 1, 1], [2.0, 1.0, 2.0])
    """
    ny, nx = image.shape
    xmin, xmax, ymin, ymax = extent
    hx, hy = (xmax - xmin) / nx, (ymax - ymin) / ny
    start = np.ones((ny, nx), dtype=bool)
    start[:, 1:] = image[:, 1:] != image[:, :-1]
    flat = np.flatnonzero(start)  # every row starts a run, so a run ends where the next starts
    row, lo = np.divmod(flat, nx)
    hi = np.append(flat[1:], ny * nx) - row * nx
    value = image.ravel()[flat]
    keep = value >= 0
    row, lo, hi, value = row[keep], lo[keep], hi[keep], value[keep]
    # Corner coordinates from the column and row numbers alone, as for the raster's centres.
    boxes = shapely.box(xmin + hx * lo, ymin + hy * row, xmin + hx * hi, ymin + hy * (row + 1))
    return np.asarray(boxes, dtype=object), value.astype(np.intp)


@dataclass(frozen=True, eq=False)
class OwnerRaster:
    """Which robot owns each raster cell of an extent: a partition ready for ``imshow``.

    Attributes
    ----------
    owner : (ny, nx) int array
        Robot index per raster cell, ``-1`` for nobody's; row 0 at ``ymin``.
    extent : (xmin, xmax, ymin, ymax)
        What the raster covers, in matplotlib's ``imshow(extent=...)`` order.

    Examples
    --------
    >>> r = OwnerRaster(np.array([[0, 1], [-1, 1]]), (0.0, 2.0, 0.0, 1.0))
    >>> r.shape, r.pixel_size, r.x.tolist(), r.y.tolist()
    ((2, 2), (1.0, 0.5), [0.5, 1.5], [0.25, 0.75])
    """

    owner: NDArray[np.intp]
    extent: Extent

    @property
    def shape(self) -> tuple[int, int]:
        """``(nx, ny)``: raster cells along x and along y (the array is ``(ny, nx)``)."""
        ny, nx = self.owner.shape
        return nx, ny

    @property
    def pixel_size(self) -> tuple[float, float]:
        """``(hx, hy)``, the sides of a raster cell."""
        nx, ny = self.shape
        xmin, xmax, ymin, ymax = self.extent
        return (xmax - xmin) / nx, (ymax - ymin) / ny

    @property
    def pixel_area(self) -> float:
        hx, hy = self.pixel_size
        return hx * hy

    @property
    def x(self) -> NDArray[np.float64]:
        """The columns' centres, ``(nx,)``."""
        nx = self.shape[0]
        return self.extent[0] + self.pixel_size[0] * (np.arange(nx, dtype=np.float64) + 0.5)

    @property
    def y(self) -> NDArray[np.float64]:
        """The rows' centres, ``(ny,)``."""
        ny = self.shape[1]
        return self.extent[2] + self.pixel_size[1] * (np.arange(ny, dtype=np.float64) + 0.5)

    def centres(self) -> NDArray[np.float64]:
        """Centres of all raster cells, ``(ny * nx, 2)``, in the order of ``owner.ravel()``."""
        return pixel_centres(self.extent, self.shape)
