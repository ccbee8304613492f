"""The pieces' boundary edges, numbered once, with their quadrature sums kept across steps.

A clipped cell's boundary (:func:`terracover.partition.clip.clip_rings`) is part Voronoi
edges, which move with the robots, and part the piece's own boundary, which does not. Where a
cell holds a whole edge of a piece's ring, that edge's ``∮ F_j dy`` is the same number at every
step, as long as the density, the sub-edge length and the Gauss-Legendre order stay the same
(:func:`terracover.partition.quadrature.oriented_ring_moments`). The terrains' curves are fine
polylines (to the geometry's 1 mm tolerance), so at a hundred robots many of the edges a step
integrates are such whole edges, each worth summing once.
``python -m benchmarks.static_edges`` times the step with and without it and counts the sums
kept (2,563 on paper-exp2 at 100 robots).

:class:`StaticEdges` numbers the vertices of every registered ring set (one per piece) in one
range, so that one table serves a batch of pieces; each vertex's successor on its ring says which
edges are whole. The table has a column per edge, density component and branch of the
x-primitive (a ring's anchor picks the branch; the two differ by a function of ``y`` alone, which
integrates to zero around a closed ring but not along one edge, so the two are kept apart). Its
columns start as NaN and are filled by the compiled kernel the first time they are needed; a new
density (or sub-edge length, or order) starts a new table, so a density that moves pays nothing
more than the sums it would have computed anyway.

Examples
--------
>>> edges = StaticEdges()
>>> edges.add(np.array([1, 2, 0])), edges.add(np.array([1, 0]))  # a triangle, then a 2-gon
(0, 3)
>>> edges.successor.tolist()
[1, 2, 0, 4, 3]
>>> terms = np.array([[1.0, 0.0, 0.0, 1.0, 0.0, 1.0]])
>>> edges.table(terms, 0.1, 4).shape  # 6 sums x (5 edges x 1 component x 2 branches)
(6, 10)
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["StaticEdges"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


class StaticEdges:
    """Vertices of rings that do not move, numbered in one range, and their edges' sums."""

    def __init__(self) -> None:
        self._parts: list[IntArray] = []
        self.successor: IntArray = np.empty(0, dtype=np.intp)
        self._table: FloatArray = np.empty((6, 0))
        self._key: tuple[bytes, float, int] | None = None

    @property
    def n(self) -> int:
        """Number of vertices (and whole edges) registered."""
        return len(self.successor)

    def add(self, successor: IntArray) -> int:
        """Register rings by each vertex's successor (``0 ..``); returns their first number."""
        offset = self.n
        self._parts.append(np.asarray(successor, dtype=np.intp) + offset)
        self.successor = np.concatenate(self._parts)
        return offset

    def table(self, terms: FloatArray, max_edge: float, order: int) -> FloatArray:
        """The ``(6, n * C * 2)`` sums of the density ``terms`` (``(C, 6)``, see
        ``Density.kernel_terms``) for sub-edges of at most ``max_edge`` and ``order`` nodes:
        the same array while these stay the same (NaN where not yet computed)."""
        key = (np.ascontiguousarray(terms).tobytes(), float(max_edge), int(order))
        width = self.n * len(terms) * 2
        if key != self._key:
            self._key = key
            self._table = np.full((6, width), np.nan)
        elif self._table.shape[1] < width:
            grown = np.full((6, width), np.nan)
            grown[:, : self._table.shape[1]] = self._table
            self._table = grown
        return self._table
