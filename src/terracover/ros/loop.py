"""The bridge's safety logic, without ROS: latest poses in, one safe command per robot out.

A live team differs from a simulation in what can go wrong between two samples: a robot's pose
may be late, never arrive, be NaN, or put the robot outside its accessible domain (a bad
localisation, a push, a fall into the water). The :class:`~terracover.control.Controller` takes
the whole team at once and raises :class:`~terracover.errors.PlacementError` for the first robot
outside its domain; :class:`SafeLoop` keeps one bad robot from stopping the others:

- a robot whose pose is missing, older than ``stale`` seconds, not finite, or outside its
  accessible domain is *held*: its command is zero;
- the controller is fed a *substitute* pose for it: its last pose the controller accepted (the
  start pose of the team file while it has none). A held robot so keeps the cell it had, the
  others do not rush into the space it may still occupy, and every call of the controller sees
  a team that it accepts;
- a robot held for being outside its domain is named once in the log (``on_event``) and stays
  held until a pose puts it back inside (measured against its domain's polygon, to the
  controller's tolerance); the status names it on every tick while it is held;
- a numerical failure of the controller (an infeasible filter under ``on_infeasible: raise``, a
  failed partition) holds the whole team for that tick.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray

from terracover.control.controller import Command, Controller
from terracover.dynamics import Unicycle
from terracover.errors import ArgumentError, PartitionError, PlacementError, SafetyFilterError

__all__ = ["REASONS", "SafeLoop", "Tick"]

#: Why a robot is held: no pose yet, pose too old, pose not finite, outside its domain, or a
#: numerical failure of the controller this tick.
REASONS = ("never", "stale", "nan", "outside", "error")


@dataclass(frozen=True, eq=False)
class Tick:
    """One sample of the bridge.

    Attributes
    ----------
    time : float
        The clock time (s) the tick was computed at.
    commands : (n, 2) array
        What to send: world-frame ``(vx, vy)`` (m/s) for single integrators, ``(v, omega)``
        (m/s, rad/s) for unicycles; zero rows for held robots.
    held : (n,) bool array
    reason : list of str or None
        Why each held robot is held (one of :data:`REASONS`), ``None`` for the others.
    h : (n,) array
        Each robot's smallest barrier value (NaN for held robots).
    cost : float
        The partition's total cost at the poses the controller was fed (NaN after an error).
    command : Command or None
        The controller's command (``None`` after a numerical failure).
    step_ms : float
        The time spent in :meth:`~terracover.control.Controller.step` for this tick (ms, wall
        clock; every pass of it when a robot found outside its domain made it solve again).
    """

    time: float
    commands: NDArray[np.float64]
    held: NDArray[np.bool_]
    reason: list[str | None]
    h: NDArray[np.float64]
    cost: float
    command: Command | None = field(repr=False)
    step_ms: float = 0.0

    def status(self, species: tuple[str, ...], compute_ms: float | None = None) -> dict[str, Any]:
        """The tick as the JSON object of ``/terracover/status`` (see docs/ros2.md)."""
        held = self.held.tolist()
        commands = self.commands.tolist()
        h = self.h.tolist()
        return {
            "time": self.time,
            "cost": None if math.isnan(self.cost) else self.cost,
            "compute_ms": compute_ms,
            "step_ms": self.step_ms,
            "held": [i for i, x in enumerate(held) if x],
            "robots": [
                {
                    "robot": i,
                    "species": species[i],
                    "h": h[i] if math.isfinite(h[i]) else None,
                    "held": held[i],
                    "stale": self.reason[i] in ("never", "stale"),
                    "reason": self.reason[i],
                    "command": commands[i],
                }
                for i in range(len(held))
            ],
        }


class SafeLoop:
    """Hold the robots whose poses cannot be trusted and command the others (see the module).

    Parameters
    ----------
    controller : Controller
        Built from the scenario and team the real robots start as (its accessible domains are
        located from those start poses).
    stale : float
        Seconds after which a pose is too old (> 0).
    on_event : callable, optional
        ``on_event(message)`` for what should be logged once: a robot leaving or re-entering
        its domain, a numerical failure.

    Examples
    --------
    >>> import terracover as tc
    >>> ctrl = tc.Controller(tc.load_scenario("paper-exp2"))
    >>> loop = SafeLoop(ctrl, stale=0.5)
    >>> for i, p in enumerate(ctrl.start[:9]):
    ...     loop.update(i, (p[0], p[1], 0.0), 0.0)
    >>> tick = loop.tick(0.1)
    >>> tick.reason[9], bool(tick.held[9]), float(abs(tick.commands[9]).max())
    ('never', True, 0.0)
    >>> loop.update(0, (0.0, 0.0, 0.0), 0.1)  # a rabbit in the water
    >>> tick = loop.tick(0.2)
    >>> tick.reason[0], int(tick.held.sum())
    ('outside', 2)
    """

    def __init__(
        self,
        controller: Controller,
        stale: float = 0.5,
        on_event: Callable[[str], None] | None = None,
    ) -> None:
        if not (isinstance(stale, int | float) and math.isfinite(stale) and stale > 0):
            raise ArgumentError(f"stale must be a positive number of seconds, got {stale!r}")
        self.controller = controller
        self.stale = float(stale)
        self.on_event = on_event if on_event is not None else (lambda _message: None)
        n = controller.n
        self.unicycle = isinstance(controller.dynamics, Unicycle)
        self._width = 3 if self.unicycle else 2
        #: The latest pose received per robot (x, y, theta) and when (NaN: never).
        self.latest = np.full((n, 3), np.nan)
        self.received = np.full(n, np.nan)
        #: The last pose of each robot that the controller accepted (the start until then).
        self.good: NDArray[np.float64] = controller.start[:, : self._width].copy()
        self.outside = np.zeros(n, dtype=bool)
        world = controller.world
        self._domains = np.array([world.domains[int(d)].geometry for d in controller.access])
        self._tol = world.locate_tolerance

    @property
    def n(self) -> int:
        return self.controller.n

    def update(self, robot: int, pose: tuple[float, float, float], time: float) -> None:
        """Record robot ``robot``'s pose ``(x, y, theta)`` received at ``time`` (s)."""
        self.latest[robot] = pose
        self.received[robot] = time

    def tick(self, now: float) -> Tick:
        """The commands at clock time ``now`` (s) from the latest poses."""
        n = self.n
        reason: list[str | None] = [None] * n
        poses = self.latest[:, : self._width]
        age = now - self.received
        for i in np.flatnonzero(np.isnan(self.received)):
            reason[i] = "never"
        for i in np.flatnonzero(age > self.stale):
            reason[i] = "stale"
        finite = np.isfinite(poses).all(axis=1)
        for i in np.flatnonzero(~finite & ~np.isnan(self.received)):
            reason[i] = "nan"
        fresh = np.array([r is None for r in reason], dtype=bool)
        self._recheck_outside(poses, fresh)
        for i in np.flatnonzero(self.outside & fresh):
            reason[i] = "outside"
        held = np.array([r is not None for r in reason], dtype=bool)
        return self._solve(now, poses, held, reason)

    def _recheck_outside(self, poses: NDArray[np.float64], fresh: NDArray[np.bool_]) -> None:
        """Release robots held outside whose fresh pose is back inside their domain."""
        idx = np.flatnonzero(self.outside & fresh)
        if len(idx) == 0:
            return
        points = self.controller.dynamics.point(poses[idx])
        dist = shapely.distance(self._domains[idx], shapely.points(points))
        for i, d in zip(idx, dist, strict=True):
            if d <= self._tol:
                self.outside[i] = False
                self.on_event(f"robot {i} ({self.controller.species[i]}) is back in its domain")

    def _solve(
        self,
        now: float,
        poses: NDArray[np.float64],
        held: NDArray[np.bool_],
        reason: list[str | None],
    ) -> Tick:
        n = self.n
        step = 0.0
        for _ in range(n + 1):  # each pass holds one more robot, or succeeds
            feed = np.where(held[:, None], self.good, poses)
            t0 = time.perf_counter()
            try:
                cmd = self.controller.step(feed)
            except PlacementError as exc:
                i = exc.robot
                if i is None or held[i]:  # a substitute refused: cannot happen, but be safe
                    return self._fail(now, reason, str(exc))
                step += time.perf_counter() - t0
                held[i] = True
                reason[i] = "outside"
                self.outside[i] = True
                self.on_event(f"holding robot {i}: {exc}")
                continue
            except (SafetyFilterError, PartitionError, ArgumentError) as exc:
                return self._fail(now, reason, str(exc))
            step += time.perf_counter() - t0
            self.good = np.where(held[:, None], self.good, feed)
            out = cmd.velocity
            if cmd.linear is not None and cmd.angular is not None:  # unicycles: (v, omega)
                out = np.column_stack([cmd.linear, cmd.angular])
            commands = np.where(held[:, None], 0.0, out)
            h = np.where(held, np.nan, cmd.h)
            cost = float(cmd.partition.total_cost)
            return Tick(now, commands, held, reason, h, cost, cmd, 1e3 * step)
        return self._fail(now, reason, "every robot is held")  # pragma: no cover

    def _fail(self, now: float, reason: list[str | None], message: str) -> Tick:
        self.on_event(f"holding every robot this tick: {message}")
        n = self.n
        reason = [r if r is not None else "error" for r in reason]
        return Tick(
            now,
            np.zeros((n, 2)),
            np.ones(n, dtype=bool),
            reason,
            np.full(n, np.nan),
            math.nan,
            None,
        )
