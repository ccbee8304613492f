"""Inter-robot collision barriers ``h_ij = |p_i - p_j|^2 - d^2`` (the Robotarium's safety distance).

A pair's row couples two robots: ``2 (p_i - p_j) . (u_i - u_j) >= max(-alpha(h), -h / dt)``. The
discrete-time term needs no curvature correction: ``h(p+) = h + 2 dt D . dU + dt^2 |dU|^2 >=
h + 2 dt D . dU`` since the last term is never negative.

Only pairs that could bind enter the QP. With ``|u_i| <= v`` the left side is at least
``-4 r v`` for robots ``r`` apart, so a pair whose right side is below that can never bind; the
radius beyond which that holds is found once (:meth:`CollisionBarrier.reach`), and pairs are
found with a KD-tree.
"""

from __future__ import annotations

import math
from numbers import Real

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from terracover.control.alpha import Alpha
from terracover.control.barriers.base import points_array, positive_number
from terracover.errors import ArgumentError

__all__ = ["CollisionBarrier"]


class CollisionBarrier:
    """Pairwise barriers between all robots at distance ``distance`` (m).

    Examples
    --------
    >>> from terracover.control.alpha import Cubic
    >>> cb = CollisionBarrier(0.17, Cubic(), dt=0.033, speed_limit=0.2)
    >>> 0.17 < cb.reach < 1.0
    True
    >>> cb.pairs(np.array([[0.0, 0.0], [0.2, 0.0], [3.0, 0.0]])).tolist()
    [[0, 1]]
    """

    def __init__(self, distance: float, alpha: Alpha, dt: float, speed_limit: float) -> None:
        if (
            isinstance(distance, bool)
            or not isinstance(distance, Real)
            or not 0 <= float(distance) < 1e150  # its square must be a float too
        ):
            raise ArgumentError(
                f"distance must be a finite number >= 0 (below 1e150 m), got {distance!r}"
            )
        if not isinstance(alpha, Alpha):
            raise ArgumentError(f"alpha must be an Alpha (Cubic, Linear), got {alpha!r}")
        self.distance: float = float(distance)
        self.alpha: Alpha = alpha
        self.dt: float = positive_number(dt, "dt")
        self.speed_limit: float = positive_number(speed_limit, "speed_limit")
        self.reach: float = self._reach()

    def _bound(self, r: NDArray[np.float64]) -> NDArray[np.float64]:
        h = r**2 - self.distance**2
        return np.maximum(-self.alpha(h), -h / self.dt)

    def _reach(self) -> float:
        # The smallest r beyond which the row's right side stays below -4 r v (never binds).
        r = np.linspace(self.distance, self.distance + 10.0, 200_001)
        binds = self._bound(r) > -4.0 * r * self.speed_limit
        last = np.flatnonzero(binds)
        if len(last) and last[-1] + 1 == len(r):
            return math.inf  # so fast that pairs 10 m apart can bind: keep every pair
        return float(r[last[-1] + 1]) if len(last) else self.distance

    def pairs(self, points: NDArray[np.float64]) -> NDArray[np.intp]:
        """Pairs ``(i, j)``, ``i < j``, closer than :attr:`reach`, sorted."""
        points = points_array(points)
        if not np.isfinite(points).all():
            bad = int(np.flatnonzero(~np.isfinite(points).all(axis=1))[0])
            raise ArgumentError(f"points[{bad}] is not finite: {points[bad].tolist()}")
        if len(points) < 2:
            return np.empty((0, 2), dtype=np.intp)
        try:
            pairs = cKDTree(points).query_pairs(self.reach, output_type="ndarray")
        except ValueError as exc:  # coordinates whose distances overflow
            raise ArgumentError(f"points cannot be paired: {exc}") from None
        return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))].astype(np.intp)

    def values(self, points: NDArray[np.float64], pairs: NDArray[np.intp]) -> NDArray[np.float64]:
        """``h`` of each pair."""
        points, pairs = self._checked(points, pairs)
        d = points[pairs[:, 0]] - points[pairs[:, 1]]
        return np.einsum("ij,ij->i", d, d) - self.distance**2

    def rows(
        self, points: NDArray[np.float64], pairs: NDArray[np.intp]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``(h, g, b)``: the row ``g . u_i - g . u_j >= b`` of each pair, ``g = 2 (p_i - p_j)``."""
        points, pairs = self._checked(points, pairs)
        d = points[pairs[:, 0]] - points[pairs[:, 1]]
        h = np.einsum("ij,ij->i", d, d) - self.distance**2
        return h, 2.0 * d, np.maximum(-self.alpha(h), -h / self.dt)

    @staticmethod
    def _checked(
        points: NDArray[np.float64], pairs: NDArray[np.intp]
    ) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
        p = points_array(points)
        try:
            k = np.asarray(pairs)
        except (TypeError, ValueError):
            raise ArgumentError(
                f"pairs must be a (k, 2) array of robot indices, got {pairs!r}"
            ) from None
        if (
            k.ndim != 2
            or k.shape[1] != 2
            or not (k.size == 0 or np.issubdtype(k.dtype, np.integer))
        ):
            raise ArgumentError(f"pairs must be a (k, 2) array of robot indices, got {pairs!r}")
        if k.size and (k.min() < 0 or k.max() >= len(p)):
            raise ArgumentError(f"pairs name robots outside 0..{len(p) - 1}")
        return p, k.astype(np.intp, copy=False)

    def per_robot(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Each robot's smallest pair barrier value (``inf`` with no neighbour in reach)."""
        out = np.full(len(points), np.inf)
        pairs = self.pairs(points)
        if len(pairs):
            h = self.values(points, pairs)
            np.minimum.at(out, pairs[:, 0], h)
            np.minimum.at(out, pairs[:, 1], h)
        return out
