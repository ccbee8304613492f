"""A schedule played on a live :class:`~terracover.control.Controller` as a run goes.

:class:`MissionRun` is what the simulation loop asks, once per sample, to apply the events due
(:meth:`MissionRun.apply`) and to spread the controller's rows over the whole roster of the run
(:meth:`MissionRun.spread`): the team, then every robot that will join, so that a run's arrays
keep one shape from the first sample to the last.

How the roster is recorded (trajectories, results): a robot that has not joined yet is at its
join position with status ``pending``; a failed robot stays where it stopped (its pose frozen)
with status ``failed``; neither has a velocity (zero), a barrier value (``inf``) or a cell (cost
0). ``status`` is one of :data:`STATUS` per robot and sample.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from terracover.control.controller import Command, Controller
from terracover.mission.schedule import Fail, Join, MissionConfig, Schedule

__all__ = ["ACTIVE", "FAILED", "PENDING", "STATUS", "MissionRun"]

#: A robot's status at a sample, as recorded: its code is its index.
STATUS: tuple[str, ...] = ("pending", "active", "failed")
PENDING, ACTIVE, FAILED = 0, 1, 2


class MissionRun:
    """The events of ``schedule`` for the run of ``ctrl`` (built before its first step).

    ``config`` is the mission's metrics settings, handed on to the recorders
    (:attr:`terracover.simulate.RunInfo.mission`).

    Raises
    ------
    PlacementError
        A join position off its species' terrains or outside the arena (``robot`` is the
        robot's row in the run).

    Examples
    --------
    >>> import terracover as tc
    >>> from terracover.mission.schedule import Fail, Join, Schedule
    >>> sc = tc.load_scenario("paper-exp2")
    >>> ctrl = tc.Controller(sc)
    >>> run = MissionRun(ctrl, Schedule((Fail(0.05, 9), Join(0.1, "turtle", (0.0, 0.0)))))
    >>> run.species[-1], run.n
    ('turtle', 11)
    >>> state = run.apply(ctrl, ctrl.start, 0.066)
    >>> int(ctrl.active.sum()), [STATUS[s] for s in run.status[-2:]]
    (9, ['failed', 'pending'])
    >>> state = run.apply(ctrl, state, 0.132)
    >>> state.shape, STATUS[run.status[-1]]
    ((11, 2), 'active')
    """

    def __init__(
        self,
        ctrl: Controller,
        schedule: Schedule,
        config: MissionConfig | None = None,
        tolerance: float = 1e-9,
    ) -> None:
        self.config = config if config is not None else MissionConfig()
        self.events = schedule.events
        self.species = schedule.roster(ctrl.species)
        self.n = len(self.species)
        self.tolerance = tolerance
        self._next = 0
        width = ctrl.start.shape[1]
        joins = schedule.joins
        rows = [(*j.position, j.heading)[:width] for j in joins]
        self.waiting = np.array(rows, dtype=float).reshape(len(joins), width)
        first = ctrl.n
        self.access = np.concatenate(
            [ctrl.access, _locate(ctrl, [j.species for j in joins], self.waiting, first)]
        )
        self.status = np.full(self.n, PENDING, dtype=np.int8)
        self.status[:first] = ACTIVE
        #: The time after which nothing changes: the last event, the density's last waypoint.
        self.end = max(max((e.time for e in self.events), default=0.0), ctrl.world.density.settles)

    def apply(
        self, ctrl: Controller, state: NDArray[np.float64], time: float
    ) -> NDArray[np.float64]:
        """Apply the events due by ``time`` (s); the state with a row for each joined robot."""
        while (
            self._next < len(self.events) and self.events[self._next].time <= time + self.tolerance
        ):
            e = self.events[self._next]
            self._next += 1
            if isinstance(e, Fail):
                ctrl.fail(e.robot)
                self.status[e.robot] = FAILED
            elif isinstance(e, Join):
                pose = self.waiting[ctrl.n - (self.n - len(self.waiting))]
                row = ctrl.join(e.species, pose)
                state = np.vstack([state, pose[None, :]])
                self.status[row] = ACTIVE
        return state

    def spread(self, ctrl: Controller, cmd: Command) -> dict[str, Any]:
        """The command's rows for the whole roster (the sample's arrays), waiting robots added."""
        extra = self.n - cmd.n
        pts = ctrl.dynamics.point(self.waiting[len(self.waiting) - extra :])
        poses = self.waiting[len(self.waiting) - extra :]

        def pad(x: NDArray[Any], fill: Any, rows: NDArray[Any] | None = None) -> NDArray[Any]:
            if rows is None:
                rows = np.full((extra, *x.shape[1:]), fill, dtype=x.dtype)
            return np.concatenate([x, rows]) if extra else x

        out: dict[str, Any] = {
            "positions": pad(cmd.positions, 0.0, pts),
            "poses": pad(cmd.poses, 0.0, poses),
            "h": pad(cmd.h, np.inf),
        }
        for k in ("velocity", "nominal"):
            out[k] = pad(getattr(cmd, k), 0.0)
        for k in ("intervened", "fallback", "corrected", "speed_limited", "barrier_active"):
            out[k] = pad(getattr(cmd, k), False)
        return out

    def robot_cost(self, cmd_members: NDArray[np.intp], cost: NDArray[np.float64]) -> Any:
        """A partition's per-robot ``cost`` (rows ``cmd_members``) over the roster (0 elsewhere)."""
        full = np.zeros(self.n)
        full[cmd_members] = cost
        return full


def _locate(
    ctrl: Controller, species: list[str], poses: NDArray[np.float64], first: int
) -> NDArray[np.intp]:
    """The accessible domains of the robots that will join (rows from ``first``)."""
    from terracover.errors import PlacementError

    if not species:
        return np.zeros(0, dtype=np.intp)
    try:
        return ctrl.world.locate(species, poses[:, :2])
    except PlacementError as exc:
        k = exc.robot if exc.robot is not None else 0
        message = str(exc).replace(f"robot {k} ", f"robot {first + k} ", 1)
        raise PlacementError(message, robot=first + k) from None
