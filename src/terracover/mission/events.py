"""Events to service: the ``events`` section of a scenario and its Poisson arrivals.

The paper's motivation is servicing events: something happens at a point ``q`` drawn from the
density ``phi``, and a robot that can reach ``q`` should get there fast. :class:`EventsConfig`
declares the section once (see :mod:`terracover.settings`); :func:`draw_arrivals` draws the
arrival times (a Poisson process of rate ``rate``) and points (from ``phi``, or the section's own
density) from the declared seed, the same draws for the same seed on every machine.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from terracover.errors import ArgumentError
from terracover.settings import setting, validate
from terracover.world.arena import Arena
from terracover.world.density import Density

__all__ = ["DISPATCH_RULES", "MAX_EVENTS", "EventsConfig", "draw_arrivals"]

#: How a robot is chosen for an event (see :class:`EventsConfig`).
DISPATCH_RULES: tuple[str, ...] = ("owner", "nearest")
#: Most events one run may draw (a larger ``rate * duration`` is refused as a mistake).
MAX_EVENTS = 100_000
#: Raster cells along the arena's longer side used to bound the density for rejection sampling.
_BOUND_CELLS = 256
#: Proposals per batch of the rejection sampler.
_BATCH = 1024


@dataclass(frozen=True)
class EventsConfig:
    """The ``events`` section: arrivals, service radius and dispatch rule.

    Events arrive as a Poisson process of ``rate`` per second, at points drawn from ``density``
    (``None``: the scenario's ``phi``) restricted to the arena, from ``seed``. Each goes to one
    robot that can reach it: with ``dispatch: owner`` the robot whose cell holds the event point
    (among the robots whose accessible domain holds it; where no cell does, as with the paper's
    cells, the nearest such robot by travel distance); with ``nearest`` the capable robot with
    the shortest path to it. A robot serves its events one at a time, in order of arrival; it
    leaves coverage, follows the shortest path inside its accessible domain through the same
    safety filter, counts as having served the event once within ``radius`` of it (or of the
    nearest point the filter lets it reach), stays ``service_time`` and returns to coverage.
    An event no robot can reach (on water, with no turtle) is counted unreachable.

    Examples
    --------
    >>> EventsConfig(rate=0.5, seed=3).enabled, EventsConfig().enabled
    (True, False)
    >>> try:
    ...     EventsConfig(dispatch="closest")
    ... except ArgumentError as exc:
    ...     print(exc)
    EventsConfig.dispatch: expected one of owner, nearest, found 'closest'
    """

    rate: float = setting(
        0.0,
        "Poisson arrival rate of events (0: no events).",
        unit="1/s",
        minimum=0.0,
        maximum=1000.0,
        alias="event_rate",
    )
    seed: int = setting(
        0, "Seed of the arrivals (their times and points).", minimum=0, maximum=1_000_000
    )
    radius: float = setting(
        0.05,
        "An event is served once its robot is this close to it (or to the nearest point of the "
        "robot's domain, kept clear of the barrier, where the event lies closer to the edge).",
        unit="m",
        positive=True,
        maximum=10.0,
        alias="service_radius",
    )
    dispatch: str = setting(
        "owner",
        "'owner': the robot whose cell holds the event point, among the robots whose accessible "
        "domain holds it; 'nearest': the capable robot with the shortest path to it.",
        choices=DISPATCH_RULES,
        alias="dispatch",
    )
    service_time: float = setting(
        0.0,
        "Time a robot stays at an event to service it before it returns to coverage.",
        unit="s",
        minimum=0.0,
        maximum=1e6,
    )
    density: Density | None = setting(
        None,
        "The density events are drawn from (default: the scenario's density phi).",
        kind="variant",
        ref="density",
        base=Density,
        choices=("gaussian", "mixture", "uniform"),
    )

    def __post_init__(self) -> None:
        validate(self)

    @property
    def enabled(self) -> bool:
        """Whether events arrive on their own (``rate > 0``)."""
        return self.rate > 0.0


def draw_arrivals(
    config: EventsConfig, density: Density, arena: Arena, duration: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The events of a run of ``duration`` seconds: arrival times ``(m,)`` and points ``(m, 2)``.

    Times are a Poisson process of rate ``config.rate`` on ``[0, duration)`` (exponential gaps);
    the point of an event arriving at ``t`` is drawn from ``phi(t)``, the density of that time
    (``config.density``, else ``density``, at ``t``: a density that moves,
    :class:`~terracover.world.motion.MovingDensity`, gives its events where it is when they
    arrive), restricted to the arena, by rejection from uniform proposals: a proposal ``q`` is
    kept with probability ``phi(q) / M``, ``M`` 1.25 times the largest value of ``phi`` on a
    256-cell raster of the arena and at the density's own mean where it has one (an upper
    bound: a Gaussian of standard deviation ``s`` changes by less than a factor
    ``exp(-d^2 / 2 s^2)`` over ``d``; the smallest ``s`` a scenario allows is 1e-3 of the
    arena's side, where a raster of 256 cells would not bound it, so the mean is probed too).
    The accepted points of a batch of proposals serve the next events while the density stays
    the same object (a static one always; a moving one before its first and after its last
    waypoint); when it changes, the rest of the batch is dropped and ``M`` is computed anew.
    So every point is an exact draw from its own time's density. Times and points come from
    two generators spawned from ``config.seed``, the points' proposals in fixed batches: the
    same seed gives the same events, and a longer run the same events first (its draws extend
    a shorter run's).

    Raises
    ------
    ArgumentError
        ``duration`` negative or not finite, or more than :data:`MAX_EVENTS` events expected.

    Examples
    --------
    >>> from terracover.world.density import Uniform
    >>> box = Arena(0.0, 2.0, 0.0, 1.0)
    >>> t, q = draw_arrivals(EventsConfig(rate=2.0, seed=1), Uniform(), box, 10.0)
    >>> len(t) == len(q), bool(np.all(np.diff(t) > 0)), bool(t.max() < 10.0)
    (True, True, True)
    >>> bool(np.all((q[:, 0] >= 0) & (q[:, 0] <= 2) & (q[:, 1] >= 0) & (q[:, 1] <= 1)))
    True
    >>> t2, q2 = draw_arrivals(EventsConfig(rate=2.0, seed=1), Uniform(), box, 20.0)
    >>> np.array_equal(t, t2[: len(t)]), np.array_equal(q, q2[: len(q)])
    (True, True)
    """
    if not (isinstance(duration, int | float) and math.isfinite(duration) and duration >= 0):
        raise ArgumentError(f"duration must be a finite number >= 0 (s), got {duration!r}")
    if config.rate * duration > MAX_EVENTS / 2:
        raise ArgumentError(
            f"events.rate {config.rate:g}/s over {duration:g} s expects more than "
            f"{MAX_EVENTS // 2} events; expected fewer"
        )
    clock, place = (np.random.default_rng(s) for s in np.random.SeedSequence(config.seed).spawn(2))
    times: list[float] = []
    t = 0.0
    if config.rate > 0:
        while True:
            t += float(clock.exponential(1.0 / config.rate))
            if t >= duration:
                break
            times.append(t)
    phi = config.density if config.density is not None else density
    return np.array(times, dtype=float), _sample(phi, arena, times, place)


def _sample(
    phi: Density, arena: Arena, times: list[float], rng: np.random.Generator
) -> NDArray[np.float64]:
    """A point per arrival time, from ``phi`` at that time restricted to ``arena`` (see above)."""
    out = np.empty((len(times), 2))
    low = np.array([arena.xmin, arena.ymin])
    size = np.array([arena.width, arena.height])
    current: Density | None = None
    bound = 0.0
    queue = np.empty((0, 2))
    for i, t in enumerate(times):
        now = phi.at(t)
        if now is not current:  # another density: a new bound, and the old draws are not its
            current, bound, queue = now, _bound(now, low, size), np.empty((0, 2))
        while not len(queue):  # fixed batches: the first points do not depend on the count
            q = low + size * rng.random((_BATCH, 2))
            queue = q[rng.random(len(q)) * bound < now(q)]
        out[i], queue = queue[0], queue[1:]
    return out


def _bound(phi: Density, low: NDArray[np.float64], size: NDArray[np.float64]) -> float:
    """``M``: 1.25 times the largest value of ``phi`` on a raster of the box and at its mean."""
    cells = np.maximum(2, np.ceil(_BOUND_CELLS * size / size.max())).astype(int)
    gx, gy = (np.linspace(low[k], low[k] + size[k], cells[k] + 1) for k in range(2))
    probe = np.column_stack([a.ravel() for a in np.meshgrid(gx, gy)])
    mean = getattr(phi, "mean", None)
    if mean is not None:
        probe = np.vstack([probe, np.clip(np.asarray(mean, float).reshape(1, 2), low, low + size)])
    return 1.25 * float(np.max(phi(probe)))
