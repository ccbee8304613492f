"""The closed loop: the Controller, a recorder, one step of the dynamics; pure, no I/O."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from terracover.control.controller import Controller
from terracover.control.filter import FilterConfig
from terracover.dynamics import SingleIntegrator, Unicycle
from terracover.errors import ArgumentError, PlacementError
from terracover.partition import DEFINITIONS, Partition, make_partitioner
from terracover.partition.base import BACKENDS
from terracover.partition.grid import DEFAULT_SHAPE
from terracover.settings import SettingError, setting, validate
from terracover.world.arena import as_points
from terracover.world.world import World

if TYPE_CHECKING:
    from terracover.scenario.model import Scenario

__all__ = ["Result", "SimulationConfig", "simulate", "simulate_world"]


#: Most steps a run may take, and most raster cells of the grid backend (larger values are
#: refused as mistakes).
MAX_STEPS = 1_000_000
MAX_GRID_CELLS = 25_000_000
#: Smallest ``max_edge``, relative to the arena's longer side (checked where the arena is known).
MIN_MAX_EDGE_RATIO = 1e-4


@dataclass(frozen=True)
class SimulationConfig:
    """How to run: step, length, stopping rule, and which partition drives the robots.

    The ``simulation`` section of a scenario; each field declares its setting once (see
    :mod:`terracover.settings`). ``grid_shape`` is the raster of the ``grid`` backend;
    ``max_edge`` and ``order`` the boundary quadrature of the ``exact`` backend (see
    ``polygon_moments``).

    Examples
    --------
    >>> SimulationConfig(dt=0.05, definition="paper").definition
    'paper'
    """

    dt: float = setting(0.033, "Time step.", unit="s", positive=True, alias="dt")
    steps: int = setting(
        1000, "Most steps to run.", unit="steps", minimum=0, maximum=MAX_STEPS, alias="steps"
    )
    tolerance: float = setting(
        1e-3,
        "Converged when every robot is this close to its cell's centroid.",
        unit="m",
        minimum=0.0,
        alias="tolerance",
    )
    definition: str = setting(
        "capable",
        "Cell definition that drives the robots.",
        name="partition",
        choices=DEFINITIONS,
        alias="partition",
    )
    backend: str = setting(
        "exact", "Geometry backend of the partition.", choices=BACKENDS, alias="backend"
    )
    record_both: bool = setting(True, "Also record the other cell definition's cost.")
    grid_shape: tuple[int, int] = setting(
        DEFAULT_SHAPE,
        f"Raster cells [nx, ny] of the grid backend (at most {MAX_GRID_CELLS} in all).",
        kind="shape",
        name="grid",
        unit="cells",
        minimum=1,
        maximum=100_000,
    )
    max_edge: float | None = setting(
        None,
        "Longest sub-edge of the exact backend's boundary quadrature (default: automatic, "
        "from the density's length scale); at least "
        f"{MIN_MAX_EDGE_RATIO:g} times the arena's longer side.",
        kind="number",
        unit="m",
        positive=True,
    )
    order: int = setting(
        4, "Gauss-Legendre points per sub-edge of the exact backend.", minimum=1, maximum=64
    )

    def __post_init__(self) -> None:
        validate(self)
        nx, ny = self.grid_shape
        if nx * ny > MAX_GRID_CELLS:
            raise SettingError(
                SimulationConfig,
                "grid_shape",
                f"expected at most {MAX_GRID_CELLS} cells, found {nx * ny}",
            )

    def partition_options(self) -> dict[str, object]:
        """The partition backends' options (each backend takes its own)."""
        return {"shape": self.grid_shape, "max_edge": self.max_edge, "order": self.order}


