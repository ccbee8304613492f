"""Mobility-constrained Voronoi partitions (paper, Sections II-III) behind one interface."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from numpy.typing import ArrayLike

from terracover.errors import ArgumentError
from terracover.partition.base import (
    BACKENDS,
    DEFINITIONS,
    MERGE_DISTANCE,
    Partition,
    Partitioner,
    check_choice,
)
from terracover.partition.exact import ExactPartition, ExactPartitioner
from terracover.partition.grid import GridPartition, GridPartitioner
from terracover.partition.raster import OwnerRaster
from terracover.world.world import World

__all__ = [
    "BACKENDS",
    "DEFINITIONS",
    "MERGE_DISTANCE",
    "PARTITIONERS",
    "ExactPartition",
    "ExactPartitioner",
    "GridPartition",
    "GridPartitioner",
    "OwnerRaster",
    "Partition",
    "Partitioner",
    "make_partitioner",
    "partition",
]


#: The backends by name. A new backend is one entry here (and its name in ``base.Backend``, the
#: type of the settings that choose it; a test checks that the two agree).
PARTITIONERS: Mapping[str, type[Partitioner]] = {
    "exact": ExactPartitioner,
    "grid": GridPartitioner,
}


def make_partitioner(
    world: World, backend: str = "exact", definition: str = "capable", **options: object
) -> Partitioner:
    """A partitioner of ``world`` for the named backend and cell definition.

    ``options`` are the backends' keywords (``max_edge`` and ``order`` for ``exact``, ``shape``
    for ``grid``, each backend's ``OPTIONS``); a backend takes its own and leaves the others',
    so one set of settings serves whichever backend is chosen.

    Raises
    ------
    ArgumentError
        An unknown backend, cell definition or option.
    """
    cls = PARTITIONERS[check_choice(backend, tuple(PARTITIONERS), "partition backend")]
    known = {name for c in PARTITIONERS.values() for name in c.OPTIONS}
    for name in options:
        if name not in known:
            raise ArgumentError(
                f"unknown partition option {name!r} (options: {', '.join(sorted(known))})"
            )
    return cls(world, definition, **{k: v for k, v in options.items() if k in cls.OPTIONS})


def partition(
    world: World,
    species: Sequence[str],
    positions: ArrayLike,
    *,
    definition: str = "capable",
    backend: str = "exact",
    **options: object,
) -> Partition:
    """Locate each robot's accessible domain and partition the team (one-off use).

    For repeated partitions of one world, keep a :func:`make_partitioner` and call it with the
    positions and accessible domains (``world.locate``), so that its caches are reused.
    """
    access = world.locate(species, positions)
    return make_partitioner(world, backend, definition, **options)(positions, access)
