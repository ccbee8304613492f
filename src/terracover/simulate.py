"""The closed loop: the Controller, recorders, one step of the dynamics; pure, no I/O.

Each sample of a run is handed, as a :class:`Sample`, to the run's recorders
(:class:`Recorder`): :class:`History` keeps the samples in memory and makes the
:class:`Result`; others, outside this module, stream them to files as the run goes (see
:mod:`terracover.io.trajectory`), so that a long run of a large team needs no whole history in
memory. :func:`replay` feeds a finished :class:`Result` to recorders, as the loop would have.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from terracover.control.controller import Controller
from terracover.control.filter import FilterConfig
from terracover.dynamics import SingleIntegrator, Unicycle
from terracover.errors import ArgumentError, PlacementError
from terracover.mission.dispatch import EventLog
from terracover.mission.events import EventsConfig, draw_arrivals
from terracover.partition import DEFINITIONS, Partition, Partitioner, make_partitioner
from terracover.partition.base import BACKENDS
from terracover.partition.grid import DEFAULT_SHAPE
from terracover.settings import SettingError, setting, validate
from terracover.world.arena import as_points
from terracover.world.world import World

if TYPE_CHECKING:
    from terracover.mission.run import MissionRun
    from terracover.mission.schedule import MissionConfig
    from terracover.scenario.model import Scenario

__all__ = [
    "History",
    "Recorder",
    "Result",
    "RunEnd",
    "RunInfo",
    "Sample",
    "SimulationConfig",
    "replay",
    "simulate",
    "simulate_to",
    "simulate_world",
]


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
    ``polygon_moments``). ``record_both`` and ``other_every`` say at which samples the other
    cell definition's cost is recorded (:meth:`records_other`): by default every 10th, and
    always the first and the last.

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
    record_both: bool = setting(
        True,
        "Also record the other cell definition's cost, every `other_every` samples; false: only "
        "at the first and last sample (always recorded, for the summary).",
    )
    other_every: int = setting(
        10,
        "Samples between recordings of the other cell definition's cost (with `record_both`; "
        "1: every sample). The first and last samples are always recorded.",
        unit="samples",
        minimum=1,
        maximum=MAX_STEPS,
    )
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

    def records_other(self, sample: int, last: bool) -> bool:
        """Whether the other cell definitions' cost is recorded at ``sample``.

        Always at the first and the last sample; between them every ``other_every``-th sample
        with ``record_both``, none without.

        Examples
        --------
        >>> cfg = SimulationConfig(other_every=10)
        >>> [k for k in range(25) if cfg.records_other(k, last=k == 24)]
        [0, 10, 20, 24]
        >>> SimulationConfig(record_both=False).records_other(10, last=False)
        False
        """
        return sample == 0 or last or (self.record_both and sample % self.other_every == 0)


@dataclass(frozen=True, eq=False)
class Result:
    """A run, as arrays over time (``T`` steps run, ``T + 1`` samples).

    A result of :func:`simulate` holds every sample; one kept within a budget (``keep``) holds
    every ``s``-th sample and the last: ``samples`` says which (the rows of the per-sample
    arrays), and ``steps`` is the run's own count either way.

    Attributes
    ----------
    samples : (S,) sample numbers of the rows held (``arange(T + 1)`` for a whole run)
    times : (S,)              positions : (S, n, 2) steered points (the robots, or the
    unicycles' look-ahead points)       poses : (S, n, 3) unicycle poses, else None
    h : (S, n) smallest barrier value
    u, nominal : (S-1, n, 2)  the commands applied at every sample held but the last
    intervened, fallback, corrected : (S-1, n) bool
    speed_limited, barrier_active : (S-1, n) bool: of the intervened robot-steps, those where the
    filter's speed limit, and those where a barrier row, was active at its QP's solution
    cost, robot_cost, unassigned : dict by cell definition of (C,), (C, n), (C,): the values at
    the samples ``cost_samples[d]`` (C of them): every sample held for the driving definition;
    for the other, the samples its cost was recorded at (``SimulationConfig.other_every``,
    always the first and the last)
    cost_samples : dict by cell definition of (C,) sample numbers (see :meth:`cost_times`)
    initial, final : the driving partition at the first and last sample
    dynamics : SingleIntegrator or Unicycle
    status : (S, n) int8 or None
        A run with a ``schedule``: each robot's status per sample held (codes of
        :data:`terracover.mission.run.STATUS`: pending, active, failed); ``None`` otherwise.
        The roster is the team and then the joining robots (see :mod:`terracover.mission.run`).
    mission : MissionConfig or None
        The mission's metrics settings, for a run with a schedule or a moving density.
    events : EventLog or None: the run's events and what became of each (``None``: the run had
    none; see :mod:`terracover.mission`)
    """

    world: World
    species: tuple[str, ...]
    access: NDArray[np.intp]
    config: SimulationConfig
    filter_config: FilterConfig
    samples: NDArray[np.intp]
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
    cost_samples: dict[str, NDArray[np.intp]]
    converged: bool
    initial: Partition
    final: Partition
    dynamics: SingleIntegrator | Unicycle = field(default_factory=SingleIntegrator)
    poses: NDArray[np.float64] | None = None
    status: NDArray[np.int8] | None = None
    mission: MissionConfig | None = None
    events: EventLog | None = None

    @property
    def n(self) -> int:
        return self.positions.shape[1]

    @property
    def steps(self) -> int:
        """Steps run (``T``): the last sample's number."""
        return int(self.samples[-1])

    @property
    def complete(self) -> bool:
        """Whether every sample of the run is held (not only every ``s``-th)."""
        return len(self.samples) == self.steps + 1

    @property
    def definition(self) -> str:
        return self.config.definition

    @property
    def final_cost(self) -> float:
        return float(self.cost[self.config.definition][-1])

    def cost_times(self, definition: str) -> NDArray[np.float64]:
        """Times (s) of the samples at which ``cost[definition]`` was recorded."""
        return self.config.dt * self.cost_samples[definition].astype(float)


