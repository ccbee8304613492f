"""Static figures of worlds, partitions and runs, after the paper's Fig. 6 and Fig. 7.

Every function takes terracover's result objects, draws with matplotlib's object-oriented API on
an Agg canvas (so it works headless, with no ``DISPLAY``), and returns the
:class:`matplotlib.figure.Figure`; nothing calls ``plt.show``. Figures made here are not
registered with pyplot, so they are freed like any other object and never leak.

matplotlib is imported inside the functions only: ``import terracover.viz`` stays cheap and the
numerics never pull it in.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from numpy.typing import NDArray

from terracover.errors import OutputError
from terracover.mission.tracking import world_at
from terracover.partition.base import Partition
from terracover.simulate import Result
from terracover.viz.drawing import (
    FIGSIZE_COST,
    SPECIES_COLORS,
    TERRAIN_COLORS,
    draw_cell_boundaries,
    draw_centroids,
    draw_robots,
    draw_trajectories,
    draw_world,
    draws_pixels,
    geometry_path,
    legend_above,
    map_figsize,
    new_figure,
    raster_edges,
    set_title,
    species_colors,
    species_handles,
    target_axes,
    terrain_colors,
)
from terracover.viz.mission import final_members, mark_events, mark_failed
from terracover.world.world import World

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from terracover.scenario import Scenario

__all__ = [
    "SPECIES_COLORS",
    "TERRAIN_COLORS",
    "plot_cost",
    "plot_final",
    "plot_initial",
    "plot_partition",
    "plot_world",
    "save_figures",
    "species_colors",
    "terrain_colors",
]

# ----------------------------------------------------------------------------------------------
# The figures


def plot_world(
    world: World,
    ax: Axes | None = None,
    *,
    density: bool = True,
    colorbar: bool = True,
    legend: bool = True,
    colors: Mapping[str, str] | None = None,
    title: str | None = None,
) -> Figure:
    """Draw the multi-terrain domain and its density, as the background of Fig. 6a and 7a.

    Terrains are filled with a colour per terrain name (``ground`` light blue, ``water`` dark
    blue, as in the paper; any other terrain a distinct colour), the density ``phi`` is overlaid
    as a translucent viridis gradation (yellow high, blue low) and the terrain components are
    outlined.

    Parameters
    ----------
    world : World
    ax : matplotlib Axes, optional
        Draw into this axes; a new figure otherwise.
    density : bool
        Overlay the density.
    colorbar : bool
        Add a colour bar of the density (when ``density``).
    legend : bool
        A legend of the terrains above the axes.
    colors : mapping, optional
        Terrain name to colour, overriding the defaults.
    title : str, optional
        ``""`` for none.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = target_axes(ax, map_figsize(world, colorbar=density and colorbar))
    handles = draw_world(ax, world, density=density, colorbar=colorbar, colors=colors)
    set_title(ax, title, "")
    if legend:
        legend_above(ax, handles)
    return fig


def _team(
    source: Result | Scenario,
) -> tuple[World, NDArray[np.float64], tuple[str, ...], Result | None]:
    if isinstance(source, Result):
        return source.world, source.positions[0], source.species, source
    if not hasattr(source, "species_of_team"):
        raise TypeError(f"expected a Result or a Scenario, got {type(source).__name__}")
    # A Scenario: the team where it starts, before any run.
    return source.world, source.positions, source.species_of_team, None


