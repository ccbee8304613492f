"""Summaries of a run that users check first: did everyone stay safe, did it converge."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from numbers import Real
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray

from terracover.errors import ArgumentError
from terracover.simulate import Recorder, Result, RunEnd, RunInfo, Sample, replay

__all__ = ["RunSummary", "SummaryRecorder", "summarize"]


@dataclass(frozen=True)
class RunSummary:
    """Per-robot safety facts and per-run totals of a :class:`~terracover.simulate.Result`.

    ``domain_excursion`` is each robot's largest distance (m) outside its accessible domain's
    polygon over all samples (0 when it never left); ``min_barrier`` its smallest barrier value.
    ``interventions`` counts the robot-steps at which the filter changed the input; of those,
    ``speed_limited`` the ones where its speed limit was active and ``barrier_active`` the ones
    where a barrier row was (from the QP's active set; a robot-step can be both).
    ``initial_cost`` and ``final_cost`` hold every cell definition's cost at the first and the
    last sample (the other definition is always recorded there), ``initial_unassigned`` and
    ``final_unassigned`` their unowned density mass.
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
    initial_cost: dict[str, float] = field(default_factory=dict)
    initial_unassigned: dict[str, float] = field(default_factory=dict)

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
            "initial_cost": self.initial_cost,
            "initial_unassigned_mass": self.initial_unassigned,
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


class SummaryRecorder(Recorder):
    """Makes a run's :class:`RunSummary` as it goes, one sample at a time (:attr:`summary`).

    What it keeps is per robot (smallest barrier value, largest excursions) and per run
    (counts, the costs at the first and last sample): flat in the number of steps.
    """

    def __init__(self) -> None:
        self.summary: RunSummary | None = None

    def begin(self, run: RunInfo) -> None:
        n = run.n
        self._world = run.world
        self._access = np.asarray(run.access, dtype=np.intp)
        self._domains = {int(d): np.flatnonzero(self._access == d) for d in np.unique(run.access)}
        for d in self._domains:
            shapely.prepare(run.world.domains[d].geometry)
        self._min_h = np.full(n, np.inf)
        self._domain = np.zeros(n)
        self._arena = np.zeros(n)
        self._counts = dict.fromkeys(
            ("intervened", "fallback", "corrected", "speed_limited", "barrier_active"), 0
        )
        self._first: dict[str, tuple[float, float]] = {}
        self._last: dict[str, tuple[float, float]] = {}
        self._samples = 0

    def record(self, sample: Sample) -> None:
        p = sample.positions
        self._samples += 1
        np.minimum(self._min_h, sample.h, out=self._min_h)
        for d, rows in self._domains.items():
            geom = self._world.domains[d].geometry
            inside = shapely.contains_xy(geom, p[rows, 0], p[rows, 1])
            out = rows[~inside]
            if len(out):  # inside points are at distance 0: only the others are measured
                far = shapely.distance(geom, shapely.points(p[out]))
                self._domain[out] = np.maximum(self._domain[out], far)
        a = self._world.arena
        beyond = np.maximum.reduce(
            [a.xmin - p[:, 0], p[:, 0] - a.xmax, a.ymin - p[:, 1], p[:, 1] - a.ymax]
        )
        np.maximum(self._arena, beyond, out=self._arena)
        for k in self._counts:
            flags = getattr(sample, k)
            if flags is not None:
                self._counts[k] += int(np.count_nonzero(flags))
        for name, c in sample.cost.items():
            value = (c, sample.unassigned[name])
            self._first.setdefault(name, value)
            self._last[name] = value

    def end(self, run: RunEnd) -> None:
        final = run.final
        n = len(self._min_h)
        gap = np.linalg.norm(final.positions - final.centroid, axis=1) if n else np.zeros(0)
        self.summary = RunSummary(
            steps=run.steps,
            converged=run.converged,
            final_cost={d: float(c) for d, (c, _) in self._last.items()},
            final_unassigned={d: float(m) for d, (_, m) in self._last.items()},
            min_barrier=self._min_h.copy(),
            domain_excursion=self._domain.copy(),
            arena_excursion=self._arena.copy(),
            interventions=self._counts["intervened"],
            fallbacks=self._counts["fallback"],
            corrected=self._counts["corrected"],
            max_centroid_distance=float(gap.max()) if n else 0.0,
            speed_limited=self._counts["speed_limited"],
            barrier_active=self._counts["barrier_active"],
            initial_cost={d: float(c) for d, (c, _) in self._first.items()},
            initial_unassigned={d: float(m) for d, (_, m) in self._first.items()},
        )


def summarize(result: Result) -> RunSummary:
    """Check every sample of a run against the true geometry and count the filter's work.

    The samples are those ``result`` holds (all of a :func:`~terracover.simulate` result);
    ``terracover run`` makes the same summary while the run goes (:class:`SummaryRecorder`).

    Raises
    ------
    ArgumentError
        ``result`` not a :class:`~terracover.simulate.Result`.
    """
    if not isinstance(result, Result):
        raise ArgumentError(f"result must be a Result of simulate(), got {type(result).__name__}")
    recorder = SummaryRecorder()
    replay(result, [recorder])
    assert recorder.summary is not None
    return recorder.summary
