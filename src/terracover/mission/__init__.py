"""Missions beyond the static picture: events that arrive and robots dispatched to service
them; robots that fail or join, and densities that move (their metrics).

:mod:`~terracover.mission.events` declares the ``events`` section (:class:`EventsConfig`) and
draws Poisson arrivals; :mod:`~terracover.mission.paths` finds shortest paths inside an
accessible domain; :mod:`~terracover.mission.dispatch` decides, sample by sample, which robot
serves which event and the nominal velocity that takes it there (the live
:class:`~terracover.control.Controller` asks it before its safety filter);
:mod:`~terracover.mission.schedule` declares the ``schedule`` of failures and joins and the
``mission`` metrics' settings, :mod:`~terracover.mission.run` plays a schedule on a controller,
:mod:`~terracover.mission.tracking` says what tracking a moving density guarantees and
:mod:`~terracover.mission.metrics` measures such runs.
"""

from terracover.mission.dispatch import Dispatcher, EventLog
from terracover.mission.events import DISPATCH_RULES, EventsConfig, draw_arrivals
from terracover.mission.paths import DomainPaths

__all__ = [
    "DISPATCH_RULES",
    "Dispatcher",
    "DomainPaths",
    "EventLog",
    "EventsConfig",
    "draw_arrivals",
]
