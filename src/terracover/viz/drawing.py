"""Drawing on matplotlib axes: the colours, the world, robots, centroids and cell boundaries.

The pieces the figures (:mod:`terracover.viz.figures`) and the animation
(:mod:`terracover.viz.animate`) are drawn with. matplotlib is imported inside the functions only.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from terracover.errors import ArgumentError
from terracover.partition.base import Partition
from terracover.world.world import World

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.path import Path as MplPath


__all__ = [
    "FIGSIZE_COST",
    "SPECIES_COLORS",
    "TERRAIN_COLORS",
    "draw_cell_boundaries",
    "draw_centroids",
    "draw_robots",
    "draw_trajectories",
    "draw_world",
    "draws_pixels",
    "geometry_path",
    "legend_above",
    "map_figsize",
    "new_figure",
    "raster_edges",
    "robot_markers",
    "set_title",
    "shown_color",
    "species_colors",
    "species_handles",
    "target_axes",
    "terrain_colors",
    "title_pad",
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
FIGSIZE_COST = (6.4, 3.2)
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


def new_figure(
    figsize: tuple[float, float] = _FIGSIZE_MAP, dpi: float | None = None
) -> tuple[Figure, Axes]:
    """A figure on its own Agg canvas (no pyplot, no GUI) with one axes; ``dpi`` None is
    matplotlib's default."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=dpi, layout="constrained")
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


def target_axes(
    ax: Axes | None, figsize: tuple[float, float] = _FIGSIZE_MAP
) -> tuple[Figure, Axes]:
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