@dataclass(frozen=True, eq=False)
class Result:
    """A run, as arrays over time (``T`` steps run, ``T + 1`` samples).

    Attributes
    ----------
    times : (T+1,)            positions : (T+1, n, 2) steered points (the robots, or the
    unicycles' look-ahead points)       poses : (T+1, n, 3) unicycle poses, else None
    h : (T+1, n) smallest barrier value
    u, nominal : (T, n, 2)    intervened, fallback, corrected : (T, n) bool
    speed_limited, barrier_active : (T, n) bool: of the intervened robot-steps, those where the
    filter's speed limit, and those where a barrier row, was active at its QP's solution
    cost, robot_cost, unassigned : dict by cell definition of (T+1,), (T+1, n), (T+1,)
    initial, final : the driving partition at the first and last sample
    dynamics : SingleIntegrator or Unicycle
    """

    world: World
    species: tuple[str, ...]
    access: NDArray[np.intp]
    config: SimulationConfig
    filter_config: FilterConfig
    times: NDArray[np.float64]
    positions: NDArray[np.float64]
    u: NDArray[np.float64]
    nominal: NDArray[np.float64]
    h: NDArray[np.float64]
    intervened: NDArray[np.bool_]
    fallback: NDArray[np.bool_]
    corrected: NDArray[np.bool_]
    speed_limited: NDArray[np.bool_]
    barrier_active: NDArray[np.bool_]
    cost: dict[str, NDArray[np.float64]]
    robot_cost: dict[str, NDArray[np.float64]]
    unassigned: dict[str, NDArray[np.float64]]
    converged: bool
    initial: Partition
    final: Partition
    dynamics: SingleIntegrator | Unicycle = field(default_factory=SingleIntegrator)
    poses: NDArray[np.float64] | None = None

    @property
    def n(self) -> int:
        return self.positions.shape[1]

    @property
    def steps(self) -> int:
        return len(self.u)

    @property
    def definition(self) -> str:
        return self.config.definition

    @property
    def final_cost(self) -> float:
        return float(self.cost[self.config.definition][-1])


def simulate(
    scenario: Scenario,
    *,
    progress: Callable[[int, int], None] | None = None,
    **overrides: Any,
) -> Result:
    """Run a scenario exactly as ``terracover run`` does: the front door of the simulator.

    ``overrides`` change settings by alias or path before the run (``steps=100``,
    ``partition="paper"``, ``**{"filter.speed_limit": 0.1}``; see
    :meth:`Scenario.with_settings <terracover.scenario.Scenario.with_settings>`). The team's
    start poses, gains, headings, filter, dynamics and partition are the scenario's.
    ``progress(step, steps)`` is called after each step.

    Raises
    ------
    ArgumentError
        An unknown setting or a value it refuses.
    ScenarioError
        A start the scenario's world refuses, located at the robot's entry in the file.

    Examples
    --------
    >>> import terracover as tc
    >>> tc.simulate(tc.load_scenario("paper-exp2"), steps=5).steps
    5
    """
    from terracover.scenario.model import Scenario

    if not isinstance(scenario, Scenario):
        raise ArgumentError(
            f"simulate takes a Scenario (terracover.load_scenario), got "
            f"{type(scenario).__name__}; for a world and a team, call simulate_world"
        )
    sc = scenario.with_settings(overrides)
    sc.locate_team()  # errors name the robot's line in the scenario file
    try:
        ctrl = Controller(sc)
    except PlacementError as exc:  # e.g. a start inside a unicycle's margin
        raise sc.robot_error(exc) from None
    return _run(ctrl, sc.simulation, progress)


