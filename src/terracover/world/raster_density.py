"""A density given as a raster of pixel values, integrated exactly over polygons.

A :class:`RasterDensity` is piecewise constant: every pixel is a rectangle of the arena on
which ``phi`` is the pixel's value, and ``phi = 0`` outside the raster's extent. That is the
exact meaning of "a pixel" (no interpolation), and it makes the mass, first and second moments
over any polygon closed-form: sums over the pixels of the value times the moments of
``polygon ∩ pixel``. They are computed without cutting the polygon into pixels, on its boundary
(:meth:`RasterDensity.edge_integrals`, used by :mod:`terracover.partition.quadrature`).

The proof, for ``w`` one of ``[1, x, y, x x, x y, y y]``. Take the x-primitive
``F(x, y) = ∫_{-inf}^x w(s, y) phi(s, y) ds``. In row ``j`` (``y`` in ``[y_j, y_{j+1})``) and
column ``c`` (``x`` in ``[x_c, x_{c+1})``) of pixel value ``v``, with ``w = x^m y^p``::

    F(x, y) = y^p (P_m[j, c] + v (x^{m+1} - x_c^{m+1}) / (m + 1)),

where ``P_m[j, c] = sum_{c' < c} v[j, c'] (x_{c'+1}^{m+1} - x_{c'}^{m+1}) / (m + 1)`` is a
prefix sum along the row. ``F`` is continuous and piecewise polynomial in ``x`` for each
``y`` (it jumps across the horizontal pixel lines, which does not matter below). For a region
``V`` with counter-clockwise boundary, slice it at height ``y``: the boundary crosses the line
at ``x_1 < x_2 < ... < x_{2r}`` with ``dy`` alternately negative and positive, so
``∮ F dy = ∫ dy sum_i (F(x_{2i}, y) - F(x_{2i-1}, y)) = ∫ dy ∫_{V_y} w phi dx = ∫_V w phi dA``
by the fundamental theorem of calculus in ``x`` (``F(., y)`` is absolutely continuous) and
Fubini; no continuity in ``y`` is needed. Splitting every boundary edge at the pixel lines it
crosses leaves sub-edges inside one closed pixel, on which ``x`` and ``y`` are linear in the
edge parameter ``t``; ``F`` is then a polynomial of degree at most 3 in ``t`` (``x^3``,
``y x^2``, ``y^2 x``), so the 2-point Gauss-Legendre rule integrates ``F dy`` exactly. The only
error is rounding.

Subtracting ``y^p P_m[j, c_a]`` for the column ``c_a`` of a point ``a`` of the curve (a function
of ``y`` alone, which integrates to zero around a closed curve) keeps ``F`` of the size of the
cell's own row segment, not of the whole row left of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from terracover.errors import ArgumentError
from terracover.world.arena import Arena
from terracover.world.density import Anchor, Density, _as_points, _broadcast, _readonly

__all__ = ["RasterDensity"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: 2-point Gauss-Legendre on [0, 1]: exact for the cubics of a sub-edge.
_GL_NODES = np.array([0.5 - 0.5 / math.sqrt(3.0), 0.5 + 0.5 / math.sqrt(3.0)])
_GL_WEIGHTS = np.array([0.5, 0.5])


def _pixel_values(values: Any) -> FloatArray:
    """``values`` as a new finite, non-negative ``(ny, nx)`` float array with mass, or an error."""
    try:
        arr = np.array(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ArgumentError(f"raster density values must be an array of numbers: {exc}") from None
    if arr.ndim != 2 or arr.size == 0:
        raise ArgumentError(
            f"raster density values must be a non-empty 2-D array (rows, columns), got shape "
            f"{arr.shape}"
        )
    bad = ~np.isfinite(arr)
    if bad.any():
        row, col = (int(v) for v in np.argwhere(bad)[0])
        raise ArgumentError(
            f"raster density values must be finite, found {float(arr[row, col])!r} at row {row}, "
            f"column {col}"
        )
    if (arr < 0.0).any():
        row, col = (int(v) for v in np.argwhere(arr < 0.0)[0])
        raise ArgumentError(
            f"raster density values must be >= 0, found {float(arr[row, col])!r} at row {row}, "
            f"column {col}"
        )
    if not (arr > 0.0).any():
        raise ArgumentError("raster density values are all zero: the density has no mass")
    return arr


@dataclass(frozen=True, init=False, eq=False)
class RasterDensity(Density):
    """A piecewise-constant density: one value per pixel of an image placed on ``extent``.

    Parameters
    ----------
    values
        ``(ny, nx)`` finite values ``>= 0``, not all zero; row 0 is the top of the image
        (largest ``y``), as for terrain rasters (:func:`terracover.io.maps.load_label_image`).
    extent
        The rectangle the image covers; pixels are ``extent.width / nx`` by
        ``extent.height / ny``. Outside it ``phi = 0``.
    crs
        Optional name of the coordinate reference system ``extent`` is given in (for
        geographic maps); recorded, never used to transform.

    Raises
    ------
    ArgumentError
        If ``values`` is not a non-empty 2-D array of finite numbers ``>= 0`` with one positive,
        ``extent`` is not an :class:`~terracover.world.arena.Arena`, or ``crs`` is not a string.

    Examples
    --------
    >>> from terracover.world.arena import Arena
    >>> d = RasterDensity([[1.0, 2.0], [3.0, 4.0]], Arena(0.0, 2.0, 0.0, 2.0))
    >>> d([[0.5, 1.5], [1.5, 0.5], [5.0, 5.0]]).tolist()  # top-left, bottom-right, outside
    [1.0, 4.0, 0.0]
    >>> import shapely
    >>> from terracover.partition.quadrature import polygon_moments
    >>> m = polygon_moments([shapely.box(0.5, 0.0, 2.0, 1.0)], d)  # half of 3, all of 4
    >>> round(float(m.mass[0]), 12), np.round(m.first[0], 12).tolist()
    (5.5, [7.125, 2.75])
    """

    values: FloatArray
    extent: Arena
    crs: str | None = None
    # Derived at construction: pixel edges (x up, y up), the values with rows from ymin and a
    # zero border, and the row prefix sums P_m of the module docstring, with the same border.
    _xe: FloatArray = field(init=False, repr=False, compare=False)
    _ye: FloatArray = field(init=False, repr=False, compare=False)
    _pad: FloatArray = field(init=False, repr=False, compare=False)
    _left: FloatArray = field(init=False, repr=False, compare=False)
    _prefix: FloatArray = field(init=False, repr=False, compare=False)
    _table: FloatArray = field(init=False, repr=False, compare=False)

    def __init__(self, values: ArrayLike, extent: Arena, crs: str | None = None) -> None:
        arr = _pixel_values(values)
        if not isinstance(extent, Arena):
            raise ArgumentError(f"raster density extent must be an Arena, got {extent!r}")
        if crs is not None and not isinstance(crs, str):
            raise ArgumentError(f"raster density crs must be a string or None, got {crs!r}")
        ny, nx = arr.shape
        object.__setattr__(self, "values", _readonly(arr))
        object.__setattr__(self, "extent", extent)
        object.__setattr__(self, "crs", crs)
        xe = np.linspace(extent.xmin, extent.xmax, nx + 1)
        ye = np.linspace(extent.ymin, extent.ymax, ny + 1)
        # Padded cell (j, c): row j - 1 and column c - 1 of the image flipped to y up; the
        # border (rows 0 and ny + 1, columns 0 and nx + 1) is outside the extent, value 0.
        pad = np.zeros((ny + 2, nx + 2))
        pad[1:-1, 1:-1] = arr[::-1]
        left = np.concatenate([[extent.xmin], xe])  # left edge of each padded column
        # P_m of every padded column: row sums of the whole columns left of it.
        width = [(xe[1:] - xe[:-1]) * s for s in _power_sums(xe)]
        prefix = np.zeros((3, ny + 2, nx + 2))
        np.cumsum(
            pad[None, 1:-1, 1:-1] * np.stack(width)[:, None, :], axis=2, out=prefix[:, 1:-1, 2:]
        )
        # Summed-area table at the pixel corners (rows from ymin): mass left of and below.
        table = np.zeros((ny + 1, nx + 1))
        pixel = (extent.width / nx) * (extent.height / ny)
        table[1:, 1:] = np.cumsum(np.cumsum(pad[1:-1, 1:-1], axis=0), axis=1) * pixel
        object.__setattr__(self, "_table", _readonly(table))
        for name, a in (
            ("_xe", xe),
            ("_ye", ye),
            ("_pad", pad),
            ("_left", left),
            ("_prefix", prefix),
        ):
            object.__setattr__(self, name, _readonly(a))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, RasterDensity):
            return NotImplemented
        return bool(
            np.array_equal(self.values, other.values)
            and self.extent == other.extent
            and self.crs == other.crs
        )

    def __hash__(self) -> int:
        return hash(
            (RasterDensity, self.values.shape, self.values.tobytes(), self.extent, self.crs)
        )

    def __reduce__(self) -> tuple[type[RasterDensity], tuple[FloatArray, Arena, str | None]]:
        # Rebuild through __init__ so that a pickled copy is validated and read-only again.
        return (RasterDensity, (self.values, self.extent, self.crs))

    def __repr__(self) -> str:
        ny, nx = self.values.shape
        return f"RasterDensity(<{ny} x {nx} pixels>, extent={self.extent!r}, crs={self.crs!r})"

    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)``: rows and columns of pixels."""
        ny, nx = self.values.shape
        return (ny, nx)

    @property
    def total_mass(self) -> float:
        """``∫ phi`` over the plane: the values' sum times a pixel's area."""
        ny, nx = self.values.shape
        return float(self.values.sum()) * (self.extent.width / nx) * (self.extent.height / ny)

    @property
    def length_scale(self) -> float:
        """The shorter side of a pixel: ``phi`` is constant on nothing larger."""
        ny, nx = self.values.shape
        return min(self.extent.width / nx, self.extent.height / ny)

    def box_masses(self, centres: ArrayLike, hx: float, hy: float) -> FloatArray:
        """Exact ``∫ phi`` over each ``hx`` by ``hy`` box centred at a row of ``centres``.

        ``G(x, y) = ∫∫_{s <= x, t <= y} phi`` is bilinear inside every pixel (``phi`` is
        constant there), so it is the bilinear interpolation of the pixels' summed-area table
        at their corners, and a box's mass is ``G`` at its four corners with signs ``+ - - +``.
        Outside the extent ``phi = 0``: the corners are clamped to it.

        Examples
        --------
        >>> from terracover.world.arena import Arena
        >>> d = RasterDensity([[1.0, 2.0]], Arena(0.0, 2.0, 0.0, 1.0))
        >>> d.box_masses([[1.0, 0.5], [0.25, 0.5]], 1.0, 1.0).tolist()  # half of each; 3/4 of 1
        [1.5, 0.75]
        """
        c = _as_points(centres)
        half = np.array([0.5 * float(hx), 0.5 * float(hy)])
        lo, hi = c - half, c + half
        return np.asarray(
            self._cumulative(hi[:, 0], hi[:, 1])
            - self._cumulative(lo[:, 0], hi[:, 1])
            - self._cumulative(hi[:, 0], lo[:, 1])
            + self._cumulative(lo[:, 0], lo[:, 1])
        )

    def _cumulative(self, x: FloatArray, y: FloatArray) -> FloatArray:
        """``G(x, y)`` of :meth:`box_masses`."""
        ny, nx = self.values.shape
        e = self.extent
        table = self._table
        fx = (np.clip(x, e.xmin, e.xmax) - e.xmin) / e.width * nx
        fy = (np.clip(y, e.ymin, e.ymax) - e.ymin) / e.height * ny
        i = np.minimum(fx.astype(np.intp), nx - 1)
        j = np.minimum(fy.astype(np.intp), ny - 1)
        u, v = fx - i, fy - j
        g00, g10 = table[j, i], table[j, i + 1]
        g01, g11 = table[j + 1, i], table[j + 1, i + 1]
        return np.asarray(g00 + u * (g10 - g00) + v * (g01 - g00) + u * v * (g11 - g10 - g01 + g00))

    def _cells(self, x: FloatArray, y: FloatArray) -> tuple[IntArray, IntArray]:
        """Padded column and row of each point (0 and ``n + 1``: outside the extent)."""
        return np.searchsorted(self._xe, x, side="right"), np.searchsorted(
            self._ye, y, side="right"
        )

    def _evaluate(self, points: FloatArray) -> FloatArray:
        c, j = self._cells(points[:, 0], points[:, 1])
        return np.asarray(self._pad[j, c])

    def _primitives(
        self, x: FloatArray, y: FloatArray, c: IntArray, j: IntArray, ca: IntArray | int
    ) -> FloatArray:
        """``F`` of the module docstring at ``(x, y)`` in padded cell ``(j, c)``, from column
        ``ca``: shape ``(6, *x.shape)``."""
        v = self._pad[j, c]
        x0 = self._left[c]
        d = x - x0
        p = self._prefix[:, j, c] - self._prefix[:, j, ca]
        g = [p[m] + v * d * s for m, s in enumerate(_power_sums_pair(x, x0))]
        return np.stack([g[0], g[1], y * g[0], g[2], y * g[1], y * y * g[0]])

    def x_primitives(
        self, x: ArrayLike, y: ArrayLike, *, anchor: Anchor | None = None
    ) -> FloatArray:
        """Closed-form x-primitives (see :meth:`Density.x_primitives` and the module docstring).

        Without an anchor ``F`` vanishes left of the extent; with one, it vanishes at the left
        edge of the anchor's pixel column.

        Examples
        --------
        >>> from terracover.world.arena import Arena
        >>> d = RasterDensity([[1.0, 2.0]], Arena(0.0, 2.0, 0.0, 1.0))
        >>> d.x_primitives([0.5, 1.5, 9.0], [0.5, 0.5, 0.5])[0].tolist()  # ∫ phi dx so far
        [0.5, 2.0, 3.0]
        """
        xb, yb, axb, _ = _broadcast(x, y, anchor)
        c, j = self._cells(xb, yb)
        ca: IntArray | int = 0
        if anchor is not None:
            ca = np.broadcast_to(np.searchsorted(self._xe, axb, side="right"), xb.shape)
        return self._primitives(xb, yb, c, j, ca)

    def edge_integrals(self, start: FloatArray, step: FloatArray, anchor: FloatArray) -> FloatArray:
        """Exact ``∫ F_k dy`` along each edge ``start -> start + step`` (``(6, m)``).

        Each edge is split where it crosses a pixel line, and each piece integrated with the
        2-point Gauss rule, which is exact there (see the module docstring). ``anchor`` is one
        point per edge, the same for all edges of one closed curve.

        Examples
        --------
        >>> from terracover.world.arena import Arena
        >>> d = RasterDensity([[1.0, 2.0]], Arena(0.0, 2.0, 0.0, 1.0))
        >>> ring = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
        >>> steps = np.roll(ring, -1, axis=0) - ring
        >>> float(d.edge_integrals(ring, steps, np.zeros((4, 2)))[0].sum())  # the mass
        3.0
        """
        start = _as_points(start)
        step = _as_points(step)
        anchor = _as_points(anchor)
        m = len(start)
        if not (len(step) == m and len(anchor) == m):
            raise ArgumentError(
                f"start, step and anchor must have one row per edge, got {m}, {len(step)} and "
                f"{len(anchor)}"
            )
        out = np.zeros((6, m))
        live = np.flatnonzero(step[:, 1] != 0.0)  # horizontal edges add nothing
        if len(live) == 0:
            return out
        x0, y0 = start[live, 0], start[live, 1]
        dx, dy = step[live, 0], step[live, 1]
        t, edge = _split(x0, dx, self._xe, y0, dy, self._ye)
        # Consecutive parameters of one edge bound a sub-edge inside one closed pixel.
        same = edge[1:] == edge[:-1]
        ta, tb, e = t[:-1][same], t[1:][same], edge[:-1][same]
        length = tb - ta
        mid = 0.5 * (ta + tb)
        c, j = self._cells(x0[e] + mid * dx[e], y0[e] + mid * dy[e])
        ca = np.searchsorted(self._xe, anchor[live[e], 0], side="right")
        u = ta[:, None] + length[:, None] * _GL_NODES[None, :]
        xs = x0[e, None] + u * dx[e, None]
        ys = y0[e, None] + u * dy[e, None]
        f = self._primitives(xs, ys, c[:, None], j[:, None], ca[:, None])
        sub = (f @ _GL_WEIGHTS) * (length * dy[e])
        for k in range(6):
            out[k, live] = np.bincount(e, sub[k], minlength=len(live))
        return out