def plot_initial(
    source: Result | Scenario,
    ax: Axes | None = None,
    *,
    labels: bool = False,
    cells: bool = False,
    density: bool = True,
    robot_colors: Mapping[str, str] | None = None,
    title: str | None = None,
) -> Figure:
    """The initial configuration of the team: the paper's Fig. 6a and Fig. 7a.

    Robots are discs coloured by species (rabbits red, turtles blue) on the world of
    :func:`plot_world`.

    Parameters
    ----------
    source : Result or Scenario
        A run (its first sample) or a scenario (its team's start positions).
    ax : matplotlib Axes, optional
    labels : bool
        Write each robot's index in its disc.
    cells : bool
        Also outline the initial cells (a Result only).
    density : bool
        Overlay the density (with its colour bar).
    robot_colors : mapping, optional
        Species name to colour, overriding the defaults.
    title : str, optional
        ``""`` for none.

    Returns
    -------
    matplotlib.figure.Figure
    """
    world, p, species, result = _team(source)
    fig, ax = target_axes(ax, map_figsize(world, colorbar=density))
    handles = draw_world(ax, world, density=density)
    palette = species_colors(world.species_names, robot_colors)
    if cells and result is not None:
        draw_cell_boundaries(ax, result.initial)
    draw_robots(ax, p, species, palette, labels=labels)
    set_title(ax, title, "Initial configuration")
    legend_above(ax, [*handles, *species_handles(species, palette)])
    return fig


def plot_final(
    result: Result,
    ax: Axes | None = None,
    *,
    cells: bool = True,
    centroids: bool = True,
    labels: bool = False,
    density: bool = True,
    robot_colors: Mapping[str, str] | None = None,
    title: str | None = None,
) -> Figure:
    """Final positions and trajectories of a run: the paper's Fig. 6b and Fig. 7b.

    Each robot's trajectory is a line of its species' colour from a hollow circle (its start)
    to a disc (its final position). The final cells of the driving partition are outlined in
    white and their centroids marked with black crosses; a dotted line joins a robot to its
    centroid when the two are visibly apart (a robot that has not converged). In a run with a
    schedule a failed robot is crossed out where it stopped, and a robot that joined starts
    at its join position (:mod:`terracover.viz.mission`).

    Parameters
    ----------
    result : Result
    ax : matplotlib Axes, optional
    cells : bool
        Outline the final cells: their polygons, or the boundaries of the partition's own
        raster if it has one (``grid`` backend).
    centroids : bool
        Mark the final cells' centroids.
    labels : bool
        Write each robot's index in its disc.
    density : bool
        Overlay the density (with its colour bar).
    robot_colors : mapping, optional
    title : str, optional
        ``""`` for none.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.lines import Line2D

    world = world_at(result.world, float(result.times[-1]))  # a moving density: the last one
    fig, ax = target_axes(ax, map_figsize(world, colorbar=density))
    handles = draw_world(ax, world, density=density)
    palette = species_colors(world.species_names, robot_colors)
    if cells:
        draw_cell_boundaries(ax, result.final)
    draw_trajectories(ax, result.positions, [palette[s] for s in result.species])
    draw_robots(ax, result.positions[0], result.species, palette, size=22, gid="start", hollow=True)
    p = result.positions[-1]
    draw_robots(ax, p, result.species, palette, labels=labels)
    extra: list[Artist] = mark_failed(ax, result)
    if centroids:
        extra.append(draw_centroids(ax, p[final_members(result)], result.final.centroid, world))
    extra.append(
        Line2D(
            [],
            [],
            ls="none",
            marker="o",
            markersize=5,
            markerfacecolor="none",
            markeredgecolor="0.25",
            label="start",
        )
    )
    t = float(result.times[-1])
    state = "converged" if result.converged else "not converged"
    set_title(ax, title, f"Final configuration: {result.steps} iterations, {t:.1f} s ({state})")
    legend_above(ax, [*handles, *species_handles(result.species, palette), *extra])
    return fig


def plot_cost(
    result: Result,
    ax: Axes | None = None,
    *,
    log: bool = False,
    title: str | None = None,
) -> Figure:
    """The coverage cost over iterations: the paper's Fig. 6c and Fig. 7c.

    One line per recorded cell definition: the one that drives the robots solid, the other
    dashed (it is only evaluated along the same trajectory). A dotted vertical line marks
    each failure (red) and join (green) of a run with a schedule.

    Parameters
    ----------
    result : Result
    ax : matplotlib Axes, optional
    log : bool
        Logarithmic cost axis.
    title : str, optional
        ``""`` for none.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = target_axes(ax, FIGSIZE_COST)
    order = [result.definition, *(d for d in result.cost if d != result.definition)]
    styles = {"capable": "#1b4f9c", "paper": "#c0392b"}
    for k, d in enumerate(order):
        if d not in result.cost:
            continue
        h = result.cost[d]
        driving = d == result.definition
        ax.plot(
            result.cost_samples[d],  # the other definition: the samples it was recorded at
            h,
            ls="-" if driving else "--",
            lw=1.8 if driving else 1.4,
            color=styles.get(d, f"C{k}"),
            label=f"{d} cells" + (" (driving)" if driving else ""),
            gid=f"cost:{d}",
        )
    if log:
        from matplotlib.ticker import FormatStrFormatter

        ax.set_yscale("log")
        # Plain numbers: a cost axis spans about a decade, where 6x10^-1 labels only crowd.
        ax.yaxis.set_major_formatter(FormatStrFormatter("%g"))
        ax.yaxis.set_minor_formatter(FormatStrFormatter("%g"))
    mark_events(ax, result)
    ax.set_xlim(0, max(result.steps, 1))
    ax.set_xlabel("iteration", fontsize=9)
    ax.set_ylabel(r"cost $\mathcal{H}$", fontsize=9)
    ax.tick_params(which="both", labelsize=8)
    dt = result.config.dt
    # The paper plots iterations; seconds on top say how long a Robotarium run that is.

    def to_time(i: Any) -> Any:
        return np.asarray(i) * dt

    def to_iteration(t: Any) -> Any:
        return np.asarray(t) / dt

    top = ax.secondary_xaxis("top", functions=(to_time, to_iteration))
    top.set_xlabel("time (s)", fontsize=9)
    top.tick_params(labelsize=8)
    ax.grid(True, which="major", lw=0.5, alpha=0.4)
    ax.legend(fontsize=8, frameon=False)
    text = "Coverage cost" if title is None else title
    if text:
        ax.set_title(text, fontsize=10)
    return fig


