"""Which robot serves which event, and the nominal velocity that takes it there.

:class:`Dispatcher` is the mission part of the live :class:`~terracover.control.Controller`:
at each sample it takes the coverage input (eq. 3) and returns the nominal input the safety
filter (eq. 4) then filters. Robots with no event keep the coverage input; a dispatched robot
follows the shortest path inside its accessible domain (:class:`~terracover.mission.paths.
DomainPaths`, re-planned at every sample from where it is), at the filter's speed limit,
is counted as having served the event once within the service radius, holds still for the
service time and returns to coverage (or to its next event). :class:`EventLog` is the record.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from terracover.errors import ArgumentError
from terracover.mission.events import MAX_EVENTS, EventsConfig
from terracover.mission.paths import DomainPaths
from terracover.partition.base import Partition
from terracover.world.world import World

__all__ = ["STATUSES", "Dispatcher", "EventLog", "clearance"]

#: An event's status in the log: served; no robot can reach it; not (yet) served.
STATUSES: tuple[str, ...] = ("served", "unreachable", "pending")


def clearance(margin: float, speed_limit: float, dt: float, tolerance: float) -> float:
    """How far inside its domain a dispatched robot's path keeps (m).

    The filter's ``margin``, plus a band where the barrier condition ``dh/dt >= -alpha(h)``
    would slow a robot heading for the edge: four steps at the speed limit, and at least ten
    times the world's locate tolerance (the polygons are that close to the true boundary).

    Examples
    --------
    >>> round(clearance(0.0, 0.2, 0.033, 1e-4), 4)
    0.0264
    """
    return float(margin) + max(4.0 * speed_limit * dt, 10.0 * tolerance)


@dataclass(frozen=True, eq=False)
class EventLog:
    """The events of a run (``m`` of them) and what became of each.

    Attributes
    ----------
    points : (m, 2) array
        Where each event happened.
    t_arrival, t_served : (m,) arrays
        When it arrived, and when its robot came within the service radius (NaN: not served).
    robot : (m,) int array
        The robot dispatched to it (-1: none).
    status : tuple of str
        ``served``, ``unreachable`` (no robot's accessible domain holds it) or ``pending``.
    straight_m, path_m, travel_m : (m,) arrays
        From where its robot set out: the straight-line distance, the shortest path's length
        inside the robot's domain, and the distance it travelled until it served the event (so
        far, if pending); NaN where no robot set out.
    species : tuple of str
        The team's species (one per robot).
    busy_time : (n,) array
        Seconds each robot spent on events (travelling or servicing).
    duration : float
        The run's length (s).
    origin : (m, 2) array, optional
        Where each event's robot set out (NaN where none did).
    """

    points: NDArray[np.float64]
    t_arrival: NDArray[np.float64]
    t_served: NDArray[np.float64]
    robot: NDArray[np.intp]
    status: tuple[str, ...]
    straight_m: NDArray[np.float64]
    path_m: NDArray[np.float64]
    travel_m: NDArray[np.float64]
    species: tuple[str, ...]
    busy_time: NDArray[np.float64]
    duration: float
    origin: NDArray[np.float64] | None = None

    @property
    def m(self) -> int:
        return len(self.t_arrival)

    @property
    def response(self) -> NDArray[np.float64]:
        """``t_served - t_arrival`` (s), NaN where not served."""
        return self.t_served - self.t_arrival

    def summary(self) -> dict[str, Any]:
        """Response-time statistics, overall and per species of the dispatched robot.

        ``response_s`` holds the mean, median and 95th percentile of the served events'
        response times (``None`` if none was served); ``busy_fraction`` is the share of
        robot-time spent on events.

        Examples
        --------
        >>> log = EventLog(np.zeros((3, 2)), np.array([0.0, 1.0, 2.0]),
        ...     np.array([1.0, 3.0, np.nan]), np.array([0, 1, -1]),
        ...     ("served", "served", "unreachable"), *(np.full(3, 1.0),) * 3,
        ...     ("rabbit", "turtle"), np.array([1.0, 2.0]), 4.0)
        >>> s = log.summary()
        >>> s["served"], s["unreachable"], s["response_s"]["mean"], s["busy_fraction"]
        (2, 1, 1.5, 0.375)
        >>> s["species"]["turtle"]["response_s"]["median"]
        2.0
        """
        species = np.array(self.species, dtype=object)
        status = np.array(self.status, dtype=object)
        out = self._block(np.ones(self.m, dtype=bool), np.ones(len(self.species), dtype=bool))
        out["events"] = self.m
        out["unreachable"] = int(np.sum(status == "unreachable"))
        out["species"] = {}
        for name in dict.fromkeys(self.species):
            mine = np.zeros(self.m, dtype=bool)
            sent = self.robot >= 0
            mine[sent] = species[self.robot[sent]] == name
            out["species"][name] = self._block(mine, species == name)
        return out

    def _block(self, events: NDArray[np.bool_], robots: NDArray[np.bool_]) -> dict[str, Any]:
        status = np.array(self.status, dtype=object)
        served = events & (status == "served")
        r = self.response[served]
        stats = None
        if len(r):
            stats = {
                "mean": float(np.mean(r)),
                "median": float(np.median(r)),
                "p95": float(np.percentile(r, 95)),
            }
        busy = float(np.sum(self.busy_time[robots]))
        total = self.duration * int(np.sum(robots))
        return {
            "served": int(np.sum(served)),
            "pending": int(np.sum(events & (status == "pending"))),
            "response_s": stats,
            "path_m_mean": float(np.mean(self.path_m[served])) if len(r) else None,
            "straight_m_mean": float(np.mean(self.straight_m[served])) if len(r) else None,
            "busy_fraction": busy / total if total > 0 else 0.0,
        }


class Dispatcher:
    """Events of one team: dispatch, shortest paths and the nominal input, sample by sample.

    Parameters
    ----------
    world : World
    species : sequence of str
        Each robot's species.
    access : (n,) int array
        Each robot's accessible domain (``Controller.access``).
    config : EventsConfig
        The service radius, dispatch rule and service time (``rate`` and ``seed`` are the
        simulator's: it draws the arrivals and :meth:`add` s them).
    clearance : float
        How far inside its domain a path keeps (m; see :func:`clearance`).
    speed : float
        The nominal speed along a path (m/s): the filter's speed limit.
    dt : float
        The sampling step (s).

    Examples
    --------
    One robot on a uniform square, one event 0.5 m away: served within one step of 0.5 / 0.2 s.

    >>> from terracover import Arena, Species, TerrainSpec, Uniform, build_world
    >>> world = build_world([TerrainSpec("ground", rest=True)], [Species("r", ("ground",))],
    ...                     Uniform(1.0), Arena(0.0, 2.0, 0.0, 2.0))
    >>> d = Dispatcher(world, ["r"], np.array([0]), EventsConfig(radius=0.01), 0.05, 0.2, 0.01)
    >>> d.add([1.5, 1.0], 0.0)
    0
    >>> p = np.array([[1.0, 1.0]])
    >>> for k in range(400):
    ...     u, busy = d.steer(p, np.zeros((1, 2)), None, 0.01 * k)
    ...     p = p + 0.01 * u
    >>> log = d.log(4.0)
    >>> log.status, bool(abs(log.response[0] - (0.5 - 0.01) / 0.2) <= 0.01)
    (('served',), True)
    """

    def __init__(
        self,
        world: World,
        species: Sequence[str],
        access: NDArray[np.intp],
        config: EventsConfig,
        clearance: float,
        speed: float,
        dt: float,
    ) -> None:
        if not isinstance(config, EventsConfig):
            raise ArgumentError(f"events must be an EventsConfig, got {config!r}")
        self.world = world
        self.species = tuple(species)
        self.access = np.asarray(access, dtype=np.intp)
        self.config = config
        self.clearance = float(clearance)
        self.speed = float(speed)
        self.dt = float(dt)
        n = len(self.species)
        self._paths: dict[int, DomainPaths] = {}
        # Per event.
        self._points: list[NDArray[np.float64]] = []
        self._arrival: list[float] = []
        self._served: list[float] = []
        self._robot: list[int] = []
        self._status: list[str] = []
        self._capable: list[NDArray[np.intp]] = []
        self._goal: list[NDArray[np.float64] | None] = []
        self._straight: list[float] = []
        self._path: list[float] = []
        self._travel: list[float] = []
        self._origin: list[NDArray[np.float64]] = []
        self._new: deque[int] = deque()
        # Per robot.
        self._queue: list[deque[int]] = [deque() for _ in range(n)]
        self._current = np.full(n, -1, dtype=np.intp)
        self._hold = np.full(n, -np.inf)  # servicing until then
        self._last = np.zeros((n, 2))
        self._busy = np.zeros(n)
        self._working = np.ones(n, dtype=bool)  # False: failed (never dispatched again)
        self._rows: NDArray[np.intp] | None = None  # the partition's robots (None: all)

    @property
    def active(self) -> bool:
        """Whether any event is waiting or being served."""
        return bool(self._new) or bool(np.any(self._current >= 0))

    def paths(self, domain: int) -> DomainPaths:
        """The shortest paths of accessible domain ``domain`` (built on first use)."""
        if domain not in self._paths:
            geom = self.world.domains[domain].geometry
            self._paths[domain] = DomainPaths(geom, self.clearance)
        return self._paths[domain]

    def add(self, point: ArrayLike, time: float) -> int:
        """Record an event at ``point`` ``(2,)`` arriving at ``time`` (s); returns its number.

        It is dispatched at the next :meth:`steer`. An event that no robot's accessible domain
        holds is recorded as unreachable and never dispatched.

        Raises
        ------
        ArgumentError
            ``point`` not two finite numbers inside the arena, ``time`` not finite, or more
            than :data:`~terracover.mission.events.MAX_EVENTS` events.
        """
        q = np.asarray(point, dtype=float).reshape(-1)
        a = self.world.arena
        if q.shape != (2,) or not np.all(np.isfinite(q)):
            raise ArgumentError(f"an event's point must be two finite numbers, got {point!r}")
        if not (a.xmin <= q[0] <= a.xmax and a.ymin <= q[1] <= a.ymax):
            raise ArgumentError(
                f"event at ({q[0]:.6g}, {q[1]:.6g}) is outside the arena [{a.xmin:g}, "
                f"{a.xmax:g}] x [{a.ymin:g}, {a.ymax:g}]"
            )
        if not np.isfinite(time):
            raise ArgumentError(f"an event's time must be finite, got {time!r}")
        if len(self._arrival) >= MAX_EVENTS:
            raise ArgumentError(f"at most {MAX_EVENTS} events")
        domains = np.unique(self.access)
        geoms = [self.world.domains[int(d)].geometry for d in domains]
        near = shapely.distance(np.array(geoms), shapely.Point(q)) <= self.world.locate_tolerance
        capable = np.flatnonzero(np.isin(self.access, domains[near]) & self._working)
        e = len(self._arrival)
        self._points.append(q)
        self._arrival.append(float(time))
        self._served.append(np.nan)
        self._robot.append(-1)
        self._status.append("pending" if len(capable) else "unreachable")
        self._capable.append(capable)
        self._goal.append(None)
        self._straight.append(np.nan)
        self._path.append(np.nan)
        self._travel.append(np.nan)
        self._origin.append(np.full(2, np.nan))
        if len(capable):
            self._new.append(e)
        return e

    def steer(
        self,
        p: NDArray[np.float64],
        nominal: NDArray[np.float64],
        partition: Partition | None,
        time: float,
        rows: NDArray[np.intp] | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """The nominal input at the steered points ``p`` and which robots are on an event.

        ``nominal`` is the coverage input (returned unchanged for robots with no event);
        ``partition`` the partition it came from (the ``owner`` rule asks it which cell holds
        an event; ``None``: the nearest robot by path), ``rows`` the robots its cells are of, in
        order (``None``: all).
        """
        n = len(p)
        self._rows = rows
        busy = self._current >= 0
        if not busy.any() and not self._new:
            return nominal, busy
        self._account(p, busy)
        self._release(time)
        while self._new:
            self._assign(self._new.popleft(), p, partition)
        u = nominal.copy()
        for i in range(n):
            if self._current[i] < 0 and self._queue[i]:
                self._start(i, p[i])
            e = int(self._current[i])
            if e < 0:
                continue
            goal = self._goal[e]
            assert goal is not None
            if np.isnan(self._served[e]) and np.linalg.norm(p[i] - goal) <= self.config.radius:
                self._serve(i, e, time)
            if not np.isnan(self._served[e]):
                u[i] = 0.0  # servicing: hold still
                continue
            u[i] = self._toward(i, p[i], goal)
        busy = self._current >= 0
        self._busy[busy] += self.dt
        return u, busy

    def _account(self, p: NDArray[np.float64], busy: NDArray[np.bool_]) -> None:
        for i in np.flatnonzero(busy):
            e = int(self._current[i])
            if np.isnan(self._served[e]):
                self._travel[e] += float(np.linalg.norm(p[i] - self._last[i]))
            self._last[i] = p[i]

    def _release(self, time: float) -> None:
        for i in np.flatnonzero(self._current >= 0):
            e = int(self._current[i])
            if not np.isnan(self._served[e]) and time >= self._hold[i]:
                self._current[i] = -1

    def _serve(self, i: int, e: int, time: float) -> None:
        self._served[e] = float(time)
        self._status[e] = "served"
        self._hold[i] = time + self.config.service_time

    def _assign(self, e: int, p: NDArray[np.float64], partition: Partition | None) -> None:
        capable = self._capable[e]
        capable = capable[self._working[capable]]
        q = self._points[e]
        robot = -1
        if self.config.dispatch == "owner" and partition is not None:
            owner = int(partition.owner(q)[0])
            if owner >= 0 and self._rows is not None:
                owner = int(self._rows[owner])
            if owner in capable and self.paths(int(self.access[owner])).path(p[owner], q):
                robot = owner
        if robot < 0:
            robot = self._nearest(capable, p, q)
        if robot < 0:
            self._status[e] = "unreachable"
            return
        self._robot[e] = robot
        self._queue[robot].append(e)

    def retire(self, i: int) -> None:
        """Robot ``i`` failed: it is never dispatched again, and the event it was on (unless
        already served) and those queued for it are dispatched anew at the next :meth:`steer`."""
        self._working[i] = False
        again = list(self._queue[i])
        self._queue[i].clear()
        e = int(self._current[i])
        if e >= 0 and np.isnan(self._served[e]):
            again.insert(0, e)
        self._current[i] = -1
        for e in again:
            self._robot[e] = -1
            self._goal[e] = None
            self._new.append(e)

    def enlist(self, species: str, access: int) -> None:
        """A robot of ``species`` joined, in accessible domain ``access``: the next row."""
        self.species = (*self.species, species)
        self.access = np.append(self.access, access)
        self._queue.append(deque())
        self._current = np.append(self._current, -1)
        self._hold = np.append(self._hold, -np.inf)
        self._last = np.vstack([self._last, np.zeros((1, 2))])
        self._busy = np.append(self._busy, 0.0)
        self._working = np.append(self._working, True)

    def _nearest(self, capable: NDArray[np.intp], p: NDArray[np.float64], q: NDArray[Any]) -> int:
        """The capable robot with the shortest path to ``q`` (-1: none has one).

        A path is never shorter than the straight line, so robots are tried in order of
        straight-line distance and the search stops once that exceeds the best path.
        """
        straight = np.linalg.norm(p[capable] - q, axis=1)
        best, best_len = -1, np.inf
        for k in np.argsort(straight, kind="stable"):
            if straight[k] >= best_len:
                break
            i = int(capable[k])
            path = self.paths(int(self.access[i])).path(p[i], q)
            if path is not None and path.length < best_len:
                best, best_len = i, path.length
        return best

    def _start(self, i: int, at: NDArray[np.float64]) -> None:
        e = self._queue[i].popleft()
        paths = self.paths(int(self.access[i]))
        q = self._points[e]
        goal = paths.inside(q)
        path = paths.path(at, goal)
        self._current[i] = e
        self._goal[e] = goal
        self._straight[e] = float(np.linalg.norm(q - at))
        self._path[e] = path.length if path is not None else np.nan
        self._travel[e] = 0.0
        self._origin[e] = np.array(at, dtype=float)
        self._last[i] = at

    def _toward(self, i: int, at: NDArray[np.float64], goal: NDArray[np.float64]) -> Any:
        """The speed-limited input toward the next waypoint of the shortest path to ``goal``."""
        path = self.paths(int(self.access[i])).path(at, goal)
        pts = path.points if path is not None else np.array([at, goal])
        step = self.speed * self.dt
        k = 1
        while k < len(pts) - 1 and np.linalg.norm(pts[k] - at) < 0.5 * step:
            k += 1  # a waypoint reached: aim at the next
        d = pts[k] - at
        dist = float(np.linalg.norm(d))
        if dist == 0.0:
            return np.zeros(2)
        scale = self.speed / dist
        if k == len(pts) - 1:
            scale = min(scale, 1.0 / self.dt)  # no overshoot at the goal
        return d * scale

    def log(self, duration: float) -> EventLog:
        """The record of every event so far, for a run of ``duration`` seconds."""
        m = len(self._arrival)
        return EventLog(
            points=np.array(self._points, dtype=float).reshape(m, 2),
            t_arrival=np.array(self._arrival, dtype=float),
            t_served=np.array(self._served, dtype=float),
            robot=np.array(self._robot, dtype=np.intp),
            status=tuple(self._status),
            straight_m=np.array(self._straight, dtype=float),
            path_m=np.array(self._path, dtype=float),
            travel_m=np.array(self._travel, dtype=float),
            species=self.species,
            busy_time=self._busy.copy(),
            duration=float(duration),
            origin=np.array(self._origin, dtype=float).reshape(m, 2),
        )