@dataclass(frozen=True, eq=False)
class RunInfo:
    """What recorders are told before the first sample (:meth:`Recorder.begin`).

    ``definitions`` are the cell definitions whose cost is recorded, the driving one first;
    the others' only at the samples ``config.records_other`` says. ``samples`` are the sample
    numbers that will be recorded when known beforehand (a :func:`replay`); for a live run
    ``None``: ``0, 1, ...`` up to ``config.steps`` (fewer if the run converges), see
    :attr:`planned`.
    """

    world: World
    species: tuple[str, ...]
    access: NDArray[np.intp]
    config: SimulationConfig
    filter_config: FilterConfig
    dynamics: SingleIntegrator | Unicycle
    definitions: tuple[str, ...]
    samples: NDArray[np.intp] | None = None
    #: The settings of a mission's metrics, for a run with a schedule or a moving density
    #: (its samples then carry each robot's status, :attr:`Sample.status`); else ``None``.
    mission: MissionConfig | None = None

    @property
    def status(self) -> bool:
        """Whether the samples carry each robot's status."""
        return self.mission is not None

    @classmethod
    def of(cls, result: Result) -> RunInfo:
        """What a finished run's recorders were told: its team, settings and samples."""
        definitions = (result.definition, *(d for d in result.cost if d != result.definition))
        return cls(
            world=result.world,
            species=result.species,
            access=result.access,
            config=result.config,
            filter_config=result.filter_config,
            dynamics=result.dynamics,
            definitions=definitions,
            samples=result.samples,
            mission=result.mission,
        )

    @property
    def n(self) -> int:
        return len(self.species)

    @property
    def unicycle(self) -> bool:
        return isinstance(self.dynamics, Unicycle)

    @property
    def planned(self) -> NDArray[np.intp]:
        """The sample numbers a recorder should plan for (the most there can be)."""
        if self.samples is not None:
            return self.samples
        return np.arange(self.config.steps + 1, dtype=np.intp)


