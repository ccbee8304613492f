"""Static figures of worlds, partitions and runs, after the paper's Fig. 6 and Fig. 7.

Every function takes terracover's result objects, draws with matplotlib's object-oriented API on
an Agg canvas (so it works headless, with no ``DISPLAY``), and returns the
:class:`matplotlib.figure.Figure`; nothing calls ``plt.show``. Figures made here are not
registered with pyplot, so they are freed like any other object and never leak.

matplotlib is imported inside the functions only: ``import terracover.viz`` stays cheap and the
numerics never pull it in.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from terracover.errors import ArgumentError, OutputError
from terracover.partition.base import Partition
from terracover.simulate import Result
from terracover.world.world import World

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.path import Path as MplPath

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

#: Terrain colours of the paper's figures: ground light blue, water dark blue.
TERRAIN_COLORS: Mapping[str, str] = {"ground": "#9fd3ee", "water": "#1d3f86"}
#: Species colours of the paper's figures: rabbits red, turtles blue.
SPECIES_COLORS: Mapping[str, str] = {"rabbit": "#e8242b", "turtle": "#1565ff"}

# Colours for terrains and species the paper does not have, chosen to stay apart from the
# blues of ground and water and from each other.
_OTHER_TERRAINS = ("#e3cf94", "#9cc98a", "#b9b9b9", "#d7b6e3", "#f0a978", "#7fc6b6", "#d9d97a")
_OTHER_SPECIES = ("#ff8c00", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#bcbd22", "#17becf")

_FIGSIZE_MAP = (6.4, 4.3)
_FIGSIZE_COST = (6.4, 3.2)
_DENSITY_ALPHA = (0.2, 0.8)  # opacity of the density overlay at phi = 0 and at its peak
_DENSITY_SAMPLES = 360  # along the arena's longer side


def terrain_colors(
    names: Sequence[str], overrides: Mapping[str, str] | None = None
) -> dict[str, str]:
    """A colour per terrain name: the paper's for ``ground``/``water``, distinct ones otherwise.

    Examples
    --------
    >>> terrain_colors(["ground", "water", "sand"])["sand"]
    '#e3cf94'
    """
    return _palette(names, TERRAIN_COLORS, _OTHER_TERRAINS, overrides)


def species_colors(
    names: Sequence[str], overrides: Mapping[str, str] | None = None
) -> dict[str, str]:
    """A colour per species name: rabbits red, turtles blue (Fig. 6a), others distinct.

    Examples
    --------
    >>> species_colors(["turtle", "rabbit", "frog"])
    {'turtle': '#1565ff', 'rabbit': '#e8242b', 'frog': '#ff8c00'}
    """
    return _palette(names, SPECIES_COLORS, _OTHER_SPECIES, overrides)


def _palette(
    names: Sequence[str],
    known: Mapping[str, str],
    others: Sequence[str],
    overrides: Mapping[str, str] | None,
) -> dict[str, str]:
    fixed = {**known, **(overrides or {})}
    out: dict[str, str] = {}
    k = 0
    for name in dict.fromkeys(names):  # unique, in order of first appearance
        if name in fixed:
            out[name] = fixed[name]
        else:
            out[name] = others[k % len(others)]
            k += 1
    return out


# ----------------------------------------------------------------------------------------------
# Helpers shared with animate.py


def new_figure(figsize: tuple[float, float] = _FIGSIZE_MAP) -> tuple[Figure, Axes]:
    """A figure on its own Agg canvas (no pyplot, no GUI) with one axes."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot()


def map_figsize(
    world: World, width: float = _FIGSIZE_MAP[0], *, colorbar: bool = True
) -> tuple[float, float]:
    """A figure size that fits the arena's aspect ratio, a colour bar, a title and a legend."""
    aspect = world.arena.width / world.arena.height
    # About 1.2 in of the width go to the colour bar and the y labels (0.6 in without the
    # bar), 0.9 in of the height to the title, the legend row and the x labels.
    side = 1.2 if colorbar else 0.6
    return width, float(np.clip((width - side) / aspect + 0.9, 2.5, 9.0))


def _target(ax: Axes | None, figsize: tuple[float, float] = _FIGSIZE_MAP) -> tuple[Figure, Axes]:
    if ax is None:
        return new_figure(figsize)
    fig = ax.get_figure(root=True)
    if fig is None:  # an axes always has a figure once it exists; this is for the type checker
        raise ArgumentError("the axes belongs to no figure")
    return fig, ax


