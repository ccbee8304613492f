"""Tracking a density that moves, and the converged static reference it is measured against.

What the controller does
------------------------
At each sample ``t_k`` the :class:`~terracover.control.Controller` partitions with the density
of that time, ``phi(t_k) = world.density.at(t_k)``, and steers every robot towards its cell's
centroid, ``u_hat = -k (p - c(p, t_k))`` (Lloyd's rule on the current density), through the
same safety filter as for a static density.

What that guarantees, and what it does not
------------------------------------------
* **Terrains, walls and collisions: unchanged.** The barriers do not depend on ``phi``, so the
  discrete-time safety result of the static case holds at every sample whatever the density
  does: every robot stays in its accessible domain.
* **Convergence: none while the density moves.** The centroids move with ``phi``; the
  controller has no feed-forward term ``dc/dt``, so it lags. For a single integrator with
  gain ``k`` and no active constraint, a centroid moving at a constant speed ``v`` is followed
  at a distance that tends to ``v / k`` (the error ``e = p - c`` obeys ``de/dt = -k e - v``),
  plus the coupling of ``c`` on ``p``, which for a cell much smaller than the density's length
  scale is weak. With the speed limit ``s`` it keeps up only while ``v < s``; a density faster
  than the robots is not tracked. The lag is measured, not bounded by a proof: the test
  suite checks that a Gaussian moving slowly along a
  line (``v`` = 0.02 m/s, ``k`` = 3/s, three robots, one terrain) is followed with every robot
  within ``1.5 v / k`` = 0.01 m of its centroid after the first 10 s; measured, 0.0070 m
  against ``v / k`` = 0.0067 m (``tests/mission/test_tracking.py``).
* **After the density stops** (its last waypoint), the static result applies from then on:
  the robots converge to a centroidal partition of the final density.

The metric
----------
:func:`converged_cost` gives the cost of the converged static partition at a time: Lloyd's
iteration ``p <- c(p)`` on ``phi(t)`` from the team's current positions until no robot moves
more than ``tolerance`` (or ``iterations`` are done). It is a local optimum reached from where
the team is, the natural yardstick for a controller that is itself a local descent; the ratio
of the run's cost to it is 1 when the team has caught up. The safety filter is not applied
(the reference robots jump to their centroids, which may be outside their domains for
non-convex cells), so the run's cost can be a little above the reference even when converged.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from terracover.partition import make_partitioner
from terracover.world.world import World

__all__ = ["Converged", "converged_cost", "world_at"]


@dataclass(frozen=True, eq=False)
class Converged:
    """Lloyd's iteration to convergence: the cost, positions, and iterations it took."""

    cost: float
    positions: NDArray[np.float64]
    iterations: int
    converged: bool


def converged_cost(
    world: World,
    positions: NDArray[np.float64],
    access: NDArray[np.intp],
    *,
    time: float = 0.0,
    definition: str = "capable",
    backend: str = "exact",
    options: Mapping[str, object] | None = None,
    tolerance: float = 1e-3,
    iterations: int = 200,
) -> Converged:
    """The cost of the converged static partition of ``phi(time)`` from ``positions``.

    Examples
    --------
    >>> import terracover as tc
    >>> sc = tc.load_scenario("paper-exp2")
    >>> ref = converged_cost(sc.world, sc.positions, sc.locate_team())
    >>> start = tc.partition(sc.world, sc.species_of_team, sc.positions).total_cost
    >>> bool(ref.cost < start), ref.converged
    (True, True)
    """
    part = make_partitioner(world_at(world, time), backend, definition, **dict(options or {}))
    p = np.array(positions, dtype=float)
    cell = part(p, access)
    done = False
    k = 0
    while k < iterations:
        k += 1
        move = float(np.max(np.linalg.norm(cell.centroid - p, axis=1))) if len(p) else 0.0
        p = cell.centroid.copy()
        cell = part(p, access)
        if move < tolerance:
            done = True
            break
    return Converged(cell.total_cost, p, k, done)


def world_at(world: World, time: float) -> World:
    """``world`` with its density at ``time`` (``world`` itself for a static density)."""
    density = world.density.at(time)
    return world if density is world.density else dataclasses.replace(world, density=density)
