"""Random valid start positions: each robot uniformly where its species can operate."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from terracover.errors import StudyError
from terracover.world.world import World

__all__ = ["random_starts", "start_region"]

#: Candidates drawn per batch; fixed, so that a seed always gives the same positions.
_BATCH = 64
_MAX_DRAWS = 200_000


def start_region(world: World, species: str, margin: float) -> BaseGeometry:
    """The species' feasible set (all its accessible domains) shrunk by ``margin`` metres.

    The margin keeps starts off the boundary, where the barrier values are close to 0 and the
    polygons are only within the geometry tolerance of the true terrain boundary.

    Raises
    ------
    StudyError
        Nothing is left after shrinking.
    """
    parts = [d.geometry for d in world.domains if d.species == species]
    region = shapely.union_all(parts).buffer(-margin) if margin > 0 else shapely.union_all(parts)
    if region.is_empty or region.area <= 0:
        raise StudyError(
            f"no room for a {species} start {margin:g} m inside its accessible domains; "
            "lower start_margin"
        )
    shapely.prepare(region)
    return region


def random_starts(
    regions: dict[str, BaseGeometry],
    species: Sequence[str],
    rng: np.random.Generator,
    *,
    min_separation: float,
) -> NDArray[np.float64]:
    """``(n, 2)`` starts, robot by robot, area-uniform in its species' region.

    A candidate is kept if it lies in the region and at least ``min_separation`` from every
    robot placed before it (rejection sampling from the region's bounding box).

    Raises
    ------
    StudyError
        A robot could not be placed (the team does not fit with that separation).

    Examples
    --------
    >>> from shapely.geometry import box
    >>> p = random_starts({"a": box(0, 0, 1, 1)}, ["a", "a"], np.random.default_rng(0),
    ...                   min_separation=0.1)
    >>> p.shape, bool(np.linalg.norm(p[0] - p[1]) >= 0.1)
    ((2, 2), True)
    """
    placed = np.zeros((0, 2))
    for i, s in enumerate(species):
        region = regions[s]
        xmin, ymin, xmax, ymax = region.bounds
        drawn = 0
        while True:
            if drawn >= _MAX_DRAWS:
                raise StudyError(
                    f"could not place robot {i} ({s}) at least {min_separation:g} m from the "
                    f"{len(placed)} robots before it after {drawn} draws; lower min_separation "
                    "or team_size"
                )
            cand = rng.uniform((xmin, ymin), (xmax, ymax), size=(_BATCH, 2))
            drawn += _BATCH
            cand = cand[shapely.contains_xy(region, cand[:, 0], cand[:, 1])]
            if len(placed):
                near = np.linalg.norm(cand[:, None, :] - placed[None, :, :], axis=2)
                cand = cand[near.min(axis=1) >= min_separation]
            if len(cand):
                placed = np.vstack([placed, cand[:1]])
                break
    return placed
