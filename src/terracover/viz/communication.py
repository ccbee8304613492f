"""The communication graph of a team with limited communication, over its r-limited cells."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike
from scipy.sparse import coo_array
from scipy.sparse.csgraph import connected_components

from terracover.control.controller import Controller
from terracover.errors import ArgumentError
from terracover.partition.limited import communication_graph
from terracover.viz.drawing import (
    draw_cell_boundaries,
    draw_robots,
    draw_world,
    legend_above,
    map_figsize,
    set_title,
    species_colors,
    species_handles,
    target_axes,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from terracover.scenario.model import Scenario

__all__ = ["plot_communication"]


def plot_communication(
    scenario: Scenario,
    positions: ArrayLike | None = None,
    ax: Axes | None = None,
    *,
    discs: bool = True,
    density: bool = False,
    robot_colors: Mapping[str, str] | None = None,
    title: str | None = None,
) -> Figure:
    """Who hears whom, and the r-limited cells the robots cover.

    A grey line joins robots that hear each other (within both radii), a dotted one a robot
    that hears another out of its range (radii per species differ); each robot's disc of half
    its radius is dashed, and its r-limited cell outlined in white. The title gives the number
    of links and of connected groups.

    Parameters
    ----------
    scenario : Scenario
        With ``controller.communication_radius`` (or a species' own) set.
    positions : (n, 2) array, optional
        Where the team is (default: its start), e.g. ``result.positions[-1]``.
    ax : matplotlib Axes, optional
    discs : bool
        Draw each robot's disc of radius ``r_i / 2``.
    density : bool
        Overlay the density.
    robot_colors : mapping, optional
    title : str, optional
        ``""`` for none.

    Raises
    ------
    ArgumentError
        A scenario with no communication radius (centralised), or positions of another shape.

    Examples
    --------
    >>> import terracover as tc
    >>> fig = plot_communication(tc.load_scenario("paper-exp2-comm"))
    >>> fig.axes[0].get_title()
    'Communication graph: 17 links, 2 groups'
    """
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Circle

    radius = scenario.communication_radii
    if radius is None:
        raise ArgumentError(
            "the scenario is centralised: set controller.communication_radius to draw its "
            "communication graph"
        )
    ctrl = Controller(scenario)
    p = ctrl.start[:, :2] if positions is None else np.asarray(positions, dtype=float)
    if p.shape != (ctrl.n, 2):
        raise ArgumentError(f"positions must have shape ({ctrl.n}, 2), got {p.shape}")
    world = scenario.world
    part = ctrl.partitioner(p, ctrl.access)
    edges = communication_graph(p, radius)
    both = {(int(i), int(j)) for i, j in edges}
    mutual = np.array([(i, j) for i, j in both if i < j and (j, i) in both]).reshape(-1, 2)
    oneway = np.array([(i, j) for i, j in both if (j, i) not in both]).reshape(-1, 2)
    fig, ax = target_axes(ax, map_figsize(world, colorbar=density))
    handles = draw_world(ax, world, density=density)
    draw_cell_boundaries(ax, part)
    lines = [
        LineCollection(p[pairs], colors="0.15", lw=lw, linestyles=ls, zorder=5, gid=gid)
        for pairs, lw, ls, gid in ((mutual, 1.1, "solid", "links"), (oneway, 0.9, ":", "oneway"))
        if len(pairs)
    ]
    for lc in lines:
        ax.add_collection(lc, autolim=False)
    if discs:
        for q, r in zip(p, radius, strict=True):
            if np.isfinite(r):
                ax.add_artist(
                    Circle(q, r / 2, fill=False, ec="0.3", lw=0.7, ls="--", zorder=4, gid="disc")
                )
    palette = species_colors(world.species_names, robot_colors)
    draw_robots(ax, p, ctrl.species, palette)
    n = ctrl.n
    graph = coo_array((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    groups, _ = connected_components(graph, directed=True, connection="weak")
    links = len(mutual) + len(oneway)
    set_title(
        ax,
        title,
        f"Communication graph: {links} link{'s' * (links != 1)}, "
        f"{groups} group{'s' * (groups != 1)}",
    )
    legend_above(ax, [*handles, *species_handles(ctrl.species, palette)])
    return fig