def geometry_path(geom: BaseGeometry) -> MplPath:
    """A matplotlib path of the polygons of ``geom`` (holes included; other parts dropped)."""
    from matplotlib.path import Path as MplPath

    verts: list[NDArray[np.float64]] = []
    codes: list[NDArray[np.uint8]] = []
    for poly in shapely.get_parts(geom):
        if poly.geom_type == "MultiPolygon" or poly.geom_type == "GeometryCollection":
            sub = geometry_path(poly)
            verts.append(np.asarray(sub.vertices, dtype=float))
            codes.append(np.asarray(sub.codes, dtype=np.uint8))
            continue
        if poly.geom_type != "Polygon" or poly.is_empty:
            continue
        for ring in [poly.exterior, *poly.interiors]:
            xy = np.asarray(ring.coords, dtype=float)
            if len(xy) < 3:
                continue
            c = np.full(len(xy), MplPath.LINETO, dtype=np.uint8)
            c[0] = MplPath.MOVETO
            c[-1] = MplPath.CLOSEPOLY
            verts.append(xy)
            codes.append(c)
    if not verts:
        return MplPath(np.zeros((0, 2)))
    return MplPath(np.concatenate(verts), np.concatenate(codes))


def _density_image(world: World, samples: int = _DENSITY_SAMPLES) -> NDArray[np.float64]:
    a = world.arena
    scale = samples / max(a.width, a.height)
    nx, ny = max(2, round(a.width * scale)), max(2, round(a.height * scale))
    # Pixel centres, so that imshow's extent (the arena) is exact.
    xs = a.xmin + a.width * (np.arange(nx) + 0.5) / nx
    ys = a.ymin + a.height * (np.arange(ny) + 0.5) / ny
    X, Y = np.meshgrid(xs, ys)
    return np.asarray(world.density(np.column_stack([X.ravel(), Y.ravel()]))).reshape(ny, nx)


