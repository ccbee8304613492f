"""The online controller: poses in, safe commands out (paper, eq. 1-4), one call per sample.

:class:`Controller` is the one loop body of the package: :func:`terracover.simulate` calls it and
then integrates the dynamics; a lab's own loop (or a ROS 2 bridge) calls it with the poses it
measured and sends the commands it returns. It holds everything that is fixed for a team --
the accessible domains, located once from the start poses, the partitioner and the safety
filter with their caches -- so that each call only does the per-sample work: the partition
(eq. 1-2), the coverage input ``u_hat = -k (p - c)`` (eq. 3) and the safety filter (eq. 4).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from terracover.control.coverage import coverage_input, gains
from terracover.control.filter import FilterConfig, SafetyFilter
from terracover.dynamics import SingleIntegrator, Unicycle
from terracover.errors import (
    ArgumentError,
    PartitionError,
    PlacementError,
    SafetyFilterError,
    ScenarioError,
)
from terracover.mission.dispatch import Dispatcher, EventLog, clearance
from terracover.mission.events import EventsConfig
from terracover.partition import Partition, Partitioner, make_partitioner
from terracover.partition.limited import limit, radii
from terracover.world.density import Density
from terracover.world.world import World

if TYPE_CHECKING:
    from terracover.scenario.model import Scenario

__all__ = ["Command", "Controller"]

#: Defaults of the world-level settings (also how ``Controller(scenario)`` sees none was given).
_GAIN = 1.0
_DT = 0.033


@dataclass(frozen=True, eq=False)
class Command:
    """What the controller asks of the team at one sample (one row per robot).

    Attributes
    ----------
    velocity : (n, 2) array
        The safe velocity (m/s) of each steered point: the robot itself for a single
        integrator, the look-ahead point for a unicycle (paper, eq. 4).
    positions : (n, 2) array
        The steered points the command was computed at.
    nominal : (n, 2) array
        The input before the filter: the coverage input ``u_hat = -k (p - c)`` (eq. 3), or for
        a robot on an event (``busy``) the input toward it along its path.
    h : (n,) array
        Each robot's smallest barrier value at ``positions`` (``inf``: no barrier).
    intervened, fallback, corrected : (n,) bool arrays
        The filter changed the input; its QP was infeasible and the robot is held still; the
        input was scaled down after the solve so that ``h`` stays >= 0 at the next sample.
    speed_limited, barrier_active : (n,) bool arrays
        Of the changed inputs, from the QP's active set at its solution: the speed limit was
        active; some barrier row (terrain, wall, collision) was active. Both can hold.
    partition : Partition
        The partition the coverage input came from (cost, centroids, masses).
    poses : (n, 2) or (n, 3) array
        The poses the command is for, as passed to :meth:`Controller.step`.
    dynamics : SingleIntegrator or Unicycle
    linear, angular : (n,) arrays or None
        Unicycles only: the commands ``v`` (m/s) and ``omega`` (rad/s) that move the look-ahead
        point at ``velocity``, scaled uniformly to the robot's limits
        (:meth:`terracover.dynamics.Unicycle.commands`), so the direction is kept; ``None`` for
        single integrators. Computed on first use (a simulator integrates ``velocity``).
    active : (n,) bool array or None
        Which robots work; ``None``: all. A failed robot (:meth:`Controller.fail`) gets zero
        velocity, ``h = inf`` and no flags, and is not in ``partition``, whose rows are the
        robots :attr:`members` in order.
    """

    velocity: NDArray[np.float64]
    positions: NDArray[np.float64]
    nominal: NDArray[np.float64]
    h: NDArray[np.float64]
    intervened: NDArray[np.bool_]
    fallback: NDArray[np.bool_]
    corrected: NDArray[np.bool_]
    speed_limited: NDArray[np.bool_]
    barrier_active: NDArray[np.bool_]
    partition: Partition
    poses: NDArray[np.float64]
    dynamics: SingleIntegrator | Unicycle = field(default_factory=SingleIntegrator)
    active: NDArray[np.bool_] | None = None
    #: ``(n,)`` bool: the robots on an event (travelling to it or servicing it), whose
    #: ``nominal`` is the go-to-event input instead of the coverage input; ``None``: all on
    #: coverage.
    busy: NDArray[np.bool_] | None = None

    @property
    def n(self) -> int:
        return len(self.velocity)

    @property
    def members(self) -> NDArray[np.intp]:
        """The rows of the robots that work (all but the failed): the partition's robots."""
        if self.active is None:
            return np.arange(self.n, dtype=np.intp)
        return np.flatnonzero(self.active)

    @cached_property
    def _wheels(self) -> NDArray[np.float64] | None:
        if not isinstance(self.dynamics, Unicycle):
            return None
        return self.dynamics.commands(self.poses, self.velocity)

    @property
    def linear(self) -> NDArray[np.float64] | None:
        """Unicycles' linear speeds ``v`` (m/s), ``(n,)``; ``None`` for single integrators."""
        vw = self._wheels
        return None if vw is None else vw[:, 0]

    @property
    def angular(self) -> NDArray[np.float64] | None:
        """Unicycles' turn rates ``omega`` (rad/s), ``(n,)``; ``None`` for single integrators."""
        vw = self._wheels
        return None if vw is None else vw[:, 1]


