"""``events.csv``: one line per event of a run, and what became of it.

Columns ``event, x, y, t_arrival, robot, species, t_served, travel_m, status`` (the command
line's contract), then ``path_m``, ``straight_m`` and ``response_s``. ``robot`` and
``species`` are empty where no robot was dispatched (``status`` ``unreachable``); ``t_served``,
``travel_m``, ``path_m``, ``straight_m`` and ``response_s`` are empty where they have no value.
Numbers are written in their shortest exact form.
"""

from __future__ import annotations

import math
from pathlib import Path

from terracover.errors import OutputError
from terracover.mission.dispatch import EventLog

__all__ = ["EVENT_COLUMNS", "write_events_csv"]

#: The columns of ``events.csv``, in order.
EVENT_COLUMNS: tuple[str, ...] = (
    "event", "x", "y", "t_arrival", "robot", "species", "t_served", "travel_m", "status",
    "path_m", "straight_m", "response_s",
)  # fmt: skip


def _number(x: float) -> str:
    return repr(float(x)) if math.isfinite(x) else ""


def write_events_csv(log: EventLog, path: str | Path) -> None:
    """Write ``log`` to ``path`` as ``events.csv``.

    Raises
    ------
    OutputError
        The file cannot be written.

    Examples
    --------
    >>> import numpy as np, tempfile, os
    >>> log = EventLog(np.array([[0.5, 0.25]]), np.array([1.0]), np.array([2.5]),
    ...     np.array([0]), ("served",), np.array([0.3]), np.array([0.3]), np.array([0.31]),
    ...     ("rabbit",), np.array([1.5]), 10.0)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     write_events_csv(log, os.path.join(d, "events.csv"))
    ...     print(open(os.path.join(d, "events.csv")).read().splitlines()[1])
    0,0.5,0.25,1.0,0,rabbit,2.5,0.31,served,0.3,0.3,1.5
    """
    path = Path(path)
    lines = [",".join(EVENT_COLUMNS)]
    response = log.response
    for e in range(log.m):
        robot = int(log.robot[e])
        fields = [
            str(e),
            _number(log.points[e, 0]),
            _number(log.points[e, 1]),
            _number(log.t_arrival[e]),
            str(robot) if robot >= 0 else "",
            log.species[robot] if robot >= 0 else "",
            _number(log.t_served[e]),
            _number(log.travel_m[e]),
            log.status[e],
            _number(log.path_m[e]),
            _number(log.straight_m[e]),
            _number(response[e]),
        ]
        lines.append(",".join(fields))
    try:
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    except OSError as exc:
        raise OutputError(f"{exc.filename or path}: cannot write: {exc.strerror or exc}") from None
