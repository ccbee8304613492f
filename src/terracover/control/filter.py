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
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_array
from scipy.sparse.csgraph import connected_components

from terracover.control.alpha import Alpha, Cubic
from terracover.control.barriers.base import Barrier
from terracover.control.barriers.collision import CollisionBarrier
from terracover.control.barriers.distance import (
    SynthesisReport,
    default_spacing,
    domain_barrier,
)
from terracover.control.barriers.fused import FusedRows
from terracover.control.barriers.terrain import MinBarrier, TerrainBarrier
from terracover.control.barriers.walls import walls
from terracover.control.qp import QP, BatchQP, build_qp, solve_qp
from terracover.control.qp._checks import _row_any
from terracover.control.qp.batch import _solve as _solve_batch
from terracover.errors import ArgumentError, PlacementError, SafetyFilterError
from terracover.settings import setting, validate
from terracover.world.world import World

__all__ = ["FilterConfig", "FilterOutput", "Predict", "SafetyFilter"]

Predict = Callable[[NDArray[np.float64]], NDArray[np.float64]]

_BISECTION_STEPS = 40
#: The batched QPs' relative feasibility tolerance (:func:`terracover.control.qp.solve_batch`).
_QP_TOL = 1e-10


@dataclass(frozen=True)
class FilterConfig:
    """Safety-filter settings (the ``filter`` section of a scenario).

    Each field declares its setting once (doc, unit, bounds, default); see
    :mod:`terracover.settings`. On ``combine``: ``"each"`` (the default) gives one row per
    terrain constraint, each smooth, so the filter never chatters where two constraints tie, as
    at experiment 2's corner where the right ground's two inequalities meet; ``"min"`` is the
    paper's ``h_i = min_z h_{i,z}``, one row. With a ``margin``, terrain barriers are synthesised
    from the domain's polygon shrunk by it. With ``collisions``, pairwise barriers
    ``|p_i - p_j|^2 - d^2`` couple the robots in reach of each other into one QP per cluster
    (solved by DAQP), where the speed disc becomes an inscribed polygon of ``speed_polygon``
    sides.

    Examples
    --------
    >>> FilterConfig(speed_limit=0.1).speed_limit
    0.1
    >>> FilterConfig(combine="max")
    Traceback (most recent call last):
    ...
    terracover.settings.SettingError: FilterConfig.combine: expected one of each, min, found 'max'
    """

    alpha: Alpha = setting(
        None,
        "The class-K function of the barrier condition dh/dt >= -alpha(h).",
        kind="variant",
        factory=Cubic,
        ref="alpha",
        choices=("cubic", "linear"),
        base=Alpha,
        alias="alpha",
    )
    speed_limit: float = setting(
        0.2,
        "Largest robot speed, imposed inside the filter.",
        unit="m/s",
        positive=True,
        alias="speed_limit",
    )
    combine: str = setting(
        "each",
        "'each': one constraint per terrain inequality; 'min': the paper's min over them.",
        choices=("each", "min"),
        alias="combine",
    )
    walls: bool = setting(True, "The arena walls are barriers too.", alias="walls")
    on_infeasible: str = setting(
        "hold",
        "When the filter has no solution: 'hold' the robot still, or 'raise' an error.",
        choices=("hold", "raise"),
    )
    collisions: bool = setting(
        False, "Pairwise collision barriers between robots (one coupled QP per cluster)."
    )
    safety_distance: float = setting(
        0.17,
        "Closest two robots may come (the Robotarium's 0.17 m).",
        unit="m",
        minimum=0.0,
        maximum=10.0,
    )
    margin: float = setting(
        0.0,
        "Keep robots this far inside their terrain and the walls (unicycles: at least "
        "lookahead + body_radius, raised to that automatically).",
        unit="m",
        minimum=0.0,
        maximum=1.0,
    )
    terrain_barriers: str = setting(
        "auto",
        "'auto': the terrain's inequalities where it has them, else synthesised from "
        "its polygon; 'synthesised': always synthesised.",
        choices=("auto", "synthesised"),
    )
    smoothing: float | None = setting(
        None,
        "Smoothing of synthesised barriers (default max(2 speed_limit dt, 10 mm)).",
        kind="number",
        unit="m",
        minimum=0.0,
        maximum=1.0,
    )
    barrier_spacing: float | None = setting(
        None,
        "Node spacing of synthesised barriers (default: the arena's longer side / 640, the "
        "Robotarium's 5 mm); their check grid is a fifth of it, their band 50 times it.",
        kind="number",
        unit="m",
        positive=True,
    )
    memory_budget: float = setting(
        512.0,
        "Most memory one synthesised barrier may need; a finer one is refused, naming "
        "barrier_spacing.",
        unit="MB",
        positive=True,
        maximum=1e6,
    )
    speed_polygon: int = setting(
        16,
        "Sides of the polygon inscribed in the speed disc in the coupled (collision) QPs.",
        unit="sides",
        minimum=4,
        maximum=1024,
    )
    enabled: bool = setting(
        True,
        "false passes the coverage input through (only scaled to the speed limit).",
        alias="filter",
    )

    def __post_init__(self) -> None:
        validate(self)

    def synthesise(self, world: World, domain: int, dt: float) -> tuple[Barrier, SynthesisReport]:
        """The synthesised barrier of ``world.domains[domain]`` under these settings.

        Its lengths scale with the world: the spacing is ``barrier_spacing`` (default
        :func:`~terracover.control.barriers.distance.default_spacing`) and the smoothing
        ``smoothing`` (default ``max(2 speed_limit dt, 2 spacing)``: one step cannot jump over
        a rounded corner).
        """
        spacing = self.barrier_spacing
        if spacing is None:
            spacing = default_spacing(world.arena)
        smoothing = self.smoothing
        if smoothing is None:
            smoothing = max(2.0 * self.speed_limit * dt, 2.0 * spacing)
        return domain_barrier(
            world,
            domain,
            float(smoothing),
            float(spacing),
            erode=float(self.margin),
            memory_budget=self.memory_budget,
        )