class Controller:
    """The safe coverage controller of one team in one world (paper, eq. 1-4).

    Built once from the start poses; then :meth:`step` maps the poses of each sample to safe
    commands. The accessible domains are located once, at construction: the barriers keep every
    robot in its own, and a robot found outside it later is an error, not a new domain.

    ``Controller(scenario)`` takes everything from a scenario (its world, team, start poses,
    gains, filter, dynamics, ``dt``, cell definition and backend), exactly as
    :func:`terracover.simulate` does; change its settings with ``scenario.with_settings(...)``.

    Parameters
    ----------
    world : World or Scenario
        The world; or a scenario, and then nothing else.
    species : sequence of str
        Each robot's species.
    poses : (n, 2) or (n, 3) array
        The start positions (single integrators) or poses ``(x, y, theta)`` (unicycles: the
        wheel-axle centre and heading). Each robot's accessible domain is located from its
        ``(x, y)`` (``world.locate``).
    gain : float or (n,) array
        ``k_i`` of the coverage input ``u_hat_i = -k_i (p_i - c_i)`` (1/s), each finite and >= 0.
    filter_config : FilterConfig, optional
        Safety-filter settings. With unicycle dynamics its ``margin`` is raised to at least
        ``dynamics.margin`` (look-ahead distance plus body radius), so that the whole body stays
        on its terrain and inside the walls; :attr:`filter_config` is the one in use.
    dynamics : SingleIntegrator or Unicycle, optional
        Single integrators by default.
    dt : float
        The sampling step (s) the discrete-time safety guarantee is for (the Robotarium's 0.033
        by default). Call :meth:`step` at this period.
    definition : {"capable", "paper"}
        The cell definition that drives the robots.
    backend : {"exact", "grid"}
        The partition's geometry backend.
    partition_options : mapping, optional
        The backend's options: ``max_edge`` and ``order`` for ``exact``, ``shape`` for ``grid``
        (``SimulationConfig.partition_options()`` gives them); the backend's defaults if omitted.
    communication_radius : float or (n,) array, optional
        Each robot's communication radius (m; ``None`` entries: hears all): its cell is then its
        r-limited cell (:mod:`terracover.partition.limited`). Centralised if omitted. A robot
        that joins takes the radius of the first robot of its species (else hears all).
    events : EventsConfig, optional
        How events given to :meth:`add_event` are served (service radius, dispatch rule,
        service time; see :mod:`terracover.mission`). A robot dispatched to an event leaves
        coverage and follows the shortest path inside its accessible domain to it, through the
        same safety filter, then returns to coverage.

    Raises
    ------
    ArgumentError
        Settings or poses of the wrong kind or shape.
    PlacementError
        A robot outside the arena, on a terrain its species cannot use, or starting outside its
        barriers' safe set (``robot`` names it).
    TerrainError
        A synthesised barrier could not be built.

    Attributes
    ----------
    access : (n,) int array
        Each robot's accessible domain (index into ``world.domains``), located once.
    gain : (n,) array
    filter_config : FilterConfig
        The settings in use (the margin raised for unicycles).
    partitioner : Partitioner
    filter : SafetyFilter
        Kept between calls, with their caches.
    start : (n, 2) or (n, 3) array
        The start poses.
    world, species, dynamics, dt, definition, backend, n
        As given (``n`` robots).

    Notes
    -----
    Each :meth:`step` checks that every steered point is still in its accessible domain, to the
    tolerance :attr:`World.locate_tolerance` that located it there at construction (the
    domains' polygons are within ``world.tolerance`` of the true boundaries). First, before any
    partition, that the points are in the arena (the same comparison finds NaN and inf); then,
    after the filter, robots whose barrier value is negative are measured against their
    domain's polygon. The terrain barriers are negative wherever the domain is not (within the
    arena), so no robot is missed, and while the filter keeps every ``h >= 0`` the second test
    costs one comparison. ``h < 0`` alone is not an error: with a margin or a synthesised
    barrier it holds in a band inside the domain, and for two robots too close; the filter
    steers such robots back.

    Examples
    --------
    >>> import terracover as tc
    >>> sc = tc.load_scenario("paper-exp2")
    >>> ctrl = tc.Controller(sc.world, sc.species_of_team, sc.positions, gain=sc.gains,
    ...                      filter_config=sc.filter, dt=0.033)
    >>> p = sc.positions
    >>> for _ in range(3):
    ...     cmd = ctrl.step(p)
    ...     p = p + ctrl.dt * cmd.velocity
    >>> cmd.velocity.shape, bool(np.all(cmd.h >= 0))
    ((10, 2), True)
    >>> bool(np.all(np.linalg.norm(cmd.velocity, axis=1) <= sc.filter.speed_limit + 1e-12))
    True
    >>> cmd.partition.total_cost < ctrl.step(sc.positions).partition.total_cost
    True
    """

    def __init__(
        self,
        world: World | Scenario,
        species: Sequence[str] | None = None,
        poses: ArrayLike | None = None,
        *,
        gain: ArrayLike = _GAIN,
        filter_config: FilterConfig | None = None,
        dynamics: SingleIntegrator | Unicycle | None = None,
        dt: float = _DT,
        definition: str = "capable",
        backend: str = "exact",
        partition_options: Mapping[str, object] | None = None,
        events: EventsConfig | None = None,
        communication_radius: ArrayLike | None = None,
    ) -> None:
        if not isinstance(world, World):
            given = [
                name
                for name, value, default in (
                    ("species", species, None),
                    ("poses", poses, None),
                    ("gain", gain, _GAIN),
                    ("filter_config", filter_config, None),
                    ("dynamics", dynamics, None),
                    ("dt", dt, _DT),
                    ("definition", definition, "capable"),
                    ("backend", backend, "exact"),
                    ("partition_options", partition_options, None),
                    ("events", events, None),
                    ("communication_radius", communication_radius, None),
                )
                if value is not default
            ]
            self.__init__(**_scenario_arguments(world, given))  # type: ignore[misc]
            return
        if species is None or poses is None:
            raise ArgumentError("Controller(world, species, poses, ...) needs the team")
        dynamics = dynamics if dynamics is not None else SingleIntegrator()
        if not isinstance(dynamics, SingleIntegrator | Unicycle):
            raise ArgumentError(
                f"dynamics must be a SingleIntegrator or a Unicycle, got {dynamics!r}"
            )
        filter_config = filter_config if filter_config is not None else FilterConfig()
        if not isinstance(filter_config, FilterConfig):
            raise ArgumentError(f"filter_config must be a FilterConfig, got {filter_config!r}")
        if (
            isinstance(dt, bool)
            or not isinstance(dt, int | float)
            or not (np.isfinite(dt) and dt > 0)
        ):
            raise ArgumentError(f"dt must be a positive finite number (s), got {dt!r}")
        options = dict(partition_options) if partition_options is not None else {}

        self.world = world
        self.species: tuple[str, ...] = tuple(species)
        self.dynamics: SingleIntegrator | Unicycle = dynamics
        self.dt = float(dt)
        self.definition = definition
        self.backend = backend
        self._unicycle = isinstance(dynamics, Unicycle)
        state = self._state(poses, None)
        #: The start poses, as given (``(n, 2)`` or ``(n, 3)``).
        self.start: NDArray[np.float64] = state
        self.n = len(state)
        if len(self.species) != self.n:
            raise ArgumentError(f"{len(self.species)} species for {self.n} robots")
        try:
            self.gain: NDArray[np.float64] = gains(gain, self.n)
        except ScenarioError as exc:
            raise ArgumentError(exc.message) from None
        self.access: NDArray[np.intp] = world.locate(self.species, state[:, :2])
        if isinstance(dynamics, Unicycle) and filter_config.margin < dynamics.margin:
            filter_config = dataclasses.replace(filter_config, margin=dynamics.margin)
        self.filter_config = filter_config
        self._options = options
        #: Which robots work (:meth:`fail` clears one); the density in use (:meth:`step`'s t).
        self.active: NDArray[np.bool_] = np.ones(self.n, dtype=bool)
        self.density: Density = world.density
        self._now = state
        #: Each failed robot's pose when it failed (rows of working robots are unused).
        self._held = state.copy()
        #: Each robot's communication radius (m, ``inf``: hears all), ``None``: centralised.
        self.radius = None if communication_radius is None else radii(communication_radius, self.n)
        self.partitioner: Partitioner = limit(
            make_partitioner(world, backend, definition, **options), self.radius
        )
        self.filter = SafetyFilter(world, self.access, filter_config, self.dt)
        self.events = events if events is not None else EventsConfig()
        self.dispatcher = Dispatcher(
            world,
            self.species,
            self.access,
            self.events,
            clearance(filter_config.margin, filter_config.speed_limit, self.dt, world.tolerance),
            filter_config.speed_limit,
            self.dt,
        )
        self._samples = 0
        # The steered points must be in the arena (as world.locate has it) before any partition.
        a, tol = world.arena, world.locate_tolerance
        self._low = np.array([a.xmin - tol, a.ymin - tol])
        self._high = np.array([a.xmax + tol, a.ymax + tol])
        p = dynamics.point(state)
        self._in_arena(state, p)
        steered = None
        if isinstance(dynamics, Unicycle):
            steered = f"its look-ahead point, {dynamics.lookahead:g} m ahead of it,"
        self.filter.check_start(p, self.species, written=state[:, :2], steered=steered)

    def _state(self, poses: ArrayLike, n: int | None) -> NDArray[np.float64]:
        """``poses`` as an owned float array of ``n`` (any if None) rows of this dynamics."""
        try:
            state = np.array(poses, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ArgumentError(f"poses must be a numeric array: {exc}") from None
        width = 3 if self._unicycle else 2
        if state.shape != (n, width) and (
            n is not None or state.ndim != 2 or state.shape[1] != width
        ):
            rows = "n" if n is None else str(n)
            what = (
                "(x, y, theta) of unicycles" if self._unicycle else "(x, y) of single integrators"
            )
            raise ArgumentError(
                f"poses must have shape ({rows}, {width}), one row {what}; got {state.shape}"
            )
        if n is None:
            self._finite(state)
        elif self._unicycle:  # else the arena check on the points finds NaN and inf
            self._finite(state[self.active], self.members)
        return state

    @staticmethod
    def _finite(state: NDArray[np.float64], rows: NDArray[np.intp] | None = None) -> None:
        if not np.isfinite(state).all():
            bad = int(np.flatnonzero(~np.isfinite(state).all(axis=1))[0])
            row = bad if rows is None else int(rows[bad])
            raise ArgumentError(f"poses[{row}] is not finite: {state[bad].tolist()}")

    @property
    def members(self) -> NDArray[np.intp]:
        """The rows of the robots that work (all that have not failed), in order."""
        return np.flatnonzero(self.active)

    def _in_arena(
        self,
        state: NDArray[np.float64],
        p: NDArray[np.float64],
        rows: NDArray[np.intp] | None = None,
    ) -> None:
        """Refuse poses that are not finite, or steered points outside the arena."""
        if ((p >= self._low) & (p <= self._high)).all():  # False for NaN: one test for both
            return
        self._finite(state, rows)
        k = int(np.flatnonzero(~((p >= self._low) & (p <= self._high)).all(axis=1))[0])
        i = k if rows is None else int(rows[k])
        a = self.world.arena
        raise PlacementError(
            f"robot {i} ({self.species[i]}) at ({p[k, 0]:.6g}, {p[k, 1]:.6g}) is outside the "
            f"arena [{a.xmin:g}, {a.xmax:g}] x [{a.ymin:g}, {a.ymax:g}]"
            + (" (its look-ahead point)" if self._unicycle else ""),
            robot=i,
        )

    @property
    def time(self) -> float:
        """The time (s) of the next :meth:`step` by the controller's own clock (steps x dt)."""
        return self._samples * self.dt

    def add_event(self, point: ArrayLike, time: float | None = None) -> int:
        """An event at ``point`` ``(2,)``, arrived at ``time`` (s; default :attr:`time`).

        The next :meth:`step` dispatches a robot to it (``events.dispatch``), unless no robot's
        accessible domain holds it (then it is recorded as unreachable). Returns its number in
        :meth:`event_log`.

        Raises
        ------
        ArgumentError
            ``point`` not two finite numbers inside the arena.
        """
        return self.dispatcher.add(point, self.time if time is None else time)

    def event_log(self) -> EventLog:
        """The events given so far and what became of each (up to :attr:`time`)."""
        return self.dispatcher.log(self.time)

    def step(self, poses: ArrayLike, t: float | None = None) -> Command:
        """Safe commands for the team at ``poses`` ``(n, 2)`` or ``(n, 3)`` (paper, eq. 4).

        Partition the steered points (``definition``), take ``u_hat = -k (p - c)`` (eq. 3),
        replace it for robots on an event by the input toward it (:meth:`add_event`), and
        filter it. For unicycles the filter checks each barrier at the look-ahead points one step
        of ``dt`` ahead from these poses and scales inputs down where it would go negative.

        ``t`` (s) is the time of the sample: the density is the world's at that time
        (``world.density.at(t)``; a static density is the same at every time), so a density
        that moves is tracked by Lloyd's rule on the current ``phi(t)`` (see
        :mod:`terracover.mission.tracking` for what that does and does not guarantee).
        Without ``t`` the density of the last call is kept. Rows of failed robots
        (:meth:`fail`) are ignored and may hold anything, NaN too.

        Raises
        ------
        ArgumentError
            ``poses`` of another shape than the start's, or not finite.
        PlacementError
            A steered point farther than ``world.locate_tolerance`` outside its accessible
            domain (``robot`` is its row).
        SafetyFilterError
            An infeasible QP under ``on_infeasible="raise"``.
        """
        state = self._state(poses, self.n)
        if t is not None:
            self._track(t)
        rows = self.members
        whole = len(rows) == self.n
        # Failed robots stay where they stopped, as obstacles: their rows are the held ones.
        held = state if whole else np.where(self.active[:, None], state, self._held)
        points = self.dynamics.point(held)
        p = points if whole else points[rows]
        self._in_arena(held[rows], p, rows)
        try:
            part = self.partitioner(p, self.access[rows])
            coverage = np.zeros((self.n, 2))
            coverage[rows] = coverage_input(part, self.gain[rows])
            nominal, busy = self.dispatcher.steer(points, coverage, part, self.time, rows)
            predict = _predictor(self.dynamics, held, self.dt) if self._unicycle else None
            out = self.filter(points, nominal, predict, None if whole else ~self.active)
        except (PartitionError, SafetyFilterError):
            self._check_placement(p, np.ones(len(rows), dtype=bool), rows)  # a robot out?
            raise
        if len(rows) and out.h[rows].min() < 0.0:
            self._check_placement(p, out.h[rows] < 0.0, rows)
        self._now = held
        self._samples += 1
        rows_of: dict[str, NDArray[Any]] = {k: getattr(out, k) for k in _ROWS}
        if not whole:  # the failed: no input, no barrier, no flags
            for k, fill in _ROWS.items():
                rows_of[k] = rows_of[k].copy()
                rows_of[k][~self.active] = fill
        rows_of["positions"] = points
        return Command(
            velocity=rows_of["u"],
            positions=rows_of["positions"],
            nominal=rows_of["nominal"],
            h=rows_of["h"],
            intervened=rows_of["intervened"],
            fallback=rows_of["fallback"],
            corrected=rows_of["corrected"],
            speed_limited=rows_of["speed_limited"],
            barrier_active=rows_of["barrier_active"],
            partition=part,
            poses=state,
            dynamics=self.dynamics,
            active=self.active.copy(),
            busy=busy if busy.any() else None,
        )

    def _track(self, t: float) -> None:
        """Use the density at time ``t``: the partitioner's density-dependent caches change."""
        phi = self.world.density.at(t)
        if phi is not self.density:
            self.density = phi
            self.partitioner = self.partitioner.with_density(phi)

    @property
    def current_world(self) -> World:
        """The world with the density in use (``world.density.at(t)`` of the last step)."""
        return self.partitioner.world

    def _partitioner(self) -> Partitioner:
        inner = make_partitioner(self.current_world, self.backend, self.definition, **self._options)
        return limit(inner, None if self.radius is None else self.radius[self.members])

    def fail(self, robot: int) -> None:
        """Robot ``robot`` stops working: from the next :meth:`step` it gets no velocity.

        It leaves the partition, whose cells re-form among the others at the next step (with
        capable cells every point of the remaining robots' domains is owned again there; the
        partitioner's caches are started afresh), and stays in the filter as an obstacle where
        it was at the last step: with ``collisions`` on, the others keep their distance from it
        (its input held at 0, a pair with it is the other robot's alone). Its row of later
        poses is ignored and may hold anything, NaN too.

        Raises
        ------
        ArgumentError
            No such robot, one that has failed already, or the last working robot.
        """
        if isinstance(robot, bool) or not isinstance(robot, int | np.integer):
            raise ArgumentError(f"robot must be a robot's row (an integer), got {robot!r}")
        i = int(robot)
        if not 0 <= i < self.n:
            raise ArgumentError(f"no robot {i}: the team has {self.n} robots")
        if not self.active[i]:
            raise ArgumentError(f"robot {i} has already failed")
        if self.active.sum() == 1:
            raise ArgumentError(f"robot {i} is the last working robot and cannot fail")
        self.active[i] = False
        self._held[i] = self._now[i]
        self.dispatcher.retire(i)
        self.partitioner = self._partitioner()

    def join(self, species: str, pose: ArrayLike, *, gain: float | None = None) -> int:
        """A robot of ``species`` joins at ``pose`` (``(x, y)``, or ``(x, y, theta)`` of a
        unicycle); returns its row, ``n`` before the call. Later :meth:`step` calls take one
        more row of poses.

        It is validated like a start (the arena, a terrain of its species, its barriers' safe
        set and the spacing to the other robots at their poses of the last step, the failed
        ones where they stopped). Its gain is ``gain``, or the first robot's.

        Raises
        ------
        ArgumentError
            A pose of the wrong shape, or an unknown species.
        PlacementError
            A pose the team could not start from (``robot`` is the new row).
        """
        try:
            row = self._state(np.reshape(np.asarray(pose, dtype=float), (1, -1)), None)
        except ValueError as exc:
            raise ArgumentError(f"pose must be one robot's pose: {exc}") from None
        new = self.n
        species_all = (*self.species, species)
        now = np.vstack([np.where(self.active[:, None], self._now, self._held), row])
        try:
            access = self.world.locate(species_all[-1:], row[:, :2])
        except PlacementError as exc:
            raise PlacementError(
                str(exc).replace("robot 0 ", f"robot {new} ", 1), robot=new
            ) from None
        acc = np.append(self.access, access)
        filt = SafetyFilter(self.world, acc, self.filter_config, self.dt)
        p = self.dynamics.point(now)
        self._in_arena(row, p[-1:], np.array([new]))
        try:
            filt.check_start(p, species_all, written=now[:, :2])
        except PlacementError as exc:
            raise PlacementError(f"robot {new} ({species}) cannot join: {exc}", robot=new) from None
        k = float(self.gain[0]) if gain is None else gain
        self.gain = np.append(self.gain, gains(k, 1))
        if self.radius is not None:  # the radius of its species' first robot, else none
            same = [r for s, r in zip(self.species, self.radius, strict=True) if s == species]
            self.radius = np.append(self.radius, same[0] if same else np.inf)
        self.species, self.access = species_all, acc
        self.active = np.append(self.active, True)
        self._held = np.vstack([self._held, row])
        self.start = np.vstack([self.start, row])
        self.n += 1
        self._now = now
        self.filter = filt
        self.dispatcher.enlist(species, int(access[0]))
        self.partitioner = self._partitioner()
        return new

    def _check_placement(
        self, p: NDArray[np.float64], suspects: NDArray[np.bool_], rows: NDArray[np.intp]
    ) -> None:
        """Raise for the first suspect whose steered point is out of its accessible domain."""
        idx = np.flatnonzero(suspects)
        tol = self.world.locate_tolerance
        geoms = np.array([self.world.domains[int(d)].geometry for d in self.access[rows[idx]]])
        dist = shapely.distance(geoms, shapely.points(p[idx]))
        out = np.flatnonzero(dist > tol)
        if len(out) == 0:
            return
        k = int(idx[out[0]])
        i = int(rows[k])
        domain = self.world.domains[int(self.access[i])]
        point = "look-ahead point" if self._unicycle else "position"
        raise PlacementError(
            f"robot {i} ({self.species[i]}) has left its accessible domain {domain.name!r}: its "
            f"{point} ({p[k, 0]:.6g}, {p[k, 1]:.6g}) is {float(dist[out[0]]):.3g} m outside it "
            f"(tolerance {tol:.3g} m); a robot keeps the domain it started in",
            robot=i,
        )


#: The filter's per-robot outputs a command carries, and what a failed robot gets of each.
_ROWS: dict[str, Any] = {
    "u": 0.0,
    "nominal": 0.0,
    "h": np.inf,
    "intervened": False,
    "fallback": False,
    "corrected": False,
    "speed_limited": False,
    "barrier_active": False,
}


def _scenario_arguments(scenario: Any, given: list[str]) -> dict[str, Any]:
    """The world-level arguments of ``Controller(scenario)``; ``given``: others passed too."""
    from terracover.scenario.model import Scenario

    if not isinstance(scenario, Scenario):
        raise ArgumentError(
            f"Controller takes a World (with the team) or a Scenario, got {type(scenario).__name__}"
        )
    if given:
        raise ArgumentError(
            f"Controller(scenario) takes {', '.join(given)} from the scenario; change it there "
            "(scenario.with_settings(...), scenario.with_team(...))"
        )
    sim = scenario.simulation
    return {
        "world": scenario.world,
        "species": scenario.species_of_team,
        "poses": scenario.start_poses,
        "gain": scenario.gains,
        "filter_config": scenario.filter,
        "dynamics": scenario.dynamics,
        "dt": sim.dt,
        "definition": sim.definition,
        "backend": sim.backend,
        "partition_options": sim.partition_options(),
        "communication_radius": scenario.communication_radii,
        "events": scenario.events,
    }


def _predictor(
    dynamics: SingleIntegrator | Unicycle, state: NDArray[np.float64], dt: float
) -> Callable[[NDArray[np.float64]], NDArray[np.float64]]:
    """The steered points after one step from ``state`` under a point velocity."""

    def predict(u: NDArray[np.float64]) -> NDArray[np.float64]:
        return dynamics.point(dynamics.step(state, u, dt))

    return predict