def draw_world(
    ax: Axes,
    world: World,
    *,
    density: bool = True,
    colorbar: bool = True,
    terrain_alpha: float = 1.0,
    colors: Mapping[str, str] | None = None,
) -> list[Artist]:
    """Terrains, density and frame on ``ax``; returns the legend handles of the terrains."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.patches import Patch, PathPatch

    a = world.arena
    palette = terrain_colors([t.name for t in world.terrains], colors)
    handles: list[Artist] = []
    for t in world.terrains:
        ax.add_patch(
            PathPatch(
                geometry_path(t.geometry),
                facecolor=palette[t.name],
                edgecolor="none",
                alpha=terrain_alpha,
                zorder=0,
                gid=f"terrain:{t.name}",
            )
        )
        handles.append(Patch(facecolor=palette[t.name], edgecolor="0.3", lw=0.5, label=t.name))
    if density:
        img = _density_image(world)
        norm = Normalize(vmin=0.0, vmax=float(img.max()) if img.max() > 0 else 1.0)
        cmap = colormaps["viridis"]
        rgba = cmap(norm(img))
        # Opacity grows with the density: the gradation of Fig. 6a where phi matters, the
        # terrains' own colours where it does not.
        rgba[..., 3] = _DENSITY_ALPHA[0] + (_DENSITY_ALPHA[1] - _DENSITY_ALPHA[0]) * norm(img)
        ax.imshow(
            rgba,
            origin="lower",
            extent=(a.xmin, a.xmax, a.ymin, a.ymax),
            interpolation="bilinear",
            zorder=1,
            gid="density",
        )
        if colorbar:
            fig = ax.get_figure(root=True)
            if fig is not None:
                cb = fig.colorbar(
                    ScalarMappable(norm=norm, cmap=cmap), ax=ax, shrink=0.85, pad=0.02, aspect=25
                )
                cb.set_label(r"density $\phi(q)$", fontsize=9)
                cb.ax.tick_params(labelsize=8)
    # Terrain boundaries as thin dark lines, so that they read on top of the density too.
    for atom in world.atoms:
        ax.add_patch(
            PathPatch(
                geometry_path(atom.geometry),
                facecolor="none",
                edgecolor="#0b1a3a",
                lw=0.7,
                zorder=2,
                gid="terrain-boundary",
            )
        )
    ax.set_xlim(a.xmin, a.xmax)
    ax.set_ylim(a.ymin, a.ymax)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)", fontsize=9)
    ax.set_ylabel("y (m)", fontsize=9)
    ax.tick_params(labelsize=8)
    return handles


def draw_robots(
    ax: Axes,
    positions: NDArray[np.float64],
    species: Sequence[str],
    palette: Mapping[str, str],
    *,
    labels: bool = False,
    size: float = 60.0,
    gid: str = "robots",
    zorder: float = 6,
    hollow: bool = False,
) -> list[Any]:
    """One scatter per species (in order of first appearance); returns the collections."""
    out = []
    sp = np.asarray(species, dtype=object)
    if labels:
        size = max(size, 110.0)  # room for the index inside the disc
    for name in dict.fromkeys(species):
        mine = np.flatnonzero(sp == name)
        color = palette[name]
        coll = ax.scatter(
            positions[mine, 0],
            positions[mine, 1],
            s=size,
            marker="o",
            facecolors="none" if hollow else color,
            edgecolors=color if hollow else "white",
            linewidths=1.4 if hollow else 1.0,
            zorder=zorder,
            label=name,
            gid=gid,
        )
        out.append(coll)
    if labels:
        for i, (x, y) in enumerate(positions):
            ax.text(
                x,
                y,
                str(i),
                ha="center",
                va="center",
                fontsize=6.5,
                fontweight="bold",
                color="white",
                zorder=zorder + 0.1,
                gid="robot-label",
            )
    return out


def species_handles(species: Sequence[str], palette: Mapping[str, str]) -> list[Artist]:
    """Legend entries of the species present, in order of first appearance."""
    from matplotlib.lines import Line2D

    return [
        Line2D(
            [],
            [],
            ls="none",
            marker="o",
            markersize=7,
            markerfacecolor=palette[s],
            markeredgecolor="white",
            label=s,
        )
        for s in dict.fromkeys(species)
    ]


def legend_above(ax: Axes, handles: Sequence[Artist]) -> None:
    """One row of legend entries above the axes, out of the way of the robots."""
    ax.legend(
        handles=list(handles),
        loc="lower center",
        bbox_to_anchor=(0.5, 1.0),
        ncol=min(len(handles), 6),
        frameon=False,
        fontsize=8,
        handlelength=1.4,
        columnspacing=1.2,
        borderaxespad=0.3,
    )


def draw_centroids(
    ax: Axes, positions: NDArray[np.float64], centroids: NDArray[np.float64], world: World
) -> Artist:
    """Black crosses at the centroids, each dotted to its robot where the two are visibly apart
    (which robot a centroid is of, and how far a robot is from converging); returns the legend
    handle."""
    from matplotlib.lines import Line2D

    # "Visibly": about a marker radius on the Robotarium's arena.
    apart = np.linalg.norm(positions - centroids, axis=1) > 0.02 * max(
        world.arena.width, world.arena.height
    )
    for j in np.flatnonzero(apart):
        ax.plot(
            [positions[j, 0], centroids[j, 0]],
            [positions[j, 1], centroids[j, 1]],
            ls=":",
            lw=1.0,
            color="black",
            zorder=5.5,  # under the robots' discs and labels
            gid="centroid-link",
        )
    ax.scatter(
        centroids[:, 0],
        centroids[:, 1],
        s=26,
        marker="x",
        color="black",
        lw=1.2,
        zorder=7,
        gid="centroids",
    )
    return Line2D([], [], ls="none", marker="x", color="black", markersize=5, label="centroid")


def _title(ax: Axes, title: str | None, default: str) -> None:
    text = default if title is None else title
    if text:
        ax.set_title(text, fontsize=10, pad=22)  # pad: the legend row sits between


# ----------------------------------------------------------------------------------------------
# Cells


def _as_pixels(partition: Partition, shape: tuple[int, int] | None) -> bool:
    """Whether to draw ``partition`` pixel for pixel (its :meth:`~Partition.raster`).

    A partition made on a raster (it has a ``raster_shape``) is drawn as that raster, and any
    partition on a raster of the ``shape`` asked for; otherwise its cell polygons are drawn.
    """
    return shape is not None or partition.raster_shape is not None


def _edges(img: NDArray[np.intp]) -> NDArray[np.bool_]:
    """Raster cells next to a cell of another owner (right or above): the cells' boundaries."""
    edge = np.zeros(img.shape, dtype=bool)
    edge[:, :-1] |= img[:, 1:] != img[:, :-1]
    edge[:-1, :] |= img[1:, :] != img[:-1, :]
    return edge


