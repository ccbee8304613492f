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

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_array
from scipy.sparse.csgraph import connected_components

from terracover.control.alpha import Alpha, Cubic
from terracover.control.barriers.base import Barrier
from terracover.control.barriers.collision import CollisionBarrier
from terracover.control.barriers.distance import SynthesisReport, domain_barrier
from terracover.control.barriers.terrain import MinBarrier, TerrainBarrier
from terracover.control.barriers.walls import walls
from terracover.control.qp import QP, BatchQP, build_batch_qp, build_qp, solve_batch, solve_qp
from terracover.errors import PlacementError, SafetyFilterError, ScenarioError
from terracover.partition.base import check_choice
from terracover.world.world import World

__all__ = ["FilterConfig", "FilterOutput", "Predict", "SafetyFilter"]

Predict = Callable[[NDArray[np.float64]], NDArray[np.float64]]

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
    margin : float
        Keep the steered point this far (m) inside its domain and the walls; unicycles need
        their look-ahead distance plus body radius. With a margin, terrain barriers are
        synthesised from the domain's polygon shrunk by it.
    collisions : bool
        Pairwise barriers ``|p_i - p_j|^2 - d^2`` in one coupled QP per cluster of robots in
        reach of each other (solved by DAQP); the speed disc becomes an inscribed polygon of
        ``speed_polygon`` sides there.
    safety_distance : float
        ``d`` of the collision barriers (m); the Robotarium's 0.17 by default.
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
    margin: float = 0.0
    collisions: bool = False
    safety_distance: float = 0.17
    speed_polygon: int = 16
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
        for name in ("margin", "safety_distance"):
            x = getattr(self, name)
            if isinstance(x, bool) or not isinstance(x, int | float) or not np.isfinite(x) or x < 0:
                raise ScenarioError(f"{name} must be a finite number >= 0, got {x!r}")
        if (
            isinstance(self.speed_polygon, bool)
            or not isinstance(self.speed_polygon, int)
            or (self.speed_polygon < 4)
        ):
            raise ScenarioError(
                f"speed_polygon must be an integer >= 4, got {self.speed_polygon!r}"
            )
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
        wall_list: list[Barrier] = list(walls(world.arena, config.margin)) if config.walls else []
        # Robots of one accessible domain share their barriers: evaluate them per group.
        self.groups: list[tuple[NDArray[np.intp], list[Barrier]]] = []
        self.synthesised: dict[int, SynthesisReport] = {}
        for d in np.unique(self.access):
            barriers = self._terrain(int(d)) + wall_list
            self.groups.append((np.flatnonzero(self.access == d), barriers))
        self.width = max((len(b) for _, b in self.groups), default=0)
        self.exact = all(b.exact_curvature for _, bs in self.groups for b in bs)
        self.collisions = (
            CollisionBarrier(config.safety_distance, config.alpha, self.dt, config.speed_limit)
            if config.collisions
            else None
        )

    def _terrain(self, d: int) -> list[Barrier]:
        domain = self.world.domains[d]
        if domain.constraints == ():
            return []  # the whole arena: walls only
        synthesise = domain.constraints is None or self.config.terrain_barriers == "synthesised"
        if synthesise or self.config.margin > 0:
            spacing = 0.005
            smoothing = self.config.smoothing
            if smoothing is None:
                smoothing = max(2.0 * self.config.speed_limit * self.dt, 2.0 * spacing)
            barrier, report = domain_barrier(
                self.world, d, float(smoothing), spacing, erode=float(self.config.margin)
            )
            self.synthesised[d] = report
            return [barrier]
        constraints = domain.constraints if domain.constraints is not None else ()
        terrain: list[Barrier] = [TerrainBarrier(c) for c in constraints]
        if self.config.combine == "min" and len(terrain) > 1:
            terrain = [MinBarrier(terrain)]
        return terrain

    def check_start(self, positions: NDArray[np.float64], species: Sequence[str]) -> None:
        """Refuse a start where some robot's barrier is already negative.

        With a margin (unicycles) a robot can be on its terrain and still too close to its edge
        or to a wall; the filter would then have to push it back, which it cannot promise.

        Raises
        ------
        PlacementError
            Naming the first such robot, its barrier value and the margin.
        """
        h = self.barrier_values(positions)
        bad = np.flatnonzero(h < 0.0)
        if len(bad):
            i = int(bad[0])
            raise PlacementError(
                f"robot {i} ({species[i]}) at ({positions[i, 0]:.4g}, {positions[i, 1]:.4g}) "
                f"starts outside its safe set (barrier {h[i]:.3g}): it must be inside its "
                "barriers' safe set (synthesised barriers give up a thin band along the edge; "
                "`terracover check` shows it)"
                + (
                    f", at least {self.config.margin:g} m inside its terrain and the walls"
                    if self.config.margin > 0
                    else ""
                )
                + (
                    f", and {self.config.safety_distance:g} m from other robots"
                    if self.collisions is not None
                    else ""
                ),
                robot=i,
            )

    def barrier_values(self, positions: NDArray[np.float64]) -> NDArray[np.float64]:
        """Each robot's smallest barrier value, collisions included (``inf``: no barrier)."""
        h = np.full(self.n, np.inf)
        for idx, barriers in self.groups:
            for b in barriers:
                h[idx] = np.minimum(h[idx], b.value(positions[idx]))
        if self.collisions is not None:
            h = np.minimum(h, self.collisions.per_robot(positions))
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
        self,
        positions: NDArray[np.float64],
        nominal: NDArray[np.float64],
        predict: Predict | None = None,
    ) -> FilterOutput:
        """Filter the nominal inputs ``(n, 2)`` at ``positions`` ``(n, 2)``.

        ``predict(u)`` gives the steered points after one step under ``u``; by default the
        single integrator's ``positions + dt u``. With another (a unicycle's), ``h`` is checked
        on the predicted points and inputs are scaled down where it would go negative.
        """
        if not self.config.enabled:
            u = _scale_to(nominal, self.config.speed_limit)
            h = self.barrier_values(positions)
            none = np.zeros(self.n, dtype=bool)
            return FilterOutput(u, nominal, h, np.any(u != nominal, axis=1), none, none.copy())
        qp, h_own = self.build(positions, nominal)
        pairs = (
            self.collisions.pairs(positions)
            if self.collisions is not None
            else np.empty((0, 2), dtype=np.intp)
        )
        u, fallback = self._solve(qp, positions, pairs)
        h = h_own
        if len(pairs) and self.collisions is not None:
            h = np.minimum(h, self.collisions.per_robot(positions))
        corrected = np.zeros(self.n, dtype=bool)
        if predict is not None or not self.exact:
            u, corrected = self._backtrack(positions, u, h, predict)
        scale = 1.0 + np.linalg.norm(nominal, axis=1)
        intervened = np.linalg.norm(u - nominal, axis=1) > 1e-12 * scale
        return FilterOutput(u, nominal, h, intervened, fallback, corrected)

    def _infeasible(
        self, qp: BatchQP, bad: NDArray[np.intp], positions: NDArray[np.float64]
    ) -> None:
        """Raise for infeasible robots under ``on_infeasible="raise"``; else return (hold)."""
        if self.config.on_infeasible == "raise":
            h = self.barrier_values(positions)
            raise SafetyFilterError(
                f"safety-filter QP infeasible for robot(s) {bad.tolist()[:10]} "
                f"(smallest barrier values {h[bad][:10].round(6).tolist()})",
                problem=qp.subset(bad),
            )

    def _solve(
        self, qp: BatchQP, positions: NDArray[np.float64], pairs: NDArray[np.intp]
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Decoupled robots by the batch solver, clusters of neighbours by one QP each."""
        u = np.zeros((self.n, 2))
        fallback = np.zeros(self.n, dtype=bool)
        cluster = _clusters(self.n, pairs)
        alone = np.flatnonzero(cluster < 0)
        if len(alone):
            # With no cluster every robot is alone: solve the batch as built, no copy.
            sol = solve_batch(qp if len(alone) == self.n else qp.subset(alone))
            u[alone] = sol.u
            bad = alone[~sol.feasible]
            if len(bad):
                self._infeasible(qp, bad, positions)
                u[bad] = 0.0  # hold: u = 0 keeps every h unchanged
                fallback[bad] = True
        for c in range(int(cluster.max()) + 1 if len(pairs) else 0):
            members = np.flatnonzero(cluster == c)
            coupled = self._coupled(qp, positions, pairs, members)
            try:
                u[members] = solve_qp(coupled).reshape(-1, 2)
            except SafetyFilterError as exc:
                if self.config.on_infeasible == "raise":
                    raise SafetyFilterError(
                        f"coupled safety-filter QP infeasible for robots {members.tolist()[:10]}",
                        problem=exc.problem,
                    ) from None
                u[members] = 0.0
                fallback[members] = True
        return u, fallback

    def _coupled(
        self,
        qp: BatchQP,
        positions: NDArray[np.float64],
        pairs: NDArray[np.intp],
        members: NDArray[np.intp],
    ) -> QP:
        """The QP of one cluster: own rows, pair rows and polygonal speed limits."""
        if self.collisions is None:
            raise SafetyFilterError("no collision barrier")
        k = len(members)
        local = {int(r): i for i, r in enumerate(members)}
        sides = self.config.speed_polygon
        angles = 2.0 * np.pi * np.arange(sides) / sides
        normals = np.column_stack([np.cos(angles), np.sin(angles)])
        # The inscribed polygon: n . u <= v cos(pi / sides) keeps |u| <= v.
        v_in = self.config.speed_limit * np.cos(np.pi / sides)
        rows: list[NDArray[np.float64]] = []
        lower: list[float] = []
        for i, r in enumerate(members):
            for a, b in zip(qp.A[r][qp.mask[r]], qp.b[r][qp.mask[r]], strict=True):
                row = np.zeros(2 * k)
                row[2 * i : 2 * i + 2] = a
                rows.append(row)
                lower.append(float(b))
            for nrm in normals:
                row = np.zeros(2 * k)
                row[2 * i : 2 * i + 2] = -nrm
                rows.append(row)
                lower.append(-v_in)
        mine = pairs[np.isin(pairs[:, 0], members)]
        _, g, bb = self.collisions.rows(positions, mine)
        for (i, j), gi, bi in zip(mine, g, bb, strict=True):
            row = np.zeros(2 * k)
            row[2 * local[int(i)] : 2 * local[int(i)] + 2] = gi
            row[2 * local[int(j)] : 2 * local[int(j)] + 2] = -gi
            rows.append(row)
            lower.append(float(bi))
        target = qp.target[members].ravel()
        return build_qp(2.0 * np.eye(2 * k), -2.0 * target, np.array(rows), np.array(lower), None)

    def _backtrack(
        self,
        positions: NDArray[np.float64],
        u: NDArray[np.float64],
        h: NDArray[np.float64],
        predict: Predict | None,
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Scale ``u`` down where ``h`` at the next sample would go negative from ``h >= 0``.

        Unsafe robots (and, for collisions, both robots of an unsafe pair) have their input
        halved until every barrier holds; ``u = 0`` keeps the state, so this ends.
        """
        step = predict if predict is not None else (lambda v: positions + self.dt * v)
        start_ok = h >= 0.0
        scale = np.ones(self.n)
        corrected = np.zeros(self.n, dtype=bool)
        for _ in range(_BISECTION_STEPS):
            bad = (self.barrier_values(step(scale[:, None] * u)) < 0.0) & start_ok
            if not bad.any():
                break
            corrected |= bad
            scale[bad] *= 0.5
        else:
            scale[corrected] = 0.0
        return scale[:, None] * u, corrected


def _scale_to(u: NDArray[np.float64], limit: float) -> NDArray[np.float64]:
    norm = np.linalg.norm(u, axis=1, keepdims=True)
    return u * np.minimum(1.0, limit / np.maximum(norm, 1e-300))


def _clusters(n: int, pairs: NDArray[np.intp]) -> NDArray[np.intp]:
    """Cluster index of each robot linked by ``pairs``; ``-1`` for robots in no pair."""
    out = np.full(n, -1, dtype=np.intp)
    if len(pairs) == 0:
        return out
    graph = coo_array((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    linked = np.unique(pairs.ravel())
    _, compact = np.unique(labels[linked], return_inverse=True)
    out[linked] = compact
    return out
