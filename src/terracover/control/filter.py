"""The safety filter, paper eq. (4): the admissible input closest to the coverage input.

For every robot, ``min |u_i - u_hat_i|^2`` subject to one row per barrier (terrain constraints of
its accessible domain and the arena walls; see :mod:`terracover.control.barriers.base` for the
step-size-aware row) and the speed limit ``|u_i| <= v_max``. Without inter-robot barriers the
problems decouple and are solved all at once, exactly (:func:`terracover.control.qp.solve_batch`).

Two guards make ``h >= 0`` hold at every sample, not only in continuous time:

* the rows carry the discrete-time term, exact for barriers of degree <= 2;
* for other barriers, ``h(p + dt u)`` is evaluated after the solve and, where it would be
  negative, ``u`` is scaled down (bisection on ``s`` in ``[0, 1]``; ``s = 0`` keeps ``h``) and the
  robot is counted as *corrected*.

An infeasible QP (rare: it needs ``|grad h| v_max`` below the discrete-time term, e.g. at a
critical point of ``h`` on the boundary) either raises :class:`SafetyFilterError` carrying the
problem (``on_infeasible="raise"``) or holds the robot still (``"hold"``, the default: ``u = 0``
keeps every ``h`` unchanged under the single integrator, so it is safe) and counts a *fallback*.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from terracover.control.alpha import Alpha, Cubic
from terracover.control.barriers.base import Barrier
from terracover.control.barriers.distance import SynthesisReport, domain_barrier
from terracover.control.barriers.terrain import MinBarrier, TerrainBarrier
from terracover.control.barriers.walls import walls
from terracover.control.qp import BatchQP, build_batch_qp, solve_batch
from terracover.errors import SafetyFilterError, ScenarioError
from terracover.partition.base import check_choice
from terracover.world.world import World

__all__ = ["FilterConfig", "FilterOutput", "SafetyFilter"]

_BISECTION_STEPS = 40


@dataclass(frozen=True)
class FilterConfig:
    """Safety-filter settings.

    Attributes
    ----------
    alpha : Alpha
        The class-K function; the paper's ``100 h^3`` by default.
    speed_limit : float
        ``|u_i| <= speed_limit`` (m/s), imposed inside the QP; the Robotarium's 0.2 by default.
    combine : {"each", "min"}
        ``"each"``: one row per terrain constraint (default: each row is smooth, so the filter
        never chatters where two constraints tie, as at experiment 2's corner where the right
        ground's two inequalities meet); ``"min"``: the paper's ``h_i = min_z h_{i,z}``, one row.
    walls : bool
        Arena walls as barriers for every robot.
    on_infeasible : {"hold", "raise"}
    terrain_barriers : {"auto", "synthesised"}
        ``"auto"``: the closed-form inequalities where the domain has them, else a barrier
        synthesised from its polygon (:mod:`terracover.control.barriers.distance`);
        ``"synthesised"``: always the synthesised one.
    smoothing : float or None
        Smoothing (m) of synthesised barriers; default ``max(2 v_max dt, 2 spacing)``.
    enabled : bool
        ``False`` passes ``u_hat`` through, only scaled to the speed limit (for comparisons).
    """

    alpha: Alpha = field(default_factory=Cubic)
    speed_limit: float = 0.2
    combine: str = "each"
    walls: bool = True
    on_infeasible: str = "hold"
    terrain_barriers: str = "auto"
    smoothing: float | None = None
    enabled: bool = True

    def __post_init__(self) -> None:
        v = self.speed_limit
        if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v) or v <= 0:
            raise ScenarioError(f"speed_limit must be a positive finite number, got {v!r}")
        check_choice(self.combine, ("each", "min"), "barrier combination")
        check_choice(self.on_infeasible, ("hold", "raise"), "on_infeasible policy")
        check_choice(self.terrain_barriers, ("auto", "synthesised"), "terrain barrier kind")
        s = self.smoothing
        if s is not None and (isinstance(s, bool) or not np.isfinite(s) or s < 0):
            raise ScenarioError(f"smoothing must be a finite number >= 0, got {s!r}")
        if not isinstance(self.alpha, Alpha):
            raise ScenarioError(f"alpha must be an Alpha, got {self.alpha!r}")


@dataclass(frozen=True, eq=False)
class FilterOutput:
    """What the filter did at one step (all arrays have one row per robot)."""

    u: NDArray[np.float64]
    nominal: NDArray[np.float64]
    h: NDArray[np.float64]
    intervened: NDArray[np.bool_]
    fallback: NDArray[np.bool_]
    corrected: NDArray[np.bool_]


class SafetyFilter:
    """The safety filter of one team, whose accessible domains are fixed.

    Parameters
    ----------
    world : World
    access : (n,) int array
        Each robot's accessible domain (``world.locate``).
    config : FilterConfig
    dt : float
        The integration step (s) the discrete-time guarantee is for.

    Raises
    ------
    TerrainError
        A synthesised barrier could not be built (a domain too thin for its smoothing).
    """

    def __init__(
        self, world: World, access: NDArray[np.intp], config: FilterConfig, dt: float
    ) -> None:
        if not (np.isfinite(dt) and dt > 0):
            raise ScenarioError(f"dt must be positive and finite, got {dt!r}")
        self.world = world
        self.access = np.asarray(access, dtype=np.intp)
        self.config = config
        self.dt = float(dt)
        self.n = len(self.access)
        wall_list: list[Barrier] = list(walls(world.arena)) if config.walls else []
        # Robots of one accessible domain share their barriers: evaluate them per group.
        self.groups: list[tuple[NDArray[np.intp], list[Barrier]]] = []
        self.synthesised: dict[int, SynthesisReport] = {}
        for d in np.unique(self.access):
            barriers = self._terrain(int(d)) + wall_list
            self.groups.append((np.flatnonzero(self.access == d), barriers))
        self.width = max((len(b) for _, b in self.groups), default=0)
        self.exact = all(b.exact_curvature for _, bs in self.groups for b in bs)

    def _terrain(self, d: int) -> list[Barrier]:
        domain = self.world.domains[d]
        if domain.constraints == ():
            return []  # the whole arena: walls only
        if domain.constraints is None or self.config.terrain_barriers == "synthesised":
            spacing = 0.005
            smoothing = self.config.smoothing
            if smoothing is None:
                smoothing = max(2.0 * self.config.speed_limit * self.dt, 2.0 * spacing)
            barrier, report = domain_barrier(self.world, d, float(smoothing), spacing)
            self.synthesised[d] = report
            return [barrier]
        terrain: list[Barrier] = [TerrainBarrier(c) for c in domain.constraints]
        if self.config.combine == "min" and len(terrain) > 1:
            terrain = [MinBarrier(terrain)]
        return terrain

    def barrier_values(self, positions: NDArray[np.float64]) -> NDArray[np.float64]:
        """Each robot's smallest barrier value (``inf`` for a robot with no barrier)."""
        h = np.full(self.n, np.inf)
        for idx, barriers in self.groups:
            for b in barriers:
                h[idx] = np.minimum(h[idx], b.value(positions[idx]))
        return h

    def build(
        self, positions: NDArray[np.float64], nominal: NDArray[np.float64]
    ) -> tuple[BatchQP, NDArray[np.float64]]:
        """The batch QP of this step and each robot's smallest barrier value."""
        n, k = self.n, self.width
        A = np.zeros((n, k, 2))
        b = np.zeros((n, k))
        mask = np.zeros((n, k), dtype=bool)
        h = np.full(n, np.inf)
        v = np.full(n, self.config.speed_limit)
        for idx, barriers in self.groups:
            for j, barrier in enumerate(barriers):
                hj, aj, bj = barrier.rows(positions[idx], self.config.alpha, self.dt, v[idx])
                A[idx, j], b[idx, j], mask[idx, j] = aj, bj, True
                h[idx] = np.minimum(h[idx], hj)
        return build_batch_qp(nominal, A, b, mask=mask, speed_limit=v), h

    def __call__(
        self, positions: NDArray[np.float64], nominal: NDArray[np.float64]
    ) -> FilterOutput:
        """Filter the nominal inputs ``(n, 2)`` at ``positions`` ``(n, 2)``."""
        if not self.config.enabled:
            u = _scale_to(nominal, self.config.speed_limit)
            h = self.barrier_values(positions)
            none = np.zeros(self.n, dtype=bool)
            return FilterOutput(u, nominal, h, np.any(u != nominal, axis=1), none, none.copy())
        qp, h = self.build(positions, nominal)
        sol = solve_batch(qp)
        u = sol.u.copy()
        fallback = ~sol.feasible
        if fallback.any():
            if self.config.on_infeasible == "raise":
                bad = np.flatnonzero(fallback)
                raise SafetyFilterError(
                    f"safety-filter QP infeasible for robot(s) {bad.tolist()[:10]} "
                    f"(smallest barrier values {h[bad][:10].round(6).tolist()})",
                    problem=qp.subset(bad),
                )
            u[fallback] = 0.0
        corrected = np.zeros(self.n, dtype=bool)
        if not self.exact:
            u, corrected = self._backtrack(positions, u, h)
        intervened = np.linalg.norm(u - nominal, axis=1) > 1e-12 * (
            1.0 + np.linalg.norm(nominal, axis=1)
        )
        return FilterOutput(u, nominal, h, intervened, fallback, corrected)

    def _backtrack(
        self, positions: NDArray[np.float64], u: NDArray[np.float64], h: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Scale ``u`` where ``h(p + dt u)`` would go negative from ``h(p) >= 0``."""

        def unsafe(scale: NDArray[np.float64]) -> NDArray[np.bool_]:
            return self.barrier_values(positions + self.dt * scale[:, None] * u) < 0.0

        bad = unsafe(np.ones(self.n)) & (h >= 0.0)
        if not bad.any():
            return u, bad
        lo = np.zeros(self.n)
        hi = np.ones(self.n)
        for _ in range(_BISECTION_STEPS):
            mid = 0.5 * (lo + hi)
            worse = unsafe(np.where(bad, mid, 0.0))
            hi = np.where(bad & worse, mid, hi)
            lo = np.where(bad & ~worse, mid, lo)
        out = u.copy()
        out[bad] *= lo[bad, None]
        return out, bad


def _scale_to(u: NDArray[np.float64], limit: float) -> NDArray[np.float64]:
    norm = np.linalg.norm(u, axis=1, keepdims=True)
    return u * np.minimum(1.0, limit / np.maximum(norm, 1e-300))