def _draw_cell_boundaries(
    ax: Axes,
    partition: Partition,
    *,
    shape: tuple[int, int] | None = None,
    color: str = "white",
    lw: float = 0.9,
) -> None:
    from matplotlib.colors import to_rgba
    from matplotlib.patches import PathPatch

    if _as_pixels(partition, shape):
        raster = partition.raster(shape)
        rgba = np.zeros((*raster.owner.shape, 4))
        rgba[_edges(raster.owner)] = to_rgba(color)
        ax.imshow(
            rgba,
            origin="lower",
            extent=raster.extent,
            interpolation="nearest",
            zorder=3,
            gid="cells",
        )
        return
    for cell in partition.cells:
        ax.add_patch(
            PathPatch(
                geometry_path(cell),
                facecolor="none",
                edgecolor=color,
                lw=lw,
                alpha=0.9,
                zorder=3,
                gid="cells",
            )
        )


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
    fig, ax = _target(ax, map_figsize(world, colorbar=density and colorbar))
    handles = draw_world(ax, world, density=density, colorbar=colorbar, colors=colors)
    if legend:
        legend_above(ax, handles)
    _title(ax, title, "")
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
    fig, ax = _target(ax, map_figsize(world, colorbar=density))
    handles = draw_world(ax, world, density=density)
    palette = species_colors(world.species_names, robot_colors)
    if cells and result is not None:
        _draw_cell_boundaries(ax, result.initial)
    draw_robots(ax, p, species, palette, labels=labels)
    legend_above(ax, [*handles, *species_handles(species, palette)])
    _title(ax, title, "Initial configuration")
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
    centroid when the two are visibly apart (a robot that has not converged).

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

    world = result.world
    fig, ax = _target(ax, map_figsize(world, colorbar=density))
    handles = draw_world(ax, world, density=density)
    palette = species_colors(world.species_names, robot_colors)
    if cells:
        _draw_cell_boundaries(ax, result.final)
    for i in range(result.n):
        ax.plot(
            result.positions[:, i, 0],
            result.positions[:, i, 1],
            color=palette[result.species[i]],
            lw=1.3,
            alpha=0.95,
            solid_capstyle="round",
            zorder=4,
            gid="trajectory",
        )
    draw_robots(ax, result.positions[0], result.species, palette, size=22, gid="start", hollow=True)
    p = result.positions[-1]
    draw_robots(ax, p, result.species, palette, labels=labels)
    extra: list[Artist] = []
    if centroids:
        extra.append(draw_centroids(ax, p, result.final.centroid, world))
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
    legend_above(ax, [*handles, *species_handles(result.species, palette), *extra])
    t = float(result.times[-1])
    state = "converged" if result.converged else "not converged"
    _title(ax, title, f"Final configuration: {result.steps} iterations, {t:.1f} s ({state})")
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
    dashed (it is only evaluated along the same trajectory).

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
    fig, ax = _target(ax, _FIGSIZE_COST)
    order = [result.definition, *(d for d in result.cost if d != result.definition)]
    styles = {"capable": "#1b4f9c", "paper": "#c0392b"}
    for k, d in enumerate(order):
        if d not in result.cost:
            continue
        h = result.cost[d]
        driving = d == result.definition
        ax.plot(
            np.arange(len(h)),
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
    ax.set_xlim(0, max(len(result.times) - 1, 1))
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

    fig, ax = _target(ax, map_figsize(world, colorbar=density))
    # Faded terrains: the cells' colours carry the figure.
    handles = draw_world(ax, world, density=density, terrain_alpha=0.45)
    species = tuple(world.domains[int(d)].species for d in partition.access)
    palette = species_colors(world.species_names, robot_colors)
    a = world.arena
    fill_alpha = 0.55
    if _as_pixels(partition, shape):
        raster = partition.raster(shape)
        img = raster.owner
        rgba = np.zeros((*img.shape, 4))
        for i, s in enumerate(species):
            rgba[img == i] = to_rgba(palette[s], fill_alpha)
        rgba[_edges(img)] = to_rgba("white")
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
            ax.add_patch(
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
            ax.add_patch(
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
    legend_above(ax, [*handles, *species_handles(species, palette), *extra])
    default = (
        f"{partition.definition} cells ({partition.backend} backend): "
        f"unowned density mass {partition.unassigned_mass:.3g}"
    )
    _title(ax, title, default)
    return fig


def save_figures(result: Result, folder: str | Path, *, dpi: float = 150) -> list[Path]:
    """Write the three panels of the paper's Fig. 6/7 for a run into an existing folder.

    Files: ``initial.png`` (a), ``final.png`` (b) and ``cost.png`` (c); existing ones are
    replaced.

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
    paths = []
    for name, make in (("initial", plot_initial), ("final", plot_final), ("cost", plot_cost)):
        fig = make(result)
        path = out / f"{name}.png"
        try:
            fig.savefig(path, dpi=dpi)
        except OSError as exc:
            raise OutputError(f"{path}: cannot write the figure: {exc.strerror or exc}") from exc
        paths.append(path)
    return paths
