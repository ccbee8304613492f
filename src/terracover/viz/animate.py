"""An animation of a run: the robots of the paper's Fig. 6b/7b moving, frame by frame.

matplotlib is imported inside :func:`animate` only.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from terracover.errors import ArgumentError, OutputError
from terracover.simulate import Result
from terracover.viz.drawing import (
    draw_robots,
    draw_world,
    legend_above,
    map_figsize,
    new_figure,
    species_colors,
    species_handles,
    terrain_colors,
    title_pad,
)

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.figure import Figure
    from PIL import Image

__all__ = ["animate", "frame_indices"]

_FORMATS = (".gif", ".mp4")


def frame_indices(samples: int, max_frames: int) -> NDArray[np.intp]:
    """Which of ``samples`` time samples to draw: at most ``max_frames``, evenly spread, always
    the first and the last.

    Examples
    --------
    >>> frame_indices(5, 10).tolist()
    [0, 1, 2, 3, 4]
    >>> frame_indices(1001, 3).tolist()
    [0, 500, 1000]
    """
    if samples <= 0:
        return np.zeros(0, dtype=np.intp)
    count = min(samples, max_frames)
    if count == 1:
        return np.array([samples - 1], dtype=np.intp)
    # Distinct because count <= samples: consecutive values differ by (samples-1)/(count-1) >= 1.
    return np.round(np.linspace(0, samples - 1, count)).astype(np.intp)


def _positive_int(value: object, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ArgumentError(f"{what} must be a positive integer, got {value!r}")
    return value


def _positive_number(value: object, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
        raise ArgumentError(f"{what} must be a positive number, got {value!r}")
    return float(value)


def animate(
    result: Result,
    path: str | Path,
    *,
    fps: int = 20,
    max_frames: int = 200,
    dpi: float = 100,
    trail: bool = True,
    density: bool = True,
    robot_colors: Mapping[str, str] | None = None,
) -> Path:
    """Write an animation of a run, on the world of the paper's Fig. 6a/7a.

    The world (terrains and density) is drawn once; each frame moves the robots (discs coloured
    by species) and extends their trails. Frames are spread evenly over the run, at most
    ``max_frames`` of them, the first and last samples always included.

    Parameters
    ----------
    result : Result
    path : str or Path
        ``.gif`` (Pillow, always available) or ``.mp4`` (needs ``ffmpeg`` on the ``PATH``). Its
        folder must exist; an existing file is replaced.
    fps : int
        Frames per second of the output.
    max_frames : int
        Most frames to draw (the run's ``T + 1`` samples are subsampled).
    dpi : float
        Resolution of the frames.
    trail : bool
        Draw each robot's path so far.
    density : bool
        Overlay the density.
    robot_colors : mapping, optional
        Species name to colour, overriding the defaults.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OutputError
        An unknown file type, ``.mp4`` without ffmpeg, a missing folder, or a failed write.
    ArgumentError
        ``fps``, ``max_frames`` or ``dpi`` not positive.
    """
    from matplotlib.animation import FFMpegWriter

    out = Path(path)
    suffix = out.suffix.lower()
    if suffix not in _FORMATS:
        raise OutputError(
            f"{out}: cannot write an animation of type {out.suffix or '(none)'!r}; use .gif or .mp4"
        )
    fps = _positive_int(fps, "fps")
    dpi = _positive_number(dpi, "dpi")
    max_frames = _positive_int(max_frames, "max_frames")
    if not out.parent.is_dir():
        raise OutputError(f"{out}: folder {out.parent} does not exist")
    if suffix == ".mp4" and not FFMpegWriter.isAvailable():
        raise OutputError(
            f"{out}: writing MP4 needs ffmpeg on the PATH, which was not found; "
            "write a .gif instead (it needs nothing more than matplotlib)"
        )

    world = result.world
    positions = result.positions
    frames = frame_indices(len(positions), max_frames)
    palette = species_colors(world.species_names, robot_colors)

    fig, ax = new_figure(map_figsize(world))
    handles = draw_world(ax, world, density=density)
    trails = []
    if trail:
        for i in range(result.n):
            (line,) = ax.plot([], [], color=palette[result.species[i]], lw=1.2, zorder=4)
            trails.append(line)
    robots = draw_robots(ax, positions[0], result.species, palette)
    # draw_robots makes one scatter per species, in order of first appearance.
    sp = np.asarray(result.species, dtype=object)
    rows = [np.flatnonzero(sp == s) for s in dict.fromkeys(result.species)]
    legend_above(ax, [*handles, *species_handles(result.species, palette)])
    title = ax.set_title(f"t = {0.0:6.2f} s   (iteration 0)", fontsize=10, pad=title_pad(ax))
    moving = [*trails, *robots, title]
    for art in moving:
        art.set_animated(True)  # left out of the background, drawn per frame
    # Lay the figure out once: frames then only redraw, and nothing shifts between them.
    fig.set_dpi(dpi)
    fig.canvas.draw()
    fig.set_layout_engine("none")

    def update(k: int) -> None:
        p = positions[k]
        for coll, mine in zip(robots, rows, strict=True):
            coll.set_offsets(p[mine])
        for i, line in enumerate(trails):
            line.set_data(positions[: k + 1, i, 0], positions[: k + 1, i, 1])
        # The time changes in every frame, so no two frames are identical (a GIF writer merges
        # identical ones, and the number of frames is part of the contract).
        title.set_text(f"t = {result.times[k]:6.2f} s   (iteration {k})")

    # Written beside the target and renamed at the end: no half-written file under its name.
    partial = out.with_name(f".{out.stem}.partial{out.suffix}")
    try:
        if suffix == ".gif":
            ground = terrain_colors([t.name for t in world.terrains]).values()
            _write_gif(fig, moving, update, frames, partial, fps, [*palette.values(), *ground])
        else:
            writer = FFMpegWriter(fps=fps)
            with writer.saving(fig, str(partial), dpi):
                for k in frames:
                    update(int(k))
                    writer.grab_frame()
        os.replace(partial, out)
    except OSError as exc:
        with contextlib.suppress(OSError):
            partial.unlink()
        raise OutputError(f"{out}: cannot write the animation: {exc.strerror or exc}") from exc
    return out


def _write_gif(
    fig: Figure,
    moving: Sequence[Artist],
    update: Callable[[int], None],
    frames: NDArray[np.intp],
    path: Path,
    fps: int,
    colors: Sequence[str],
) -> None:
    """Blit the moving artists on the drawn background, frame by frame, into a GIF.

    This does what matplotlib's PillowWriter does (Pillow's GIF encoder, which matplotlib
    depends on) without re-rendering the whole figure per frame: about 5x faster.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    canvas = fig.canvas
    if not isinstance(canvas, FigureCanvasAgg):
        raise OutputError("animations need an Agg canvas")
    background = canvas.copy_from_bbox(fig.bbox)
    keep = ["black", "white", *colors]
    images = []
    palette: Image.Image | None = None
    for k in frames:
        update(int(k))
        canvas.restore_region(background)
        for art in moving:
            fig.draw_artist(art)
        rgb = Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy())
        # One palette for the whole run: no flicker between frames, and quantizing is cheap.
        if palette is None:
            palette = _palette(rgb, keep)
        images.append(rgb.quantize(palette=palette, dither=Image.Dither.NONE))
    if not images:
        raise OutputError(f"{path}: a run with no samples has nothing to animate")
    images[0].save(
        path,
        save_all=True,
        append_images=images[1:],
        duration=round(1000 / fps),
        loop=0,
        disposal=1,
    )


def _palette(image: Image.Image, keep: Sequence[str]) -> Image.Image:
    """A 256-colour palette: the colours in ``keep`` exactly (the robots' few pixels would
    otherwise be averaged away), the rest fitted to ``image`` by median cut."""
    from matplotlib.colors import to_rgb
    from PIL import Image

    exact = [round(255 * v) for c in dict.fromkeys(keep) for v in to_rgb(c)]
    fitted = image.quantize(colors=256 - len(exact) // 3).getpalette() or []
    out = Image.new("P", (1, 1))
    out.putpalette(fitted[: 3 * (256 - len(exact) // 3)] + exact)
    return out