@dataclass(frozen=True, eq=False)
class Sample:
    """One sample of a run, as recorders receive it (:meth:`Recorder.record`).

    The arrays are the loop's own and are not changed afterwards: a recorder may keep them
    (as :class:`History` does) or copy what it needs. ``u``, ``nominal`` and the filter's
    flags are ``None`` at the last sample (its command is not applied). ``cost``,
    ``robot_cost`` and ``unassigned`` hold the definitions recorded at this sample (the
    driving one always). ``partition`` is the driving partition: always in a live run; in a
    :func:`replay` only at the first and the last sample. ``status`` is each robot's (see
    :attr:`Result.status`) in a run with a schedule, else ``None``; the partition's rows are
    then the robots with status active.
    """

    index: int
    time: float
    positions: NDArray[np.float64]
    poses: NDArray[np.float64] | None
    h: NDArray[np.float64]
    u: NDArray[np.float64] | None
    nominal: NDArray[np.float64] | None
    intervened: NDArray[np.bool_] | None
    fallback: NDArray[np.bool_] | None
    corrected: NDArray[np.bool_] | None
    speed_limited: NDArray[np.bool_] | None
    barrier_active: NDArray[np.bool_] | None
    cost: dict[str, float]
    robot_cost: dict[str, NDArray[np.float64]]
    unassigned: dict[str, float]
    partition: Partition | None
    last: bool
    status: NDArray[np.int8] | None = None


@dataclass(frozen=True, eq=False)
class RunEnd:
    """What recorders are told after the last sample (:meth:`Recorder.end`).

    ``events`` is the run's :class:`~terracover.mission.EventLog` (``None``: it had none).
    """

    steps: int
    converged: bool
    initial: Partition
    final: Partition
    events: EventLog | None = None


class Recorder:
    """Where the loop's samples go: :meth:`begin`, :meth:`record` per sample, :meth:`end`.

    Subclasses override what they need. :meth:`close` is called last in every case, also when
    the run fails or is interrupted (after ``end`` only if it succeeded): release files there.
    """

    def begin(self, run: RunInfo) -> None:
        """Before the first sample."""

    def record(self, sample: Sample) -> None:
        """One sample, in order."""

    def end(self, run: RunEnd) -> None:
        """After the last sample of a run that succeeded."""

    def close(self) -> None:
        """Last of all, whether the run succeeded or not."""


def _keep_stride(samples: int, n: int, keep: int | None, config: SimulationConfig) -> int:
    """The stride of :class:`History`: within ``keep`` robot-samples, in step with the other
    definition's recordings (a multiple of ``other_every``, or one of its divisors)."""
    if keep is None:
        return 1
    stride = max(1, math.ceil(samples * max(n, 1) / keep))
    every = config.other_every
    if stride == 1 or not config.record_both:
        return stride
    if stride >= every:
        return math.ceil(stride / every) * every
    return min(d for d in range(stride, every + 1) if every % d == 0)