def shown_color(
    color: str, alpha: float = 1.0, *, density: bool = True
) -> tuple[float, float, float]:
    """The colour a terrain shows where the density is lowest: its colour at ``alpha`` over
    white, under the density overlay's faintest tint; the legend's swatch, so that it matches
    the plot (not the bare palette colour, which the plot never shows with an overlay).

    Examples
    --------
    >>> [round(c, 3) for c in shown_color("#000000", 0.5, density=False)]
    [0.5, 0.5, 0.5]
    """
    from matplotlib import colormaps
    from matplotlib.colors import to_rgb

    rgb = np.asarray(to_rgb(color))
    out = alpha * rgb + (1.0 - alpha) * np.ones(3)
    if density:
        low = np.asarray(colormaps["viridis"](0.0)[:3])
        out = (1.0 - _DENSITY_ALPHA[0]) * out + _DENSITY_ALPHA[0] * low
    return (float(out[0]), float(out[1]), float(out[2]))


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
    # add_artist, not add_patch: the limits are the arena's (set below), and add_patch would
    # measure every curve of the outlines for the data limits (the larger part of a figure).
    for t in world.terrains:
        ax.add_artist(
            PathPatch(
                geometry_path(t.geometry),
                facecolor=palette[t.name],
                edgecolor="none",
                alpha=terrain_alpha,
                zorder=0,
                gid=f"terrain:{t.name}",
            )
        )
        swatch = shown_color(palette[t.name], terrain_alpha, density=density)
        handles.append(Patch(facecolor=swatch, edgecolor="0.3", lw=0.5, label=t.name))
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
        ax.add_artist(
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


def draw_trajectories(
    ax: Axes,
    positions: NDArray[np.float64],
    colors: Sequence[str],
    lw: float = 1.3,
    alpha: float = 0.95,
) -> None:
    """Each robot's path through ``positions`` ``(T, n, 2)``, a line of its colour."""
    for i in range(positions.shape[1]):
        ax.plot(
            positions[:, i, 0],
            positions[:, i, 1],
            color=colors[i],
            lw=lw,
            alpha=alpha,
            solid_capstyle="round",
            zorder=4,
            gid="trajectory",
        )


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


def robot_markers(
    ax: Axes,
    positions: NDArray[np.float64],
    species: Sequence[str],
    palette: Mapping[str, str],
    *,
    size: float = 60.0,
    zorder: float = 6,
) -> list[Any]:
    """The discs of :func:`draw_robots` (filled, white edges), drawn as the markers of one line
    per species instead of a scatter: the same pixels, cheaper to draw again and again (a
    scatter measures its marker's Bezier outline at every draw), which the animation does."""
    from matplotlib.lines import Line2D

    out = []
    sp = np.asarray(species, dtype=object)
    for name in dict.fromkeys(species):
        mine = np.flatnonzero(sp == name)
        line = Line2D(
            positions[mine, 0],
            positions[mine, 1],
            ls="none",
            marker="o",
            markersize=float(np.sqrt(size)),  # a scatter's size is the marker's area, in pt^2
            markerfacecolor=palette[name],
            markeredgecolor="white",
            markeredgewidth=1.0,
            zorder=zorder,
            label=name,
            gid="robots",
        )
        ax.add_line(line)
        out.append(line)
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
    """Legend entries above the axes, out of the way of the robots, and the title above them.

    As many columns as fit the axes' width (measured after the figure's layout), so a busy
    figure (3 terrains, 3 species) gets two rows; the title, set before, is lifted above them
    (:func:`title_pad`). The figure is left laid out: drawn or saved at its own dpi with nothing
    changed, its layout need not be computed again (:func:`save_figures` saves it so).
    """
    handles = list(handles)
    fig = ax.get_figure(root=True)
    ncol = max(1, len(handles))
    while True:
        legend = ax.legend(
            handles=handles,
            loc="lower center",
            bbox_to_anchor=(0.5, 1.0),
            ncol=ncol,
            frameon=False,
            fontsize=8,
            handlelength=1.4,
            columnspacing=1.2,
            borderaxespad=0.3,
        )
        if ax.get_title():
            ax.set_title(ax.get_title(), fontsize=10, pad=title_pad(ax))
        if fig is None:
            break
        _lay_out(fig, ax)
        if ncol == 1 or legend.get_window_extent().width <= ax.get_window_extent().width:
            break
        ncol -= 1


def _lay_out(fig: Figure, ax: Axes) -> None:
    """Place the axes as drawing ``fig`` would, without drawing it: its layout engine, then
    the axes' aspect (what a draw does first; the rest of a draw is not needed to measure)."""
    engine = fig.get_layout_engine()
    if engine is None:
        fig.draw_without_rendering()
        return
    engine.execute(fig)
    ax.apply_aspect()


def title_pad(ax: Axes) -> float:
    """The title's distance above the axes (points): clear of a legend placed there.

    The legend hangs from the axes' top edge, so its height above that edge is the same
    wherever the layout puts the axes: no layout is needed to measure it.
    """
    legend = ax.get_legend()
    fig = ax.get_figure(root=True)
    if legend is None or fig is None:
        return 6.0
    above = legend.get_window_extent().y1 - ax.get_window_extent().y1  # pixels
    return float(max(above, 0.0) * 72.0 / fig.dpi + 4.0)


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


def set_title(ax: Axes, title: str | None, default: str) -> None:
    text = default if title is None else title
    if text:
        ax.set_title(text, fontsize=10, pad=title_pad(ax))  # above the legend rows


# ----------------------------------------------------------------------------------------------
# Cells


def draws_pixels(partition: Partition, shape: tuple[int, int] | None) -> bool:
    """Whether to draw ``partition`` pixel for pixel (its :meth:`~Partition.raster`).

    A partition made on a raster (it has a ``raster_shape``) is drawn as that raster, and any
    partition on a raster of the ``shape`` asked for; otherwise its cell polygons are drawn.
    """
    return shape is not None or partition.raster_shape is not None


def raster_edges(img: NDArray[np.intp]) -> NDArray[np.bool_]:
    """Raster cells next to a cell of another owner (right or above): the cells' boundaries."""
    edge = np.zeros(img.shape, dtype=bool)
    edge[:, :-1] |= img[:, 1:] != img[:, :-1]
    edge[:-1, :] |= img[1:, :] != img[:-1, :]
    return edge


def draw_cell_boundaries(
    ax: Axes,
    partition: Partition,
    *,
    shape: tuple[int, int] | None = None,
    color: str = "white",
    lw: float = 0.9,
) -> None:
    from matplotlib.colors import to_rgba
    from matplotlib.patches import PathPatch

    if draws_pixels(partition, shape):
        raster = partition.raster(shape)
        rgba = np.zeros((*raster.owner.shape, 4))
        rgba[raster_edges(raster.owner)] = to_rgba(color)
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
        ax.add_artist(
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
