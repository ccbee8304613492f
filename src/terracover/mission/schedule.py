"""Robots that fail or join during a run: the ``schedule`` of a scenario, and its settings.

A :class:`Schedule` is a time-ordered tuple of events: :class:`Fail` (robot ``i`` stops at
``time`` and leaves the partition, its cell shared out among the others at the next sample; it
stays an obstacle for the others' collision barriers)
and :class:`Join` (a robot of a species appears at a position at ``time``, validated like a
start, and takes a cell at once). Robots are numbered as in the run: the team first, then the
joining robots in the order they join, so a joined robot can fail later.

:class:`MissionConfig` holds the settings of the metrics of a changing mission (the ``mission``
section): how often the converged static reference is computed and when a cost counts as
recovered (see :mod:`terracover.mission.metrics`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from terracover.errors import ArgumentError
from terracover.settings import setting, validate

__all__ = ["Fail", "Join", "MissionConfig", "Schedule"]


@dataclass(frozen=True)
class MissionConfig:
    """Settings of a changing mission's metrics (the ``mission`` section of a scenario).

    Examples
    --------
    >>> MissionConfig(reference_every=50).reference_every
    50
    """

    reference_every: int = setting(
        100,
        "Samples between computations of the converged static reference cost (Lloyd's "
        "iteration to convergence on the density at that time, for the current team); 0: none.",
        unit="samples",
        minimum=0,
        maximum=1_000_000,
    )
    reference_iterations: int = setting(
        200,
        "Most Lloyd iterations of one reference computation.",
        minimum=1,
        maximum=100_000,
    )
    recovery: float = setting(
        0.05,
        "A cost has recovered after a failure or join once it is within this fraction of the "
        "converged static reference cost of the new team.",
        minimum=0.0,
        maximum=10.0,
    )

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class Fail:
    """Robot ``robot`` (its row in the run) fails at ``time`` (s): it stops and leaves."""

    time: float
    robot: int
    #: Where it was written (a scenario file's line), for errors.
    where: str | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Join:
    """A robot of ``species`` joins at ``position`` (m) at ``time`` (s)."""

    time: float
    species: str
    position: tuple[float, float]
    heading: float = 0.0
    #: Where its position was written (a scenario file's line), for errors.
    where: str | None = field(default=None, compare=False, repr=False)


Event = Fail | Join


@dataclass(frozen=True)
class Schedule:
    """The events of a run, in time order (ties keep the file's order).

    Examples
    --------
    >>> s = Schedule((Join(2.0, "rabbit", (0.0, 0.0)), Fail(1.0, 0)))
    >>> [type(e).__name__ for e in s.events], len(s.joins)
    (['Fail', 'Join'], 1)
    >>> s.roster(["rabbit", "turtle"])
    ('rabbit', 'turtle', 'rabbit')
    """

    events: tuple[Event, ...] = ()

    def __post_init__(self) -> None:
        for k, e in enumerate(self.events):
            if not isinstance(e, Fail | Join):
                raise ArgumentError(f"schedule[{k}] must be a Fail or a Join, got {e!r}")
            if not (np.isfinite(e.time) and e.time >= 0):
                raise ArgumentError(f"schedule[{k}].time: expected a time >= 0, found {e.time!r}")
        order = sorted(range(len(self.events)), key=lambda k: self.events[k].time)
        object.__setattr__(self, "events", tuple(self.events[k] for k in order))

    def __bool__(self) -> bool:
        return bool(self.events)

    @property
    def joins(self) -> tuple[Join, ...]:
        return tuple(e for e in self.events if isinstance(e, Join))

    @property
    def fails(self) -> tuple[Fail, ...]:
        return tuple(e for e in self.events if isinstance(e, Fail))

    def roster(self, team: Sequence[str]) -> tuple[str, ...]:
        """The species of every robot of the run: the team, then the joining robots."""
        return (*team, *(j.species for j in self.joins))

    def problem(self, team: int) -> tuple[int, str] | None:
        """The first event that cannot happen with ``team`` robots at the start, or None.

        ``(k, reason)`` with ``k`` the event's index in time order: a robot that does not exist
        yet (or ever), fails twice, or the last robot failing.

        Examples
        --------
        >>> Schedule((Fail(1.0, 0), Fail(2.0, 0))).problem(3)
        (1, 'robot 0 has already failed')
        >>> Schedule((Fail(1.0, 2),)).problem(2)
        (0, 'no robot 2 at time 1 (2 robots by then)')
        """
        size, alive = team, team
        failed: set[int] = set()
        for k, e in enumerate(self.events):
            if isinstance(e, Join):
                size, alive = size + 1, alive + 1
                continue
            if not 0 <= e.robot < size:
                return k, f"no robot {e.robot} at time {e.time:g} ({size} robots by then)"
            if e.robot in failed:
                return k, f"robot {e.robot} has already failed"
            if alive == 1:
                return k, "the last working robot cannot fail"
            failed.add(e.robot)
            alive -= 1
        return None