def simulate_world(
    world: World,
    species: Sequence[str],
    positions: ArrayLike,
    *,
    gain: ArrayLike = 1.0,
    config: SimulationConfig | None = None,
    filter_config: FilterConfig | None = None,
    dynamics: SingleIntegrator | Unicycle | None = None,
    headings: ArrayLike | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Result:
    """Run the safe coverage controller (paper, eq. 4) of a team in a world, from ``positions``.

    The core of :func:`simulate`, for a world and a team built in Python. Each step is one call
    of the online :class:`~terracover.control.Controller` (partition by ``definition``,
    ``u_hat = -k (p - c)`` (eq. 3), the safety filter (eq. 4)), the sample recorded, and one
    step of the dynamics under the command's velocity: what is simulated is what a lab's loop
    runs. It stops after ``config.steps`` steps or once every robot is within
    ``config.tolerance`` of its centroid. The accessible domains are located once, at the
    start: the barriers keep every robot in its own (a robot found outside it raises
    :class:`~terracover.errors.PlacementError`).

    With :class:`~terracover.dynamics.Unicycle` dynamics, ``positions`` are the robots' centres
    and ``headings`` their angles (default 0); the controller steers the look-ahead points, and
    the filter keeps them at least ``lookahead + body_radius`` inside their domains and the
    walls (the larger of that and ``filter_config.margin``), so the whole body stays on its
    terrain.
    """
    config = config if config is not None else SimulationConfig()
    dynamics = dynamics if dynamics is not None else SingleIntegrator()
    centres = as_points(positions, "positions").copy()
    if isinstance(dynamics, Unicycle):
        theta = np.zeros(len(centres)) if headings is None else np.asarray(headings, float)
        if theta.shape != (len(centres),) or not np.all(np.isfinite(theta)):
            raise ArgumentError(f"headings must be {len(centres)} finite angles (rad)")
        state = np.column_stack([centres, theta])
    else:
        state = centres
    ctrl = Controller(
        world,
        species,
        state,
        gain=gain,
        filter_config=filter_config,
        dynamics=dynamics,
        dt=config.dt,
        definition=config.definition,
        backend=config.backend,
        partition_options=config.partition_options(),
    )
    return _run(ctrl, config, progress)


def _run(
    ctrl: Controller, config: SimulationConfig, progress: Callable[[int, int], None] | None
) -> Result:
    """The loop: the controller's command, the record, one step of the dynamics."""
    world, species, dynamics = ctrl.world, ctrl.species, ctrl.dynamics
    unicycle = isinstance(dynamics, Unicycle)
    state = ctrl.start
    others = [d for d in DEFINITIONS if d != config.definition] if config.record_both else []
    watch = {
        d: make_partitioner(world, config.backend, d, **config.partition_options()) for d in others
    }

    traj: list[NDArray[np.float64]] = []
    hs: list[NDArray[np.float64]] = []
    us: list[NDArray[np.float64]] = []
    nominals: list[NDArray[np.float64]] = []
    poses: list[NDArray[np.float64]] = []
    flags: dict[str, list[NDArray[np.bool_]]] = {
        k: [] for k in ("intervened", "fallback", "corrected", "speed_limited", "barrier_active")
    }
    cost: dict[str, list[float]] = {d: [] for d in [config.definition, *others]}
    robot_cost: dict[str, list[NDArray[np.float64]]] = {d: [] for d in cost}
    unassigned: dict[str, list[float]] = {d: [] for d in cost}
    initial: Partition | None = None
    for step in range(config.steps + 1):
        cmd = ctrl.step(state)
        p, part = cmd.positions, cmd.partition
        initial = initial if initial is not None else part
        traj.append(p)
        hs.append(cmd.h)
        if unicycle:
            poses.append(state)
        for d, pt in [
            (config.definition, part),
            *((d, w(p, ctrl.access)) for d, w in watch.items()),
        ]:
            cost[d].append(pt.total_cost)
            robot_cost[d].append(pt.cost)
            unassigned[d].append(pt.unassigned_mass)
        converged = len(p) == 0 or bool(
            np.max(np.linalg.norm(p - part.centroid, axis=1)) < config.tolerance
        )
        if converged or step == config.steps:
            break  # the last sample: its command is not applied
        us.append(cmd.velocity)
        nominals.append(cmd.nominal)
        flags["intervened"].append(cmd.intervened)
        flags["fallback"].append(cmd.fallback)
        flags["corrected"].append(cmd.corrected)
        flags["speed_limited"].append(cmd.speed_limited)
        flags["barrier_active"].append(cmd.barrier_active)
        state = dynamics.step(state, cmd.velocity, config.dt)
        if progress is not None:
            progress(step + 1, config.steps)
    n = len(p)

    def stack(rows: list[NDArray[np.float64]], shape: tuple[int, ...]) -> NDArray[np.float64]:
        return np.array(rows) if rows else np.zeros((0, *shape))

    steps_run = len(us)
    return Result(
        world=world,
        species=species,
        access=ctrl.access,
        config=config,
        filter_config=ctrl.filter_config,
        times=config.dt * np.arange(steps_run + 1, dtype=float),
        positions=np.array(traj),
        u=stack(us, (n, 2)),
        nominal=stack(nominals, (n, 2)),
        h=np.array(hs),
        intervened=stack(flags["intervened"], (n,)).astype(bool),  # type: ignore[arg-type]
        fallback=stack(flags["fallback"], (n,)).astype(bool),  # type: ignore[arg-type]
        corrected=stack(flags["corrected"], (n,)).astype(bool),  # type: ignore[arg-type]
        speed_limited=stack(flags["speed_limited"], (n,)).astype(bool),  # type: ignore[arg-type]
        barrier_active=stack(flags["barrier_active"], (n,)).astype(bool),  # type: ignore[arg-type]
        cost={d: np.array(v) for d, v in cost.items()},
        robot_cost={d: np.array(v) for d, v in robot_cost.items()},
        unassigned={d: np.array(v) for d, v in unassigned.items()},
        converged=converged,
        initial=initial if initial is not None else part,
        final=part,
        dynamics=dynamics,
        poses=np.array(poses) if unicycle else None,
    )
