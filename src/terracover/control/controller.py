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
from terracover.partition import Partition, Partitioner, make_partitioner
from terracover.partition.limited import LimitedPartitioner, radii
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
        The coverage input ``u_hat = -k (p - c)`` (eq. 3) before the filter.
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

    @property
    def n(self) -> int:
        return len(self.velocity)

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
        r-limited cell (:mod:`terracover.partition.limited`). Centralised if omitted.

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
        self.partitioner: Partitioner = make_partitioner(world, backend, definition, **options)
        if communication_radius is not None:  # decentralised: r-limited cells
            self.partitioner = LimitedPartitioner(
                self.partitioner, radii(communication_radius, self.n)
            )
        self.filter = SafetyFilter(world, self.access, filter_config, self.dt)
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
        if self._unicycle or n is None:  # else the arena check on the points finds NaN and inf
            self._finite(state)
        return state

    @staticmethod
    def _finite(state: NDArray[np.float64]) -> None:
        if not np.isfinite(state).all():
            bad = int(np.flatnonzero(~np.isfinite(state).all(axis=1))[0])
            raise ArgumentError(f"poses[{bad}] is not finite: {state[bad].tolist()}")

    def _in_arena(self, state: NDArray[np.float64], p: NDArray[np.float64]) -> None:
        """Refuse poses that are not finite, or steered points outside the arena."""
        if ((p >= self._low) & (p <= self._high)).all():  # False for NaN: one test for both
            return
        self._finite(state)
        i = int(np.flatnonzero(~((p >= self._low) & (p <= self._high)).all(axis=1))[0])
        a = self.world.arena
        raise PlacementError(
            f"robot {i} ({self.species[i]}) at ({p[i, 0]:.6g}, {p[i, 1]:.6g}) is outside the "
            f"arena [{a.xmin:g}, {a.xmax:g}] x [{a.ymin:g}, {a.ymax:g}]"
            + (" (its look-ahead point)" if self._unicycle else ""),
            robot=i,
        )

    def step(self, poses: ArrayLike) -> Command:
        """Safe commands for the team at ``poses`` ``(n, 2)`` or ``(n, 3)`` (paper, eq. 4).

        Partition the steered points (``definition``), take ``u_hat = -k (p - c)`` (eq. 3) and
        filter it. For unicycles the filter checks each barrier at the look-ahead points one step
        of ``dt`` ahead from these poses and scales inputs down where it would go negative.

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
        p = self.dynamics.point(state)
        self._in_arena(state, p)
        try:
            part = self.partitioner(p, self.access)
            predict = _predictor(self.dynamics, state, self.dt) if self._unicycle else None
            out = self.filter(p, coverage_input(part, self.gain), predict)
        except (PartitionError, SafetyFilterError):
            self._check_placement(p, np.ones(self.n, dtype=bool))  # a robot out is the cause
            raise
        if self.n and out.h.min() < 0.0:
            self._check_placement(p, out.h < 0.0)
        return Command(
            out.u,
            p,
            out.nominal,
            out.h,
            out.intervened,
            out.fallback,
            out.corrected,
            out.speed_limited,
            out.barrier_active,
            part,
            state,
            self.dynamics,
        )

    def _check_placement(self, p: NDArray[np.float64], suspects: NDArray[np.bool_]) -> None:
        """Raise for the first suspect whose steered point is out of its accessible domain."""
        idx = np.flatnonzero(suspects)
        tol = self.world.locate_tolerance
        geoms = np.array([self.world.domains[int(d)].geometry for d in self.access[idx]])
        dist = shapely.distance(geoms, shapely.points(p[idx]))
        out = np.flatnonzero(dist > tol)
        if len(out) == 0:
            return
        i = int(idx[out[0]])
        domain = self.world.domains[int(self.access[i])]
        point = "look-ahead point" if self._unicycle else "position"
        raise PlacementError(
            f"robot {i} ({self.species[i]}) has left its accessible domain {domain.name!r}: its "
            f"{point} ({p[i, 0]:.6g}, {p[i, 1]:.6g}) is {float(dist[out[0]]):.3g} m outside it "
            f"(tolerance {tol:.3g} m); a robot keeps the domain it started in",
            robot=i,
        )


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
    }


def _predictor(
    dynamics: SingleIntegrator | Unicycle, state: NDArray[np.float64], dt: float
) -> Callable[[NDArray[np.float64]], NDArray[np.float64]]:
    """The steered points after one step from ``state`` under a point velocity."""

    def predict(u: NDArray[np.float64]) -> NDArray[np.float64]:
        return dynamics.point(dynamics.step(state, u, dt))

    return predict