def plot_partition(
    partition: Partition,
    world: World,
    ax: Axes | None = None,
    *,
    shape: tuple[int, int] | None = None,
    labels: bool = False,
    density: bool = False,
    robot_colors: Mapping[str, str] | None = None,
    title: str | None = None,
) -> Figure:
    """The cells of a partition coloured by their owner's species, with robots and centroids.

    Density mass that no cell holds (``paper`` cells leave it where a robot that cannot reach a
    point is the nearest; any definition, where no robot can go) is hatched. For the docs'
    comparison of the ``paper`` and ``capable`` cell definitions; the cells are those of the
    paper's Section II, which Fig. 6 and Fig. 7 do not draw.

    Parameters
    ----------
    partition : Partition
        Of any backend: drawn as its own raster if it has one (``raster_shape``, the ``grid``
        backend), else as its cell polygons.
    world : World
        The world the partition was made in.
    ax : matplotlib Axes, optional
    shape : (int, int), optional
        ``(nx, ny)``: draw the cells on a raster of this shape (:meth:`Partition.raster`)
        instead.
    labels : bool
        Write each robot's index in its disc.
    density : bool
        Overlay the density (with its colour bar).
    robot_colors : mapping, optional
    title : str, optional
        ``""`` for none; the default names the cell definition.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.colors import to_rgba
    from matplotlib.patches import Patch, PathPatch

    fig, ax = target_axes(ax, map_figsize(world, colorbar=density))
    # Faded terrains: the cells' colours carry the figure.
    handles = draw_world(ax, world, density=density, terrain_alpha=0.45)
    species = tuple(world.domains[int(d)].species for d in partition.access)
    palette = species_colors(world.species_names, robot_colors)
    a = world.arena
    fill_alpha = 0.55
    if draws_pixels(partition, shape):
        raster = partition.raster(shape)
        img = raster.owner
        rgba = np.zeros((*img.shape, 4))
        for i, s in enumerate(species):
            rgba[img == i] = to_rgba(palette[s], fill_alpha)
        rgba[raster_edges(img)] = to_rgba("white")
        ax.imshow(
            rgba,
            origin="lower",
            extent=raster.extent,
            interpolation="nearest",
            zorder=3,
            gid="cells",
        )
        unowned = (img < 0).astype(float)
        hatched = bool(unowned.any())
        if hatched:
            ax.contourf(
                raster.x,
                raster.y,
                unowned,
                levels=[0.5, 1.5],
                colors="none",
                hatches=["////"],
                zorder=3.5,
            )
    else:
        cells = partition.cells
        for i, cell in enumerate(cells):
            ax.add_artist(
                PathPatch(
                    geometry_path(cell),
                    facecolor=to_rgba(palette[species[i]], fill_alpha),
                    edgecolor="white",
                    lw=0.9,
                    zorder=3,
                    gid="cells",
                )
            )
        held = shapely.unary_union([c for c in cells if not c.is_empty])
        rest = shapely.difference(a.polygon, held)
        hatched = bool(rest.area > 1e-9 * a.area)
        if hatched:
            ax.add_artist(
                PathPatch(
                    geometry_path(rest),
                    facecolor="none",
                    edgecolor="0.1",
                    lw=0.0,
                    hatch="////",
                    zorder=3.5,
                    gid="unowned",
                )
            )
    draw_robots(ax, partition.positions, species, palette, labels=labels)
    extra = [draw_centroids(ax, partition.positions, partition.centroid, world)]
    if hatched:
        extra.append(
            Patch(facecolor="white", edgecolor="0.1", hatch="////", lw=0.5, label="unowned")
        )
    default = (
        f"{partition.definition} cells ({partition.backend} backend): "
        f"unowned density mass {partition.unassigned_mass:.3g}"
    )
    set_title(ax, title, default)
    legend_above(ax, [*handles, *species_handles(species, palette), *extra])
    return fig


def save_figures(
    result: Result,
    folder: str | Path,
    *,
    dpi: float = 150,
    progress: Callable[[int, int], None] | None = None,
) -> list[Path]:
    """Write the three panels of the paper's Fig. 6/7 for a run into an existing folder.

    Files: ``initial.png`` (a), ``final.png`` (b) and ``cost.png`` (c), and for a run with
    events ``events.png`` (:func:`terracover.viz.events.plot_events`); existing ones are
    replaced. ``progress``, if given, is called after each with (figures written, figures).

    Each figure is made at ``dpi``, laid out once and drawn once: the layout that placed the
    legend is the one saved.

    Returns
    -------
    list of Path
        The files written, in that order.

    Raises
    ------
    OutputError
        The folder does not exist or is not a folder, or a file cannot be written.
    """
    out = Path(folder)
    if not out.is_dir():
        raise OutputError(f"{out}: no such folder (save_figures writes into an existing one)")
    kinds: list[tuple[str, Callable[..., Figure], tuple[float, float], bool]] = [
        # name, figure, size, laid out by the figure itself (legend_above)
        ("initial", plot_initial, map_figsize(result.world), True),
        ("final", plot_final, map_figsize(result.world), True),
        ("cost", plot_cost, FIGSIZE_COST, False),
    ]
    if result.events is not None:
        from terracover.viz.events import plot_events

        kinds.append(("events", plot_events, map_figsize(result.world), True))
    paths = []
    for done, (name, make, size, laid_out) in enumerate(kinds):
        fig, ax = new_figure(size, dpi=dpi)
        make(result, ax)
        if laid_out:
            fig.set_layout_engine("none")  # keep the layout made at this dpi: nothing changed
        path = out / f"{name}.png"
        try:
            # One drawing at the figure's dpi (with its layout, if not laid out yet): savefig
            # would first draw it once more, unrendered, for the layout.
            fig.canvas.print_png(path)  # type: ignore[attr-defined]
        except OSError as exc:
            raise OutputError(f"{path}: cannot write the figure: {exc.strerror or exc}") from exc
        paths.append(path)
        if progress is not None:
            progress(done + 1, len(kinds))
    return paths