class History(Recorder):
    """Keeps the samples in memory and makes the run's :class:`Result` (:meth:`result`).

    ``keep`` bounds what is kept, in robot-samples (samples times robots): every ``s``-th
    sample and the last are kept, ``s`` the smallest stride that fits ``keep`` for the most
    steps the run may take (rounded to keep in step with ``other_every``). ``None`` keeps
    every sample.
    """

    def __init__(self, keep: int | None = None) -> None:
        if keep is not None and (isinstance(keep, bool) or not isinstance(keep, int) or keep < 1):
            raise ArgumentError(f"keep must be a positive number of robot-samples, got {keep!r}")
        self.keep = keep
        self._result: Result | None = None

    def begin(self, run: RunInfo) -> None:
        self._run = run
        self._stride = _keep_stride(len(run.planned), run.n, self.keep, run.config)
        self._rows: dict[str, list[Any]] = {
            k: []
            for k in (
                "samples", "positions", "poses", "h", "u", "nominal", "intervened", "fallback",
                "corrected", "speed_limited", "barrier_active", "status",
            )
        }  # fmt: skip
        self._cost: dict[str, list[Any]] = {d: [] for d in run.definitions}
        self._robot_cost: dict[str, list[Any]] = {d: [] for d in run.definitions}
        self._unassigned: dict[str, list[Any]] = {d: [] for d in run.definitions}
        self._cost_samples: dict[str, list[int]] = {d: [] for d in run.definitions}

    def record(self, sample: Sample) -> None:
        if not (sample.last or sample.index % self._stride == 0):
            return
        rows = self._rows
        rows["samples"].append(sample.index)
        rows["positions"].append(sample.positions)
        rows["h"].append(sample.h)
        if sample.poses is not None:
            rows["poses"].append(sample.poses)
        if sample.status is not None:
            rows["status"].append(sample.status)
        if not sample.last:
            for k in (
                "u", "nominal", "intervened", "fallback", "corrected", "speed_limited",
                "barrier_active",
            ):  # fmt: skip
                rows[k].append(getattr(sample, k))
        for d, c in sample.cost.items():
            self._cost[d].append(c)
            self._robot_cost[d].append(sample.robot_cost[d])
            self._unassigned[d].append(sample.unassigned[d])
            self._cost_samples[d].append(sample.index)

    def end(self, run: RunEnd) -> None:
        info, rows, n = self._run, self._rows, self._run.n

        def stack(key: str, shape: tuple[int, ...], dtype: Any = float) -> NDArray[Any]:
            return np.array(rows[key], dtype=dtype) if rows[key] else np.zeros((0, *shape), dtype)

        samples = np.array(rows["samples"], dtype=np.intp)
        self._result = Result(
            world=info.world,
            species=info.species,
            access=info.access,
            config=info.config,
            filter_config=info.filter_config,
            samples=samples,
            times=info.config.dt * samples.astype(float),
            positions=stack("positions", (n, 2)),
            u=stack("u", (n, 2)),
            nominal=stack("nominal", (n, 2)),
            h=stack("h", (n,)),
            intervened=stack("intervened", (n,), bool),
            fallback=stack("fallback", (n,), bool),
            corrected=stack("corrected", (n,), bool),
            speed_limited=stack("speed_limited", (n,), bool),
            barrier_active=stack("barrier_active", (n,), bool),
            cost={d: np.array(v, dtype=float) for d, v in self._cost.items()},
            robot_cost={
                d: np.array(v, dtype=float) if v else np.zeros((0, n))
                for d, v in self._robot_cost.items()
            },
            unassigned={d: np.array(v, dtype=float) for d, v in self._unassigned.items()},
            cost_samples={d: np.array(v, dtype=np.intp) for d, v in self._cost_samples.items()},
            converged=run.converged,
            initial=run.initial,
            final=run.final,
            dynamics=info.dynamics,
            poses=stack("poses", (n, 3)) if info.unicycle else None,
            status=stack("status", (n,), np.int8) if rows["status"] else None,
            mission=info.mission,
            events=run.events,
        )

    def result(self) -> Result:
        """The run's :class:`Result` (after the run ended)."""
        if self._result is None:
            raise ArgumentError("History.result: the run has not ended")
        return self._result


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
    ``progress(step, steps)`` is called after each step. The :class:`Result` holds every
    sample; to stream the samples elsewhere as the run goes, see :func:`simulate_to`.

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
    return simulate_to(scenario, (), progress=progress, **overrides)


