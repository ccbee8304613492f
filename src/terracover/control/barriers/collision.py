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

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from terracover.control.alpha import Alpha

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
        self.distance = float(distance)
        self.alpha = alpha
        self.dt = float(dt)
        self.speed_limit = float(speed_limit)
        self.reach = self._reach()

    def _bound(self, r: NDArray[np.float64]) -> NDArray[np.float64]:
        h = r**2 - self.distance**2
        return np.maximum(-self.alpha(h), -h / self.dt)

    def _reach(self) -> float:
        # The smallest r beyond which the row's right side stays below -4 r v (never binds).
        r = np.linspace(self.distance, self.distance + 10.0, 200_001)
        binds = self._bound(r) > -4.0 * r * self.speed_limit
        last = np.flatnonzero(binds)
        return float(r[last[-1] + 1]) if len(last) else self.distance

    def pairs(self, points: NDArray[np.float64]) -> NDArray[np.intp]:
        """Pairs ``(i, j)``, ``i < j``, closer than :attr:`reach`, sorted."""
        if len(points) < 2:
            return np.empty((0, 2), dtype=np.intp)
        pairs = cKDTree(points).query_pairs(self.reach, output_type="ndarray")
        return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))].astype(np.intp)

    def values(self, points: NDArray[np.float64], pairs: NDArray[np.intp]) -> NDArray[np.float64]:
        """``h`` of each pair."""
        d = points[pairs[:, 0]] - points[pairs[:, 1]]
        return np.einsum("ij,ij->i", d, d) - self.distance**2

    def rows(
        self, points: NDArray[np.float64], pairs: NDArray[np.intp]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``(h, g, b)``: the row ``g . u_i - g . u_j >= b`` of each pair, ``g = 2 (p_i - p_j)``."""
        d = points[pairs[:, 0]] - points[pairs[:, 1]]
        h = np.einsum("ij,ij->i", d, d) - self.distance**2
        return h, 2.0 * d, np.maximum(-self.alpha(h), -h / self.dt)

    def per_robot(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Each robot's smallest pair barrier value (``inf`` with no neighbour in reach)."""
        out = np.full(len(points), np.inf)
        pairs = self.pairs(points)
        if len(pairs):
            h = self.values(points, pairs)
            np.minimum.at(out, pairs[:, 0], h)
            np.minimum.at(out, pairs[:, 1], h)
        return out
