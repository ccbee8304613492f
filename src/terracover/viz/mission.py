"""What the figures add for a mission that changes: failures and joins marked.

:func:`mark_failed` crosses out, on a map, each robot that has failed by the last sample (at the
place it stopped); :func:`mark_events` draws a vertical line on a cost plot at the sample of
each failure (red) and join (green), labelled with the robot. Both do nothing for a run
without a schedule (``Result.status`` is ``None``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from terracover.mission.run import ACTIVE, FAILED, PENDING
from terracover.simulate import Result

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes

__all__ = ["final_members", "mark_events", "mark_failed"]


def final_members(result: Result) -> NDArray[np.intp]:
    """The robots in the final partition (all, in a run without a schedule)."""
    if result.status is None:
        return np.arange(result.n, dtype=np.intp)
    return np.flatnonzero(result.status[-1] == ACTIVE)


def events(result: Result) -> list[tuple[str, int, int]]:
    """``(kind, robot, sample)`` of every failure and join the held samples show, in order."""
    if result.status is None:
        return []
    out = []
    s = result.status
    for j in range(1, len(s)):
        for kind, was, now in (("fails", ACTIVE, FAILED), ("joins", PENDING, ACTIVE)):
            for robot in np.flatnonzero((s[j - 1] == was) & (s[j] == now)):
                out.append((kind, int(robot), int(result.samples[j])))
    return out


def mark_failed(ax: Axes, result: Result) -> list[Artist]:
    """Cross out the robots failed by the last sample; the legend entry, if any."""
    from matplotlib.lines import Line2D

    if result.status is None:
        return []
    failed = np.flatnonzero(result.status[-1] == FAILED)
    if not len(failed):
        return []
    p = result.positions[-1, failed]
    ax.scatter(p[:, 0], p[:, 1], marker="x", s=70, c="black", lw=2.2, zorder=7, gid="failed")
    return [Line2D([], [], ls="none", marker="x", color="black", mew=2, label="failed")]


def mark_events(ax: Axes, result: Result) -> None:
    """A vertical line at the sample of each failure and join, labelled with the robot."""
    colors = {"fails": "#c0392b", "joins": "#2e8b57"}
    for kind, robot, sample in events(result):
        ax.axvline(sample, color=colors[kind], ls=":", lw=1.2, gid=f"event:{kind}:{robot}")
        ax.annotate(
            f"robot {robot} {kind}",
            (sample, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(3, -10),
            textcoords="offset points",
            rotation=90,
            va="top",
            fontsize=7,
            color=colors[kind],
        )