def simulate_to(
    scenario: Scenario,
    recorders: Sequence[Recorder],
    *,
    progress: Callable[[int, int], None] | None = None,
    keep: int | None = None,
    **overrides: Any,
) -> Result:
    """:func:`simulate`, handing every sample to each of ``recorders`` as the run goes.

    ``recorders`` are :class:`Recorder` objects, e.g.
    :class:`terracover.io.trajectory.TrajectoryWriter`. The returned :class:`Result` holds
    every sample, or with ``keep`` (robot-samples) every ``s``-th within that budget (see
    :class:`History`): ``terracover run`` streams its files through recorders and keeps only
    what its figures need.

    Examples
    --------
    >>> import terracover as tc
    >>> class Count(tc.Recorder):
    ...     samples = 0
    ...     def record(self, sample):
    ...         self.samples += 1
    >>> count = Count()
    >>> tc.simulate_to(tc.load_scenario("paper-exp2"), [count], steps=5, keep=30).samples
    array([0, 2, 4, 5])
    >>> count.samples
    6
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
    return _run(ctrl, sc.simulation, progress, recorders, keep, sc.mission_run(ctrl))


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
    recorders: Sequence[Recorder] = (),
    keep: int | None = None,
    events: EventsConfig | None = None,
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
    terrain. ``recorders`` and ``keep`` are those of :func:`simulate`; ``events`` the events
    to service (see :func:`_run`).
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
        events=events,
    )
    return _run(ctrl, config, progress, recorders, keep)


def _run(
    ctrl: Controller,
    config: SimulationConfig,
    progress: Callable[[int, int], None] | None,
    recorders: Sequence[Recorder] = (),
    keep: int | None = None,
    mission: MissionRun | None = None,
) -> Result:
    """The loop: the controller's command, the record, one step of the dynamics.

    With a ``mission`` its events are applied before the sample they are due at, the
    samples cover its whole roster, and the run does not stop as converged before the last
    event and the end of the density's motion.

    With events (``ctrl.events.rate > 0``) their arrivals on ``[0, steps dt)`` are drawn from
    the declared seed (:func:`~terracover.mission.draw_arrivals`) and given to the controller
    at the first sample at or after each arrival; such a run takes all its steps (events keep
    arriving, so convergence does not end it).
    """
    for r in recorders:
        if not isinstance(r, Recorder):
            raise ArgumentError(f"recorders must be Recorder objects, got {type(r).__name__}")
    world, dynamics = ctrl.world, ctrl.dynamics
    unicycle = isinstance(dynamics, Unicycle)
    state = ctrl.start
    others = [d for d in DEFINITIONS if d != config.definition]
    watch: dict[str, Partitioner] = {}
    watched: tuple[int, int] | None = None  # the team the others were made for
    arrivals = draw_arrivals(ctrl.events, world.density, world.arena, config.steps * config.dt)
    due = 0
    history = History(keep)
    sinks: list[Recorder] = [history, *recorders]
    settled = mission.end if mission is not None else 0.0
    info = RunInfo(
        world=world,
        species=mission.species if mission else ctrl.species,
        access=mission.access if mission else ctrl.access,
        config=config,
        filter_config=ctrl.filter_config,
        dynamics=dynamics,
        definitions=(config.definition, *others),
        mission=None if mission is None else mission.config,
    )
    try:
        for r in sinks:
            r.begin(info)
        initial: Partition | None = None
        for step in range(config.steps + 1):
            time = config.dt * step
            while due < len(arrivals[0]) and arrivals[0][due] <= time:
                ctrl.add_event(arrivals[1][due], float(arrivals[0][due]))
                due += 1
            if mission is not None:
                state = mission.apply(ctrl, state, time)
            cmd = ctrl.step(state, time)
            members = cmd.members
            p, part = cmd.positions[members], cmd.partition
            initial = initial if initial is not None else part
            converged = not ctrl.events.enabled and (
                len(p) == 0
                or bool(np.max(np.linalg.norm(p - part.centroid, axis=1)) < config.tolerance)
            )
            converged = converged and time >= settled
            last = converged or step == config.steps  # the last sample: its command is not applied
            parts = [(config.definition, part)]
            if config.records_other(step, last):
                watch, watched = _watch(ctrl, config, others, watch, watched)
                parts += [(d, w(p, ctrl.access[members])) for d, w in watch.items()]
            rows = mission.spread(ctrl, cmd) if mission is not None else {
                k: getattr(cmd, k)
                for k in (
                    "positions", "poses", "h", "velocity", "nominal", "intervened", "fallback",
                    "corrected", "speed_limited", "barrier_active",
                )
            }  # fmt: skip
            sample = Sample(
                index=step,
                time=time,
                positions=rows["positions"],
                poses=rows["poses"] if unicycle else None,
                h=rows["h"],
                u=None if last else rows["velocity"],
                nominal=None if last else rows["nominal"],
                intervened=None if last else rows["intervened"],
                fallback=None if last else rows["fallback"],
                corrected=None if last else rows["corrected"],
                speed_limited=None if last else rows["speed_limited"],
                barrier_active=None if last else rows["barrier_active"],
                cost={d: pt.total_cost for d, pt in parts},
                robot_cost={
                    d: pt.cost if mission is None else mission.robot_cost(members, pt.cost)
                    for d, pt in parts
                },
                unassigned={d: pt.unassigned_mass for d, pt in parts},
                partition=part,
                last=last,
                status=None if mission is None else mission.status.copy(),
            )
            for r in sinks:
                r.record(sample)
            if last:
                break
            state = dynamics.step(state, cmd.velocity, config.dt)
            if progress is not None:
                progress(step + 1, config.steps)
        end = RunEnd(
            steps=step,
            converged=converged,
            initial=initial if initial is not None else part,
            final=part,
            events=ctrl.dispatcher.log(config.dt * step) if ctrl.events.enabled else None,
        )
        for r in sinks:
            r.end(end)
    finally:
        for r in sinks:
            r.close()
    return history.result()


def _watch(
    ctrl: Controller,
    config: SimulationConfig,
    others: list[str],
    watch: dict[str, Partitioner],
    team: tuple[int, int] | None,
) -> tuple[dict[str, Partitioner], tuple[int, int]]:
    """The partitioners of the other definitions, for the controller's team and density: new
    ones (fresh kinetic state) when the team changed, the density swapped when it moved."""
    now = (ctrl.n, int(ctrl.active.sum()))
    if now != team:
        world, options = ctrl.current_world, config.partition_options()
        return {d: make_partitioner(world, config.backend, d, **options) for d in others}, now
    return {
        d: w if w.world.density is ctrl.density else w.with_density(ctrl.density)
        for d, w in watch.items()
    }, now


def replay(result: Result, recorders: Sequence[Recorder]) -> None:
    """Hand a finished run's samples to ``recorders``, as the loop did while it ran.

    The samples are the rows ``result`` holds (every sample of a :func:`simulate` result);
    the driving partition is given at the first and the last sample only (``Sample.partition``
    is ``None`` between them). So a file written from a :class:`Result` is the one streamed
    during the run.

    Raises
    ------
    ArgumentError
        ``result`` not a Result, or a recorder not a :class:`Recorder`.
    """
    if not isinstance(result, Result):
        raise ArgumentError(f"result must be a Result of simulate(), got {type(result).__name__}")
    for r in recorders:
        if not isinstance(r, Recorder):
            raise ArgumentError(f"recorders must be Recorder objects, got {type(r).__name__}")
    info = RunInfo.of(result)
    rows = {d: {int(k): j for j, k in enumerate(result.cost_samples[d])} for d in info.definitions}
    try:
        for r in recorders:
            r.begin(info)
        count = len(result.samples)
        for j, k in enumerate(result.samples.tolist()):
            last = j == count - 1
            at = {d: rows[d][k] for d in info.definitions if k in rows[d]}
            sample = Sample(
                index=k,
                time=float(result.times[j]),
                positions=result.positions[j],
                poses=None if result.poses is None else result.poses[j],
                h=result.h[j],
                u=None if last else result.u[j],
                nominal=None if last else result.nominal[j],
                intervened=None if last else result.intervened[j],
                fallback=None if last else result.fallback[j],
                corrected=None if last else result.corrected[j],
                speed_limited=None if last else result.speed_limited[j],
                barrier_active=None if last else result.barrier_active[j],
                cost={d: float(result.cost[d][i]) for d, i in at.items()},
                robot_cost={d: result.robot_cost[d][i] for d, i in at.items()},
                unassigned={d: float(result.unassigned[d][i]) for d, i in at.items()},
                partition=result.final if last else result.initial if j == 0 else None,
                last=last,
                status=None if result.status is None else result.status[j],
            )
            for r in recorders:
                r.record(sample)
        end = RunEnd(
            steps=result.steps,
            converged=result.converged,
            initial=result.initial,
            final=result.final,
            events=result.events,
        )
        for r in recorders:
            r.end(end)
    finally:
        for r in recorders:
            r.close()
