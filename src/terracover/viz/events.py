"""The events of a run drawn with the robots dispatched to them (``events.png``).

matplotlib is imported inside the function only, as in :mod:`terracover.viz.figures`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from terracover.errors import ArgumentError
from terracover.simulate import Result
from terracover.viz.drawing import (
    draw_robots,
    draw_trajectories,
    draw_world,
    legend_above,
    map_figsize,
    set_title,
    species_colors,
    species_handles,
    target_axes,
)

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["plot_events"]


def plot_events(
    result: Result,
    ax: Axes | None = None,
    *,
    density: bool = False,
    robot_colors: Mapping[str, str] | None = None,
    title: str | None = None,
) -> Figure:
    """A run's events and the robots that served them.

    Each robot's trajectory is a thin line of its species' colour (its trips to events show as
    excursions from its cell), its final position a disc with its index. Each event is a star:
    filled in the colour of the species it was dispatched to when served, hollow when still
    pending, and a black cross when no robot could reach it; a dotted line joins it to where
    its robot set out. The title gives the response time's mean and 95th percentile.

    Raises
    ------
    ArgumentError
        ``result`` has no events.

    Examples
    --------
    >>> import terracover as tc
    >>> r = tc.simulate(tc.load_scenario("paper-exp2-events"), steps=60,
    ...                 **{"events.rate": 2.0})
    >>> fig = plot_events(r)
    >>> "events" in fig.axes[0].get_title()
    True
    """
    from matplotlib.lines import Line2D

    log = result.events
    if log is None:
        raise ArgumentError("plot_events: the run has no events (scenario section 'events')")
    world = result.world
    fig, ax = target_axes(ax, map_figsize(world, colorbar=density))
    handles = draw_world(ax, world, density=density)
    palette = species_colors(world.species_names, robot_colors)
    draw_trajectories(ax, result.positions, [palette[s] for s in result.species], 0.8, 0.7)
    draw_robots(ax, result.positions[-1], result.species, palette, labels=True)
    origin = log.origin if log.origin is not None else np.full((log.m, 2), np.nan)
    for e in range(log.m):
        q, status, i = log.points[e], log.status[e], int(log.robot[e])
        if status == "unreachable" or i < 0:
            ax.plot(*q, marker="x", color="black", ms=7, mew=1.6, zorder=8, gid="unreachable")
            continue
        color = palette[result.species[i]]
        if np.all(np.isfinite(origin[e])):
            ax.plot(*np.column_stack([origin[e], q]), ls=":", lw=0.9, color=color, zorder=5)
        ax.plot(
            *q,
            marker="*",
            ms=11,
            mec="black",
            mew=0.6,
            mfc=color if status == "served" else "none",
            zorder=8,
            gid=status,
        )
    extra: list[Artist] = [
        Line2D([], [], ls="none", marker="*", ms=9, mfc="0.5", mec="black", label="served"),
        Line2D([], [], ls="none", marker="*", ms=9, mfc="none", mec="black", label="pending"),
        Line2D([], [], ls="none", marker="x", ms=7, color="black", label="unreachable"),
    ]
    s = log.summary()
    stats = s["response_s"]
    times = f"; response {stats['mean']:.2f} s mean, {stats['p95']:.2f} s p95" if stats else ""
    set_title(
        ax,
        title,
        f"{log.m} events: {s['served']} served, {s['unreachable']} unreachable, "
        f"{s['pending']} pending{times}",
    )
    legend_above(ax, [*handles, *species_handles(result.species, palette), *extra])
    return fig
