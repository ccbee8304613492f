"""Compile the partition's kernels before a run, so that the compilation has a progress bar.

numba compiles each kernel of :mod:`terracover.partition.compiled` (and the edge flips of
:mod:`terracover.partition.kinetic`) on its first call, and caches the machine code on disk: the
first run on a machine pays seconds of compilation inside its first step, behind a progress bar
that does not move. :func:`compile_kernels` makes those first calls on a tiny world of its own,
through the same functions the partition calls (so with the same argument types), one kernel
family at a time; the command line shows it as a phase of its own. Once the cache holds them,
it only loads them (tens of milliseconds).

``python -m benchmarks.compile`` measures the compilation on an empty cache against loading it.

Examples
--------
>>> calls = []
>>> compile_kernels(update=lambda done, total: calls.append((done, total)))
>>> calls[-1] == (len(STAGES), len(STAGES)) or not compiled.ENABLED
True
>>> len(kernel_stages("exact", robots=10)) <= 1  # ten robots: the quadrature's kernels only
True
>>> kernel_stages("grid")
()
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import shapely

from terracover.partition import compiled

__all__ = ["STAGES", "Stage", "compile_kernels", "kernel_stages"]

_BOX = (0.0, 0.0, 1.0, 1.0)


def _quadrature() -> None:
    from terracover.partition.quadrature import oriented_ring_moments, polygon_moments
    from terracover.partition.static_edges import StaticEdges
    from terracover.world.density import Gaussian

    density = Gaussian([0.5, 0.5], [[0.1, 0.0], [0.0, 0.1]])
    square = shapely.box(*_BOX)
    polygon_moments(np.array([square], dtype=object), density)
    coords = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    rid = np.zeros(4, dtype=np.intp)
    static = StaticEdges()
    static.add(np.array([1, 2, 3, 0], dtype=np.intp))
    tag = np.arange(4, dtype=np.intp)
    oriented_ring_moments(
        coords, rid, np.zeros(1, dtype=np.intp), 1, density, tag=tag, static=static
    )


def _rings() -> None:
    from terracover.partition.clip import clip_rings
    from terracover.partition.pieces import PieceIndex

    piece = shapely.Point(0.5, 0.5).buffer(0.4)
    index = PieceIndex(piece, _BOX)
    boxes = np.array([[0.0, 0.0, 0.5, 0.5], [0.4, 0.4, 0.6, 0.6]])
    index.classify(boxes)
    coords, rid, cell, vertex = index.tree.near_vertices(boxes)
    normal = np.array([[1.0, 0.0], [0.0, 1.0]])
    offset = np.array([0.5, 0.5])
    lo = np.zeros(len(cell), dtype=np.intp)
    n = np.full(len(cell), 2, dtype=np.intp)
    clip_rings(coords, rid, lo, n, normal, offset, boxes[cell], vertex)


def _diagrams() -> None:
    from terracover.partition.kinetic import Triangulations

    rng = np.random.default_rng(0)
    sites = rng.uniform(0.1, 0.9, (40, 2))
    ids = np.arange(len(sites))
    kept = Triangulations()
    for _ in range(4):  # moves large enough to flip edges
        order = np.lexsort((sites[:, 1], sites[:, 0]))
        rings = kept.rings("warm-up", ids[order], sites[order], _BOX)
        if rings is not None:
            rings.half_planes()
            rings.subset(np.arange(2)).bounds  # noqa: B018 - computed to compile its kernel
            if rings.other is not None:
                compiled.twin_edges(rings.start, rings.other, np.arange(2))
        sites = np.clip(sites + rng.normal(0.0, 0.02, sites.shape), 0.05, 0.95)


def _discs() -> None:
    from terracover.partition.arcs import (
        carried_twins,
        clip_to_discs,
        cut_ring_moments,
        leaving_rings,
        ring_starts,
    )
    from terracover.partition.limited import split_leaving
    from terracover.world.density import Gaussian

    density = Gaussian([0.5, 0.5], [[0.1, 0.0], [0.0, 0.1]])
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    centre, radius = np.array([[0.5, 0.5]]), np.array([0.6])
    rid = np.zeros(4, dtype=np.intp)
    leaving = leaving_rings(square, ring_starts(rid, 1), centre, radius, np.ones(1, dtype=bool))
    split_leaving(rid, leaving, np.full(4, -1, dtype=np.intp), np.full(4, -1, dtype=np.intp))
    # (the laid-out cut, for densities the one pass does not serve: its caps' sums are numpy's)
    _, _, source, _ = clip_to_discs(square, rid, centre, radius, np.arange(4))
    carried_twins(np.full(4, -1, dtype=np.intp), rid, source)
    terms = density.kernel_terms()
    for twin in (None, np.full(4, -1, dtype=np.intp)):
        cut_ring_moments(
            square, rid, rid, 1, terms, centre, radius, edge=0.1, order=4, twin=twin,
            maybe=np.ones(1, dtype=bool),
        )  # fmt: skip


Stage = Callable[[], None]

#: The kernel families, compiled one after another: the quadrature's, which every partition of
#: the exact backend uses, those of pieces with more sites than GEOS's diagram serves, and the
#: cut to discs of the r-limited cells (:mod:`terracover.partition.limited`).
STAGES: tuple[Stage, ...] = (_quadrature, _rings, _diagrams, _discs)


def kernel_stages(
    backend: str = "exact", robots: int | None = None, *, limited: bool = False
) -> tuple[Stage, ...]:
    """The :data:`STAGES` a partition of ``robots`` (``None``: any number) on ``backend`` uses,
    with r-limited cells if ``limited``.

    None where the compiled kernels are not used
    (:data:`terracover.partition.compiled.ENABLED`) or on the ``grid`` backend, which has none;
    a team of at most ``FEW_SITES`` robots never reaches the kernels of the ring clip and the
    kept diagrams (:mod:`terracover.partition.exact`), so it uses the quadrature's only (and
    the discs', if limited).
    """
    from terracover.partition.exact import FEW_SITES

    if not compiled.ENABLED or backend != "exact":
        return ()
    few = robots is not None and robots <= FEW_SITES
    stages = (_quadrature,) if few else (_quadrature, _rings, _diagrams)
    return (*stages, _discs) if limited else stages


def compile_kernels(
    stages: Sequence[Stage] = STAGES, update: Callable[[int, int], None] | None = None
) -> None:
    """Compile (or load from numba's cache) the kernels of ``stages`` (see
    :func:`kernel_stages`), calling ``update(done, total)`` after each."""
    for done, stage in enumerate(stages, start=1):
        if compiled.ENABLED:
            stage()
        if update is not None:
            update(done, len(stages))
