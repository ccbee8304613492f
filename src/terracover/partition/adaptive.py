"""Adaptive triangle quadrature for densities without closed-form x-primitives.

A density that is only a function of points (:class:`~terracover.world.density.CallableDensity`)
is integrated on triangles. Rather than a fixed subdivision fine enough everywhere, each
triangle is refined only where its integral is not yet known to the asked relative accuracy
``rtol``:

1. Every triangle ``T`` is integrated (its six moments ``∫_T w_k phi``, ``w = [1, x, y, x x,
   x y, y y]``) by two collapsed (Duffy) Gauss rules, ``Q_lo`` of ``order - 2`` and ``Q_hi`` of
   ``order`` points per direction (exact for polynomials of degree ``2 order - 6`` and
   ``2 order - 2``).
2. ``|Q_hi(T) - Q_lo(T)|`` estimates the error of ``Q_lo``, and so bounds that of ``Q_hi`` with
   room to spare for smooth ``phi``. ``T`` is accepted, with ``Q_hi(T)``, when for every moment
   ``k`` ``|Q_hi,k(T) - Q_lo,k(T)| <= rtol * area(T) / area(P) * M(P) * r(P)^deg(k)``, where
   ``P`` is ``T``'s polygon, ``M(P)`` its current mass estimate and ``r(P)`` its largest
   coordinate (so the first and second moments are held to ``rtol`` relative to ``M r`` and
   ``M r^2``, their natural size).
3. Otherwise ``T`` is cut at its edge midpoints into four similar children, the next round's
   triangles.

The accepted error estimates of a polygon add up to at most ``rtol`` times its mass (times
``r^deg``). Like every adaptive rule this is an estimate, not a bound: a feature that both rules
on a triangle miss (smaller than the triangle, between its nodes) is not seen; the caller's
guard is to start from small enough triangles
(:func:`~terracover.partition.quadrature.polygon_moments` first cuts them to a density's finite
``length_scale``). After ``MAX_ROUNDS`` rounds, or when a round would take the evaluations past
``MAX_POINTS``, the triangles left keep their ``Q_hi``: a
density with kinks or jumps (a bilinear or nearest-pixel raster wrapped in a callable) cannot
meet a small ``rtol`` along them and runs into that cap; give rasters as
:class:`~terracover.world.raster_density.RasterDensity`, integrated exactly.

Measured (``order`` 8, ten Voronoi cells of the Robotarium arena, a three-Gaussian mixture
wrapped in a callable, against the mixture's closed form): ``rtol = 1e-6`` took 6,200
evaluations, worst mass error 2e-9 relative, centroids 1.2e-9 m; ``rtol = 1e-9`` took 28,600,
errors 1.2e-13 and 2.9e-14 m. One ``exact`` partition of ``paper-exp2``'s team (the same
mixture; cells cut along the terrain polylines, so thousands of thin triangles): the fixed rule
(``tolerance = 0``: 0.1 m pieces, 64 points each) took 10.8 million evaluations,
``rtol = 1e-9`` 0.91 million (worst mass error 3.5e-11 relative, centroids 2.7e-11 m) and
``rtol = 1e-6`` 0.46 million (8.7e-10, 6.8e-10 m), most of them the first round's.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

__all__ = ["MAX_POINTS", "MAX_ROUNDS", "adaptive_triangle_sums"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Most rounds of refinement (a triangle is at most cut into ``4^MAX_ROUNDS`` pieces).
MAX_ROUNDS = 12
#: Most density evaluations in one call after the first round; a round that would pass it is
#: not run, and the triangles it would refine keep their values as they are.
MAX_POINTS = 1 << 20

#: Degree in (x, y) of each of the six weights.
_DEGREE = np.array([0, 1, 1, 2, 2, 2])


def adaptive_triangle_sums(
    a: FloatArray,
    e1: FloatArray,
    e2: FloatArray,
    owner: IntArray,
    k: int,
    low: Callable[[FloatArray, FloatArray, FloatArray], FloatArray],
    high: Callable[[FloatArray, FloatArray, FloatArray], FloatArray],
    points_per_triangle: int,
    rtol: float,
) -> FloatArray:
    """``(6, k)`` moments over the triangles ``a, a + e1, a + e2`` summed into ``owner`` rows.

    ``low(a, e1, e2)`` and ``high(a, e1, e2)`` give the ``(6, m)`` moments of ``m`` triangles
    by a rule and a more accurate one, ``points_per_triangle`` points together; see the module
    docstring for the refinement.
    """
    out = np.zeros((6, k))
    if len(a) == 0:
        return out
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    poly_area = np.bincount(owner, area, minlength=k)
    corners = np.stack([a, a + e1, a + e2])
    radius = np.zeros(k)
    np.maximum.at(radius, owner, np.abs(corners).max(axis=(0, 2)))
    scale_power = np.maximum(radius, np.finfo(float).tiny)[None, :] ** _DEGREE[:, None]
    used = 0
    for _ in range(MAX_ROUNDS + 1):
        m = len(a)
        if used and used + m * points_per_triangle > MAX_POINTS:
            break
        used += m * points_per_triangle
        q = high(a, e1, e2)
        err = np.abs(q - low(a, e1, e2))
        # The polygons' masses as now known: accepted parts plus the active ones' best values.
        mass = out[0] + np.bincount(owner, q[0], minlength=k)
        share = area / np.where(poly_area[owner] > 0.0, poly_area[owner], 1.0)
        budget = rtol * share * (mass[None, :] * scale_power)[:, owner]
        ok = (err <= budget).all(axis=0)
        for row in range(6):
            out[row] += np.bincount(owner[ok], q[row, ok], minlength=k)
        keep = ~ok
        if not keep.any():
            return out
        # The rejected triangles' four children (cut at the edge midpoints) are the next round;
        # their parents' values stand in for them if the rounds or the points run out.
        rest_owner, rest = owner[keep], q[:, keep]
        a, e1, e2, owner, area = a[keep], 0.5 * e1[keep], 0.5 * e2[keep], owner[keep], area[keep]
        a = np.concatenate([a, a + e1, a + e2, a + e1 + e2])
        e1 = np.concatenate([e1, e1, e1, -e1])
        e2 = np.concatenate([e2, e2, e2, -e2])
        owner = np.tile(owner, 4)
        area = np.tile(0.25 * area, 4)
    for row in range(6):
        out[row] += np.bincount(rest_owner, rest[row], minlength=k)
    return out
