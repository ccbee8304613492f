"""Summaries of a run that users check first: did everyone stay safe, did it converge."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from numbers import Real
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray

from terracover.errors import ArgumentError
from terracover.simulate import Result

__all__ = ["RunSummary", "summarize"]


@dataclass(frozen=True)
class RunSummary:
    """Per-robot safety facts and per-run totals of a :class:`~terracover.simulate.Result`.

    ``domain_excursion`` is each robot's largest distance (m) outside its accessible domain's
    polygon over all samples (0 when it never left); ``min_barrier`` its smallest barrier value.
    ``interventions`` counts the robot-steps at which the filter changed the input; of those,
    ``speed_limited`` the ones where its speed limit was active and ``barrier_active`` the ones
    where a barrier row was (from the QP's active set; a robot-step can be both).
    """

    steps: int
    converged: bool
    final_cost: dict[str, float]
    final_unassigned: dict[str, float]
    min_barrier: NDArray[np.float64]
    domain_excursion: NDArray[np.float64]
    arena_excursion: NDArray[np.float64]
    interventions: int
    fallbacks: int
    corrected: int
    max_centroid_distance: float
    speed_limited: int = 0
    barrier_active: int = 0

    def stayed(self, tol: float) -> NDArray[np.bool_]:
        """Whether each robot stayed in its domain and the arena, up to ``tol`` metres."""
        if isinstance(tol, bool) or not isinstance(tol, Real) or not 0 <= float(tol) < math.inf:
            raise ArgumentError(f"tol must be a finite number >= 0, got {tol!r}")
        return (self.domain_excursion <= tol) & (self.arena_excursion <= tol)

    def to_json(self, species: Sequence[str], domains: Sequence[str], tol: float) -> dict[str, Any]:
        """The summary as JSON data; ``species`` and ``domains`` name each robot's."""
        n = len(self.min_barrier)
        for name, names in (("species", species), ("domains", domains)):
            if isinstance(names, str) or not isinstance(names, Sequence) or len(names) != n:
                raise ArgumentError(f"{name} must be a sequence of {n} names, one per robot")
        stayed = self.stayed(tol)
        return {
            "steps": self.steps,
            "converged": self.converged,
            "final_cost": self.final_cost,
            "final_unassigned_mass": self.final_unassigned,
            "max_centroid_distance": self.max_centroid_distance,
            "filter": {
                "interventions": self.interventions,
                "speed_limited": self.speed_limited,
                "barrier_active": self.barrier_active,
                "fallbacks": self.fallbacks,
                "corrected": self.corrected,
            },
            "all_stayed_in_domain": bool(stayed.all()),
            "robots": [
                {
                    "robot": i,
                    "species": species[i],
                    "domain": domains[i],
                    "min_barrier": _finite(self.min_barrier[i]),
                    "max_excursion_m": float(
                        max(self.domain_excursion[i], self.arena_excursion[i])
                    ),
                    "stayed": bool(stayed[i]),
                }
                for i in range(len(species))
            ],
        }


def _finite(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def summarize(result: Result) -> RunSummary:
    """Check every sample of a run against the true geometry and count the filter's work.

    Raises
    ------
    ArgumentError
        ``result`` not a :class:`~terracover.simulate.Result`.
    """
    if not isinstance(result, Result):
        raise ArgumentError(f"result must be a Result of simulate(), got {type(result).__name__}")
    world = result.world
    T1, n, _ = result.positions.shape
    flat = result.positions.reshape(-1, 2)
    pts = shapely.points(flat)
    access = np.tile(result.access, T1)
    excursion = np.zeros(len(flat))
    for d in np.unique(result.access):
        rows = np.flatnonzero(access == d)
        excursion[rows] = shapely.distance(world.domains[int(d)].geometry, pts[rows])
    a = world.arena
    arena_out = np.maximum.reduce(
        [
            a.xmin - flat[:, 0],
            flat[:, 0] - a.xmax,
            a.ymin - flat[:, 1],
            flat[:, 1] - a.ymax,
            np.zeros(len(flat)),
        ]
    )
    final = result.final
    gap = np.linalg.norm(final.positions - final.centroid, axis=1) if n else np.zeros(0)
    return RunSummary(
        steps=result.steps,
        converged=result.converged,
        final_cost={d: float(c[-1]) for d, c in result.cost.items()},
        final_unassigned={d: float(c[-1]) for d, c in result.unassigned.items()},
        min_barrier=result.h.min(axis=0) if T1 else np.full(n, np.inf),
        domain_excursion=excursion.reshape(T1, n).max(axis=0),
        arena_excursion=arena_out.reshape(T1, n).max(axis=0),
        interventions=int(result.intervened.sum()),
        fallbacks=int(result.fallback.sum()),
        corrected=int(result.corrected.sum()),
        max_centroid_distance=float(gap.max()) if n else 0.0,
        speed_limited=int(result.speed_limited.sum()),
        barrier_active=int(result.barrier_active.sum()),
    )