def _power_sums(xe: FloatArray) -> list[FloatArray]:
    """``(b^{m+1} - a^{m+1}) / ((m + 1) (b - a))`` for consecutive edges ``a, b``, ``m = 0..2``."""
    return _power_sums_pair(xe[1:], xe[:-1])


def _power_sums_pair(b: FloatArray, a: FloatArray) -> list[FloatArray]:
    """``(b^{m+1} - a^{m+1}) / ((m + 1) (b - a))`` for ``m = 0, 1, 2``, without the division
    (so without cancellation): ``1``, ``(a + b) / 2``, ``(a a + a b + b b) / 3``."""
    return [np.ones_like(b * a), 0.5 * (a + b), (a * a + a * b + b * b) * (1.0 / 3.0)]


def _split(
    x0: FloatArray, dx: FloatArray, xe: FloatArray, y0: FloatArray, dy: FloatArray, ye: FloatArray
) -> tuple[FloatArray, IntArray]:
    """Parameters ``t`` in ``[0, 1]`` where each edge starts, crosses a pixel line and ends.

    Returns ``(t, edge)`` sorted by edge, then ``t``; each edge has its ``0`` and ``1``.
    """
    n = len(x0)
    ts = [np.zeros(n), np.ones(n)]
    ids = [np.arange(n), np.arange(n)]
    for p0, dp, lines in ((x0, dx, xe), (y0, dy, ye)):
        lo, hi = np.minimum(p0, p0 + dp), np.maximum(p0, p0 + dp)
        first = np.searchsorted(lines, lo, side="right")
        count = np.searchsorted(lines, hi, side="left") - first
        count[dp == 0.0] = 0
        total = int(count.sum())
        if total == 0:
            continue
        who = np.repeat(np.arange(n), count)
        k = np.arange(total) - np.repeat(np.cumsum(count) - count, count)
        line = lines[first[who] + k]
        ts.append(np.clip((line - p0[who]) / dp[who], 0.0, 1.0))
        ids.append(who)
    t = np.concatenate(ts)
    edge = np.concatenate(ids)
    order = np.lexsort((t, edge))
    return t[order], edge[order]
