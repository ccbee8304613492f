"""A C2 field stored in tiles: a uniform bicubic B-spline whose far tiles are constants.

A synthesised barrier (:mod:`terracover.control.barriers.distance`) is a smoothed signed
distance clamped to ``[-band, band]``: away from the domain's boundary it is the constant
``+band`` or ``-band``. This module holds such a field on a grid of nodes ``x0 + i s`` in
square tiles of :data:`TILE` cells; only the tiles near the boundary store their coefficients,
the others share one constant slot each. The field is

``f(x, y) = sum_ij c_ij B((x - x_i) / s) B((y - y_j) / s)``

with ``B`` the cubic B-spline, so each point depends on the 4 x 4 coefficients around it only:
the field is the same C2 function whichever tile a point is looked up in, with no seam. From
node values ``v`` the coefficients are the local quasi-interpolant ``c = v - (1/6) D2 v``
(per axis), which reproduces cubic polynomials exactly (error ``O(s^4)``), unlike the plain
``c = v`` (error ``O(s^2)``).

Examples
--------
>>> import numpy as np
>>> nodes = np.add.outer(np.arange(-2.0, TILE + 3), np.arange(-2.0, TILE + 3))  # v = x + y
>>> field = TiledField(0.0, 0.0, 1.0, np.zeros((1, 1), np.int32), coefficients(nodes)[None])
>>> float(field.ev(np.array([3.25]), np.array([7.5]))[0])
10.75
>>> round(float(field.ev(np.array([3.25]), np.array([7.5]), dx=1)[0]), 12)
1.0
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["TILE", "TiledField", "coefficients"]

#: Cells along a tile's side.
TILE = 128
#: Points evaluated at once by :meth:`TiledField.ev` (about 20 MB of work arrays).
CHUNK = 1 << 16


def coefficients(values: NDArray[np.float64]) -> NDArray[np.float64]:
    """B-spline coefficients from node values with one extra node on each side (local).

    ``values`` covers nodes ``-1 .. k+1`` of a block on both axes; the result covers ``0 .. k``.
    """
    v = np.asarray(values, dtype=np.float64)
    c = (8.0 * v[1:-1] - v[:-2] - v[2:]) / 6.0
    return (8.0 * c[:, 1:-1] - c[:, :-2] - c[:, 2:]) / 6.0


def _weights(t: NDArray[np.float64], order: int) -> NDArray[np.float64]:
    """The four cubic B-spline weights (or their ``order``-th derivatives) at ``t`` in [0, 1)."""
    u = 1.0 - t
    if order == 0:
        w = [u**3, 3 * t**3 - 6 * t**2 + 4, -3 * t**3 + 3 * t**2 + 3 * t + 1, t**3]
        return np.stack(w, axis=-1) / 6.0
    if order == 1:
        w = [-(u**2), 3 * t**2 - 4 * t, -3 * t**2 + 2 * t + 1, t**2]
        return np.stack(w, axis=-1) / 2.0
    return np.stack([u, 3 * t - 2, 1 - 3 * t, t], axis=-1)


class TiledField:
    """A bicubic B-spline on nodes ``(x0 + i s, y0 + j s)``, its coefficients in tiles.

    Parameters
    ----------
    x0, y0 : float
        The first node (of tile ``(0, 0)``).
    s : float
        Node spacing.
    slots : (nty, ntx) int array
        Each tile's slot in ``stored``.
    stored : (m, TILE + 3, TILE + 3) array
        Coefficients of nodes ``-1 .. TILE + 1`` of a tile (rows: y), per slot.

    Points outside the tiles are evaluated at the nearest point of the outermost tiles.
    """

    def __init__(
        self,
        x0: float,
        y0: float,
        s: float,
        slots: NDArray[np.int32],
        stored: NDArray[np.float64],
    ) -> None:
        self.x0, self.y0, self.s = float(x0), float(y0), float(s)
        self.slots = slots
        self.stored = stored
        self._last = (np.array(slots.shape, dtype=np.float64) * TILE) - 1e-9

    @property
    def nbytes(self) -> int:
        """Memory held by the coefficients (bytes)."""
        return int(self.stored.nbytes + self.slots.nbytes)

    def ev(
        self, x: NDArray[np.float64], y: NDArray[np.float64], dx: int = 0, dy: int = 0
    ) -> NDArray[np.float64]:
        """The field (or its partial derivative of order ``dx`` in x, ``dy`` in y, each <= 2).

        Evaluated in chunks of :data:`CHUNK` points, so that the memory it takes is bounded.
        """
        x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
        if len(x) <= CHUNK:
            return self._ev(x, y, dx, dy)
        parts = [
            self._ev(x[i : i + CHUNK], y[i : i + CHUNK], dx, dy) for i in range(0, len(x), CHUNK)
        ]
        return np.concatenate(parts)

    def _ev(
        self, x: NDArray[np.float64], y: NDArray[np.float64], dx: int, dy: int
    ) -> NDArray[np.float64]:
        gx = np.clip((x - self.x0) / self.s, 0.0, self._last[1])
        gy = np.clip((y - self.y0) / self.s, 0.0, self._last[0])
        ix, iy = np.floor(gx).astype(np.intp), np.floor(gy).astype(np.intp)
        wx = _weights(gx - ix, dx) / self.s**dx
        wy = _weights(gy - iy, dy) / self.s**dy
        tx, lx = np.divmod(ix, TILE)
        ty, ly = np.divmod(iy, TILE)
        slot = self.slots[ty, tx]
        k = np.arange(4)
        block = self.stored[
            slot[:, None, None], (ly[:, None] + k)[:, :, None], (lx[:, None] + k)[:, None, :]
        ]
        return np.asarray(np.einsum("mj,mjk,mk->m", wy, block, wx))
