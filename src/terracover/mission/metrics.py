"""The metrics of a mission that changes, made while the run goes: ``summary.json``'s ``mission``.

:class:`MissionRecorder` is a :class:`~terracover.simulate.Recorder` for runs with a schedule
or a moving density (:attr:`RunInfo.mission <terracover.simulate.RunInfo.mission>`); for others
it records nothing and :attr:`MissionRecorder.data` stays ``None``. It finds the events in the
samples' status (a robot that turns ``failed`` or ``active``) and measures, for each:

* ``unowned_mass``: the density mass that the team's cells held at the sample before the event
  and that no cell holds at the sample of the event (0 with ``capable`` cells when the
  remaining robots can reach everything; the failed robot's own part of a domain no other
  robot can reach stays unowned), and ``unowned_fraction`` of what was held;
* ``reowned_after``: the time (s) from the event until the cells hold that mass again to
  ``1e-9`` relative (``0``: at once; ``null``: never during the run);
* ``reference_cost``: the converged static cost of the new team at the event's time
  (:func:`terracover.mission.tracking.converged_cost`), and ``cost_recovered_after``: the time
  until the run's cost is within ``mission.recovery`` of it (``null``: not during the run).

Every ``mission.reference_every`` samples (and at the last) it also computes the converged
static reference cost of the team at that time: ``tracking`` holds those times, the run's cost
and the reference there, and the largest and mean ratio of the two (1: caught up).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from terracover.mission.run import ACTIVE, FAILED, PENDING
from terracover.mission.schedule import MissionConfig
from terracover.mission.tracking import converged_cost, world_at
from terracover.simulate import Recorder, RunEnd, RunInfo, Sample

__all__ = ["EventMetrics", "MissionRecorder"]

#: Relative tolerance of "the cells hold that mass again".
REOWNED = 1e-9


@dataclass
class EventMetrics:
    """What one failure or join did to the partition and the cost (see the module)."""

    kind: str
    robot: int
    time: float
    sample: int
    held_before: float
    unowned_mass: float = 0.0
    reowned_after: float | None = None
    reference_cost: float = float("nan")
    cost_recovered_after: float | None = None

    def to_json(self) -> dict[str, Any]:
        held = self.held_before
        return {
            "kind": self.kind,
            "robot": self.robot,
            "time": self.time,
            "sample": self.sample,
            "unowned_mass": self.unowned_mass,
            "unowned_fraction": self.unowned_mass / held if held > 0 else 0.0,
            "reowned_after": self.reowned_after,
            "reference_cost": _finite(self.reference_cost),
            "cost_recovered_after": self.cost_recovered_after,
        }


def _finite(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


@dataclass
class _Tracking:
    times: list[float] = field(default_factory=list)
    cost: list[float] = field(default_factory=list)
    reference: list[float] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        ratio = np.array(self.cost) / np.maximum(np.array(self.reference), 1e-300)
        return {
            "times": self.times,
            "cost": self.cost,
            "reference": self.reference,
            "max_ratio": float(ratio.max()) if len(ratio) else None,
            "mean_ratio": float(ratio.mean()) if len(ratio) else None,
        }


class MissionRecorder(Recorder):
    """The ``mission`` metrics of a run (:attr:`data`, JSON-ready, after :meth:`end`).

    Examples
    --------
    >>> import dataclasses, terracover as tc
    >>> from terracover.mission.schedule import Fail, Schedule
    >>> sc = tc.load_scenario("paper-exp2")
    >>> sc = dataclasses.replace(sc, schedule=Schedule((Fail(0.1, 9),)))
    >>> rec = MissionRecorder()
    >>> _ = tc.simulate_to(sc, [rec], steps=20, **{"mission.reference_every": 10})
    >>> event = rec.data["events"][0]
    >>> event["kind"], event["robot"], event["sample"], event["unowned_mass"] < 1e-9
    ('fail', 9, 4, True)
    >>> rec.data["tracking"]["times"]
    [0.0, 0.33, 0.66]
    """

    def __init__(self) -> None:
        self.data: dict[str, Any] | None = None
        self.events: list[EventMetrics] = []

    def begin(self, run: RunInfo) -> None:
        self._config: MissionConfig | None = run.mission
        self._run = run
        self._status: NDArray[np.int8] | None = None
        self._held = 0.0
        self._open: list[EventMetrics] = []  # events whose mass or cost has not recovered
        self.events = []
        self._tracking = _Tracking()

    def record(self, sample: Sample) -> None:
        config = self._config
        if config is None or sample.status is None:
            return
        status = sample.status
        definition = self._run.config.definition
        cost = sample.cost[definition]
        members = np.flatnonzero(status == ACTIVE)
        held = self._held_mass(sample, members)
        if self._status is not None:
            for kind, was, now in (("fail", ACTIVE, FAILED), ("join", PENDING, ACTIVE)):
                for robot in np.flatnonzero((self._status == was) & (status == now)):
                    event = EventMetrics(kind, int(robot), sample.time, sample.index, self._held)
                    event.unowned_mass = max(0.0, self._held - held) if kind == "fail" else 0.0
                    event.reference_cost = self._reference(sample, members)
                    self.events.append(event)
                    self._open.append(event)
        for event in self._open:
            after = sample.time - event.time
            if event.reowned_after is None and held >= event.held_before * (1 - REOWNED):
                event.reowned_after = after
            if event.cost_recovered_after is None and cost <= event.reference_cost * (
                1 + config.recovery
            ):
                event.cost_recovered_after = after
        self._open = [
            e for e in self._open if e.reowned_after is None or e.cost_recovered_after is None
        ]
        every = config.reference_every
        if every and (sample.index % every == 0 or sample.last):
            self._tracking.times.append(sample.time)
            self._tracking.cost.append(float(cost))
            self._tracking.reference.append(self._reference(sample, members))
        self._status, self._held = status.copy(), held

    def _held_mass(self, sample: Sample, members: NDArray[np.intp]) -> float:
        """The density mass the cells hold at ``sample`` (its partition, else one made)."""
        part = sample.partition
        if part is None:
            from terracover.partition import make_partitioner

            run = self._run
            world = world_at(run.world, sample.time)
            maker = make_partitioner(world, run.config.backend, run.config.definition)
            part = maker(sample.positions[members], run.access[members])
        return float(np.sum(part.mass))

    def _reference(self, sample: Sample, members: NDArray[np.intp]) -> float:
        run, config = self._run, self._config
        assert config is not None
        ref = converged_cost(
            run.world,
            sample.positions[members],
            run.access[members],
            time=sample.time,
            definition=run.config.definition,
            backend=run.config.backend,
            options=run.config.partition_options(),
            tolerance=run.config.tolerance,
            iterations=config.reference_iterations,
        )
        return ref.cost

    def end(self, run: RunEnd) -> None:
        if self._config is None:
            return
        self.data = {
            "events": [e.to_json() for e in self.events],
            "tracking": self._tracking.to_json(),
        }