@dataclass(frozen=True, eq=False)
class FilterOutput:
    """What the filter did at one step (all arrays have one row per robot).

    ``intervened``: the input was changed. Of those, from the QP's active set at its solution:
    ``speed_limited``, the speed limit (the disc, or in a coupled QP its polygon) is active;
    ``barrier_active``, some barrier row (terrain, wall or collision) is active. A robot can be
    both; a held robot (``fallback``) is neither.
    """

    u: NDArray[np.float64]
    nominal: NDArray[np.float64]
    h: NDArray[np.float64]
    intervened: NDArray[np.bool_]
    fallback: NDArray[np.bool_]
    corrected: NDArray[np.bool_]
    speed_limited: NDArray[np.bool_]
    barrier_active: NDArray[np.bool_]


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
            raise ArgumentError(f"dt must be positive and finite, got {dt!r}")
        self.world = world
        self.access = np.asarray(access, dtype=np.intp)
        self.config = config
        self.dt = float(dt)
        self.n = len(self.access)
        wall_list: list[Barrier] = list(walls(world.arena, config.margin)) if config.walls else []
        # Robots of one accessible domain share their barriers: evaluate them per group.
        self.groups: list[tuple[NDArray[np.intp], list[Barrier]]] = []
        self.synthesised: dict[int, SynthesisReport] = {}
        #: Domains whose barrier is synthesised from geometry (a map, or ``terrain_barriers:
        #: synthesised``), not only eroded by a margin.
        self.from_geometry: set[int] = set()
        for d in np.unique(self.access):
            barriers = self._terrain(int(d)) + wall_list
            self.groups.append((np.flatnonzero(self.access == d), barriers))
        self.width = max((len(b) for _, b in self.groups), default=0)
        self.exact = all(b.exact_curvature for _, bs in self.groups for b in bs)
        a = world.arena
        probe = np.array(
            [[x, y] for x in (a.xmin, 0.5 * (a.xmin + a.xmax), a.xmax) for y in (a.ymin, a.ymax)]
        )
        #: Every robot's barrier rows in one evaluation (:mod:`terracover.control.barriers.fused`).
        self.rows = FusedRows(
            self.groups, self.n, self.width, config.alpha, self.dt, config.speed_limit, probe
        )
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
            barrier, report = self.config.synthesise(self.world, d, self.dt)
            self.synthesised[d] = report
            if synthesise:
                self.from_geometry.add(d)
            return [barrier]
        constraints = domain.constraints if domain.constraints is not None else ()
        terrain: list[Barrier] = [TerrainBarrier(c) for c in constraints]
        if self.config.combine == "min" and len(terrain) > 1:
            terrain = [MinBarrier(terrain)]
        return terrain

    def check_start(
        self,
        positions: NDArray[np.float64],
        species: Sequence[str],
        *,
        written: NDArray[np.float64] | None = None,
        steered: str | None = None,
    ) -> None:
        """Refuse a start where some robot's barrier is already negative.

        With a margin (unicycles) a robot can be on its terrain and still too close to its edge
        or to a wall; the filter would then have to push it back, which it cannot promise.

        Parameters
        ----------
        positions : (n, 2) array
            The points the barriers are evaluated at.
        species : sequence of str
        written : (n, 2) array, optional
            The positions as the user gave them, to report (``positions`` if omitted); for
            unicycles the wheel-axle centres, of which ``positions`` are the look-ahead points.
        steered : str, optional
            What ``positions`` are when they differ from ``written``, e.g. "its look-ahead point
            0.05 m ahead"; said when the margin is the reason.

        Raises
        ------
        PlacementError
            Naming the first such robot at its written position, its barrier value, and only
            the reasons that apply to it (margin, synthesised barrier, robot spacing).
        """
        # Each barrier's own evaluation, once: a start on a boundary is judged as it always was
        # (the fused rows may round h = 0 to a few -1e-16).
        terrain = np.full(self.n, np.inf)
        for idx, barriers in self.groups:
            for b in barriers:
                terrain[idx] = np.minimum(terrain[idx], b.value(positions[idx]))
        spacing = (
            self.collisions.per_robot(positions)
            if self.collisions is not None
            else np.full(self.n, np.inf)
        )
        h = np.minimum(terrain, spacing)
        bad = np.flatnonzero(h < 0.0)
        if not len(bad):
            return
        i = int(bad[0])
        at = written if written is not None else positions
        reasons = []
        if terrain[i] < 0.0:
            if self.config.margin > 0:
                who = steered if steered else "it"
                reasons.append(
                    f"{who} must be at least {self.config.margin:g} m inside its terrain and the "
                    "walls"
                )
            if int(self.access[i]) in self.from_geometry:
                reasons.append(
                    "its barrier is synthesised from the terrain's geometry and gives up a thin "
                    "band along the edge (`terracover check` shows how much)"
                )
            if not reasons:
                reasons.append("it must be inside its terrain's barriers")
        if spacing[i] < 0.0:
            reasons.append(
                f"it must be at least {self.config.safety_distance:g} m from the other robots"
            )
        raise PlacementError(
            f"robot {i} ({species[i]}) at ({at[i, 0]:.6g}, {at[i, 1]:.6g}) starts outside its "
            f"safe set (barrier {h[i]:.3g}): " + "; ".join(reasons),
            robot=i,
        )

    def barrier_values(self, positions: NDArray[np.float64]) -> NDArray[np.float64]:
        """Each robot's smallest barrier value, collisions included (``inf``: no barrier)."""
        h = self.rows.smallest(self._points(positions, "positions"))
        if self.collisions is not None:
            h = np.minimum(h, self.collisions.per_robot(positions))
        return h

    def build(
        self, positions: NDArray[np.float64], nominal: NDArray[np.float64]
    ) -> tuple[BatchQP, NDArray[np.float64]]:
        """The batch QP of this step and each robot's smallest barrier value."""
        h, A, b = self.rows.rows(self._points(positions, "positions"))
        target = np.array(self._points(nominal, "nominal"))
        return BatchQP._trusted(target, A, b, self.rows.mask, self.rows.speed_limit), h

    def _points(self, value: NDArray[np.float64], name: str) -> NDArray[np.float64]:
        """``value`` as a float ``(n, 2)`` array (one row per robot), or an ArgumentError."""
        try:
            arr = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ArgumentError(f"{name} must be an (n, 2) array of numbers: {exc}") from None
        if arr.shape != (self.n, 2):
            raise ArgumentError(
                f"{name} must have shape ({self.n}, 2), one row per robot; got {arr.shape}"
            )
        return arr

    def __call__(
        self,
        positions: NDArray[np.float64],
        nominal: NDArray[np.float64],
        predict: Predict | None = None,
        still: NDArray[np.bool_] | None = None,
    ) -> FilterOutput:
        """Filter the nominal inputs ``(n, 2)`` at ``positions`` ``(n, 2)``.

        ``predict(u)`` gives the steered points after one step under ``u``; by default the
        single integrator's ``positions + dt u``. With another (a unicycle's), ``h`` is checked
        on the predicted points and inputs are scaled down where it would go negative.

        ``still`` marks robots that cannot move (failed robots kept as obstacles): their input
        is held at 0, so a collision pair with one of them is the other robot's alone. Give them
        a nominal input of 0.
        """
        if not self.config.enabled:
            u = _scale_to(nominal, self.config.speed_limit)
            h = self.barrier_values(positions)
            none = np.zeros(self.n, dtype=bool)
            scaled = np.any(u != nominal, axis=1)
            return FilterOutput(
                u, nominal, h, scaled, none, none.copy(), scaled.copy(), none.copy()
            )
        qp, h_own = self.build(positions, nominal)
        pairs = (
            self.collisions.pairs(positions)
            if self.collisions is not None
            else np.empty((0, 2), dtype=np.intp)
        )
        u, fallback, speed, barrier = self._solve(qp, positions, pairs, still)
        h = h_own
        if len(pairs) and self.collisions is not None:
            h = np.minimum(h, self.collisions.per_robot(positions))
        corrected = np.zeros(self.n, dtype=bool)
        if predict is not None or not self.exact:
            u, corrected = self._backtrack(positions, u, h, predict)
        scale = 1.0 + _row_norms(nominal)
        intervened = _row_norms(u - nominal) > 1e-12 * scale
        moved = intervened & ~fallback
        return FilterOutput(
            u, nominal, h, intervened, fallback, corrected, moved & speed, moved & barrier
        )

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
        self,
        qp: BatchQP,
        positions: NDArray[np.float64],
        pairs: NDArray[np.intp],
        still: NDArray[np.bool_] | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], NDArray[np.bool_]]:
        """Decoupled robots by the batch solver, clusters of neighbours by one QP each.

        Returns ``u``, the held robots, and from the active set at the solution the robots
        whose speed limit and whose barrier rows are active.
        """
        if not len(pairs):  # every robot alone: the batch as built, no copies
            sol = _solve_batch(qp, _QP_TOL)
            u = np.array(sol.u)
            fallback = ~sol.feasible
            if not sol.feasible.all():
                bad = np.flatnonzero(fallback)
                self._infeasible(qp, bad, positions)
                u[bad] = 0.0  # hold: u = 0 keeps every h unchanged
            return u, fallback, np.array(sol.speed_active), _row_any(sol.active)
        u = np.zeros((self.n, 2))
        fallback = np.zeros(self.n, dtype=bool)
        speed = np.zeros(self.n, dtype=bool)
        barrier = np.zeros(self.n, dtype=bool)
        cluster = _clusters(self.n, pairs)
        alone = np.flatnonzero(cluster < 0)
        if len(alone):
            # With no cluster every robot is alone: solve the batch as built, no copy.
            sol = _solve_batch(qp if len(alone) == self.n else qp.subset(alone), _QP_TOL)
            u[alone] = sol.u
            speed[alone] = sol.speed_active
            barrier[alone] = sol.active.any(axis=1)
            bad = alone[~sol.feasible]
            if len(bad):
                self._infeasible(qp, bad, positions)
                u[bad] = 0.0  # hold: u = 0 keeps every h unchanged
                fallback[bad] = True
        for c in range(int(cluster.max()) + 1 if len(pairs) else 0):
            members = np.flatnonzero(cluster == c)
            coupled = self._coupled(qp, positions, pairs, members, still)
            try:
                x = solve_qp(coupled)
            except SafetyFilterError as exc:
                if self.config.on_infeasible == "raise":
                    raise SafetyFilterError(
                        f"coupled safety-filter QP infeasible for robots {members.tolist()[:10]}",
                        problem=exc.problem,
                    ) from None
                u[members] = 0.0
                fallback[members] = True
                continue
            u[members] = x.reshape(-1, 2)
            # The active set: rows within a tolerance of their bound; each row's robots are
            # those with a nonzero block (one for own and speed rows, two for pair rows).
            G, lb = coupled.G, coupled.lower
            tight = np.abs(G @ x - lb) <= 1e-8 * (1.0 + np.abs(lb))
            touches = np.abs(G).reshape(len(G), -1, 2).sum(axis=2) > 0.0
            kinds = np.zeros(len(G), dtype=bool)  # True: a speed row (built per robot, in order)
            at = 0
            for r in members:
                at += int(qp.mask[r].sum())
                kinds[at : at + self.config.speed_polygon] = True
                at += self.config.speed_polygon
                at += 4 if still is not None and still[r] else 0  # the rows holding it still
            speed[members] |= (touches & (tight & kinds)[:, None]).any(axis=0)
            barrier[members] |= (touches & (tight & ~kinds)[:, None]).any(axis=0)
        return u, fallback, speed, barrier

    def _coupled(
        self,
        qp: BatchQP,
        positions: NDArray[np.float64],
        pairs: NDArray[np.intp],
        members: NDArray[np.intp],
        still: NDArray[np.bool_] | None = None,
    ) -> QP:
        """The QP of one cluster: own rows, pair rows and polygonal speed limits (and, for a
        robot that cannot move, rows that hold its input at 0)."""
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
            if still is not None and still[r]:  # u_r >= 0 and -u_r >= 0: held still
                for axis in (0, 1):
                    for sign in (1.0, -1.0):
                        row = np.zeros(2 * k)
                        row[2 * i + axis] = sign
                        rows.append(row)
                        lower.append(0.0)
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


def _row_norms(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """``np.linalg.norm(v, axis=1)``, the same sums, without its Python-level dispatch."""
    x, y = v[:, 0], v[:, 1]
    out: NDArray[np.float64] = np.sqrt(x * x + y * y)
    return out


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
