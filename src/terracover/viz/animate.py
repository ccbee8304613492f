"""An animation of a run: the robots of the paper's Fig. 6b/7b moving, frame by frame.

The figure is laid out and drawn once; a frame then only puts back that drawing, adds the trails'
newest stretch, and draws the robots and the title on it (blitting: matplotlib's cost per frame
is that of the few artists that move, not of the world under them). GIF frames are quantised by
Pillow; MP4 frames are piped to the ffmpeg of the ``video`` extra (``imageio-ffmpeg``).

matplotlib is imported inside :func:`animate` only.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from terracover.errors import ArgumentError, OutputError
from terracover.simulate import Result
from terracover.viz.drawing import (
    draw_world,
    legend_above,
    map_figsize,
    new_figure,
    robot_markers,
    species_colors,
    species_handles,
    terrain_colors,
)

if TYPE_CHECKING:
    from matplotlib.text import Text
    from PIL import Image

__all__ = [
    "ANIMATION_FORMATS",
    "MAX_FRAMES",
    "VIDEO_EXTRA",
    "animate",
    "animation_file",
    "frame_indices",
    "require_video",
    "video_available",
]

_FORMATS = (".gif", ".mp4")
#: What the command line's ``--animation-format`` takes: ``auto`` is MP4 where the ``video``
#: extra is installed, GIF otherwise.
ANIMATION_FORMATS = ("auto", "gif", "mp4")
#: Most frames of an animation, by default.
MAX_FRAMES = 200
#: What ``pip install`` needs for MP4 (it brings an ffmpeg binary from the package registry).
VIDEO_EXTRA = "terracover[video]"
#: Frame progress: called with (frames written, frames in all).
FrameProgress = Callable[[int, int], None]


def frame_indices(samples: int, max_frames: int = MAX_FRAMES) -> NDArray[np.intp]:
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


def video_available() -> bool:
    """Whether MP4 can be written: the ``video`` extra (``imageio-ffmpeg``) is installed."""
    import importlib.util

    return importlib.util.find_spec("imageio_ffmpeg") is not None


def require_video(what: str = "writing MP4") -> None:
    """Raise :class:`OutputError` naming the ``video`` extra if it is not installed."""
    if not video_available():
        raise OutputError(
            f"{what} needs the video extra (pip install '{VIDEO_EXTRA}', which brings ffmpeg); "
            "write a .gif instead (it needs nothing more than matplotlib)"
        )


def animation_file(fmt: str = "auto") -> str:
    """A run's animation file: ``animation.gif`` or ``animation.mp4``; ``auto`` is MP4 where the
    ``video`` extra is installed.

    Examples
    --------
    >>> animation_file("gif")
    'animation.gif'
    """
    if fmt not in ANIMATION_FORMATS:
        raise ArgumentError(f"animation format must be one of {', '.join(ANIMATION_FORMATS)}")
    if fmt == "auto":
        fmt = "mp4" if video_available() else "gif"
    return f"animation.{fmt}"


def animate(
    result: Result,
    path: str | Path,
    *,
    fps: int = 20,
    max_frames: int = MAX_FRAMES,
    dpi: float = 100,
    trail: bool = True,
    density: bool = True,
    robot_colors: Mapping[str, str] | None = None,
    progress: FrameProgress | None = None,
) -> Path:
    """Write an animation of a run, on the world of the paper's Fig. 6a/7a.

    The world (terrains and density) is drawn once; each frame moves the robots (discs coloured
    by species) and extends their trails. Frames are spread evenly over the run, at most
    ``max_frames`` of them, the first and last samples always included.

    Parameters
    ----------
    result : Result
    path : str or Path
        ``.gif`` (Pillow, always available) or ``.mp4`` (H.264, needs the ``video`` extra:
        ``pip install 'terracover[video]'``, which installs ``imageio-ffmpeg`` and its ffmpeg).
        Its folder must exist; an existing file is replaced.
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
    progress : callable, optional
        Called after each frame with (frames drawn, frames in all).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OutputError
        An unknown file type, ``.mp4`` without the ``video`` extra, a missing folder, or a
        failed write.
    ArgumentError
        ``fps``, ``max_frames`` or ``dpi`` not positive.
    """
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
    if suffix == ".mp4":
        require_video(f"{out}: writing MP4")
    frames = frame_indices(len(result.positions), max_frames)
    if len(frames) == 0:
        raise OutputError(f"{out}: a run with no samples has nothing to animate")

    scene = _Scene(result, dpi=dpi, trail=trail, density=density, robot_colors=robot_colors)
    # Written beside the target and renamed at the end: no half-written file under its name.
    partial = out.with_name(f".{out.stem}.partial{out.suffix}")
    try:
        images = scene.frames(frames, progress)
        if suffix == ".gif":
            _write_gif(images, partial, fps, scene.exact_colors)
        else:
            _write_mp4(images, partial, fps, scene.size)
        os.replace(partial, out)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            partial.unlink()
        if isinstance(exc, OSError):
            raise OutputError(f"{out}: cannot write the animation: {exc.strerror or exc}") from exc
        raise
    return out


class _Scene:
    """The figure of an animation, drawn once, and its frames drawn on that drawing.

    The background (everything that does not move, and the trails so far) is a copy of the
    canvas; a frame restores it, draws the trails' stretch since the last frame and copies the
    result as the next background, then draws the robots and the title over it.
    """

    def __init__(
        self,
        result: Result,
        *,
        dpi: float,
        trail: bool,
        density: bool,
        robot_colors: Mapping[str, str] | None,
    ) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.collections import LineCollection

        self.result = result
        world = result.world
        palette = species_colors(world.species_names, robot_colors)
        fig, ax = new_figure(map_figsize(world), dpi=dpi)
        handles = draw_world(ax, world, density=density)
        self.trails: LineCollection | None = None
        if trail:
            # One collection for every robot's newest stretch; round caps and joins, so that the
            # stretches drawn frame after frame join into one line per robot.
            self.trails = LineCollection(
                [],
                colors=[palette[s] for s in result.species],
                linewidths=1.2,
                capstyle="round",
                joinstyle="round",
                zorder=4,
                gid="trail",
            )
            ax.add_collection(self.trails, autolim=False)
        self.robots = robot_markers(ax, result.positions[0], result.species, palette)
        # One line of markers per species, in order of first appearance.
        sp = np.asarray(result.species, dtype=object)
        self.rows = [np.flatnonzero(sp == s) for s in dict.fromkeys(result.species)]
        # The title before the legend: legend_above lifts it above the legend's rows.
        self.title = ax.set_title(self._title(0), fontsize=10)
        legend_above(ax, [*handles, *species_handles(result.species, palette)])
        for art in [*self.robots, self.title, *([self.trails] if self.trails else [])]:
            art.set_animated(True)  # left out of the background, drawn per frame
        # legend_above laid the figure out (at its dpi): keep that layout, so that frames only
        # redraw and nothing shifts between them.
        fig.set_layout_engine("none")
        fig.canvas.draw()
        canvas = fig.canvas
        if not isinstance(canvas, FigureCanvasAgg):  # pragma: no cover - new_figure's canvas
            raise OutputError("animations need an Agg canvas")
        self.fig, self.canvas = fig, canvas
        self.size: tuple[int, int] = canvas.get_width_height()
        self.background = canvas.copy_from_bbox(fig.bbox)
        self.text = _TitleText.of(self.title, self.size[1])
        ground = terrain_colors([t.name for t in world.terrains]).values()
        #: Colours the GIF's palette keeps exactly (the robots' few pixels are not averaged).
        self.exact_colors = ["black", "white", *palette.values(), *ground]

    def _title(self, k: int) -> str:
        # The time changes in every frame, so no two frames are identical (a GIF writer merges
        # identical ones, and the number of frames is part of the contract).
        return f"t = {self.result.times[k]:6.2f} s   (iteration {self.result.samples[k]})"

    def frames(
        self, indices: NDArray[np.intp], progress: FrameProgress | None = None
    ) -> Iterator[Image.Image]:
        """The frames at the samples ``indices`` (increasing), as RGB images."""
        from PIL import Image

        positions = self.result.positions
        last = 0
        for done, k in enumerate(int(i) for i in indices):
            self.canvas.restore_region(self.background)
            if self.trails is not None and k > last:
                self.trails.set_segments(list(positions[last : k + 1].transpose(1, 0, 2)))
                self.fig.draw_artist(self.trails)
                self.background = self.canvas.copy_from_bbox(self.fig.bbox)
            last = k
            for line, mine in zip(self.robots, self.rows, strict=True):
                line.set_data(positions[k, mine, 0], positions[k, mine, 1])
                self.fig.draw_artist(line)
            text = self._title(k)
            if self.text is None:
                self.title.set_text(text)
                self.fig.draw_artist(self.title)
            rgba = Image.frombuffer("RGBA", self.size, self.canvas.buffer_rgba(), "raw")
            image = rgba.convert("RGB")
            if self.text is not None:
                self.text.draw(image, text)
            yield image
            if progress is not None:
                progress(done + 1, len(indices))


class _TitleText:
    """The title of a frame drawn by Pillow, in matplotlib's font, size, colour and place.

    matplotlib 3.11 renders text glyph by glyph in Python: a title costs about 3 ms, more than
    the rest of a blitted frame; FreeType through Pillow draws the same text in the same font
    in a tenth of that.
    """

    def __init__(self, font: Any, xy: tuple[float, float], fill: tuple[int, ...]) -> None:
        self.font, self.xy, self.fill = font, xy, fill

    @classmethod
    def of(cls, title: Text, height: int) -> _TitleText | None:
        """Pillow's drawing of ``title`` (laid out, on a canvas ``height`` pixels high), or
        None where Pillow cannot draw it as matplotlib does (its font is not a file FreeType
        reads, or Pillow was built without FreeType)."""
        from matplotlib import rcParams
        from matplotlib.colors import to_rgba
        from matplotlib.font_manager import findfont

        fig = title.get_figure(root=True)
        plain = not (title.get_usetex() or rcParams["text.usetex"]) and title.get_rotation() == 0
        placed = (title.get_horizontalalignment(), title.get_verticalalignment())
        if fig is None or not plain or placed != ("center", "baseline"):
            return None
        try:
            from PIL import ImageFont

            props = title.get_fontproperties()
            font = ImageFont.truetype(findfont(props), props.get_size_in_points() * fig.dpi / 72)
        except (ImportError, OSError, ValueError):  # pragma: no cover - Pillow without FreeType
            return None
        # matplotlib's y grows upwards, Pillow's downwards; the anchor "ms" is the middle of
        # the baseline, where matplotlib puts a title (ha center, va baseline).
        x, y = title.get_transform().transform(title.get_unitless_position())
        rgba = to_rgba(title.get_color(), title.get_alpha())
        fill = tuple(round(255 * c) for c in rgba[:3])
        return cls(font, (float(x), float(height - y)), fill)

    def draw(self, image: Image.Image, text: str) -> None:
        from PIL import ImageDraw

        ImageDraw.Draw(image).text(self.xy, text, font=self.font, fill=self.fill, anchor="ms")


def _write_gif(images: Iterator[Image.Image], path: Path, fps: int, colors: Sequence[str]) -> None:
    """The frames into a GIF with Pillow, on one palette for the whole run."""
    from PIL import Image

    first = next(images)
    # One palette for the whole run: no flicker between frames, and quantizing is cheap.
    palette = _palette(first, colors)

    def quantized(image: Image.Image) -> Image.Image:
        return image.quantize(palette=palette, dither=Image.Dither.NONE)

    # Pillow takes the frames as they come (a generator): each is drawn when the writer asks.
    quantized(first).save(
        path,
        save_all=True,
        append_images=(quantized(image) for image in images),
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


def _write_mp4(images: Iterator[Image.Image], path: Path, fps: int, size: tuple[int, int]) -> None:
    """The frames into an H.264 MP4 (yuv420p, which every player reads), through the ffmpeg of
    ``imageio-ffmpeg``. The frames are cropped to even sides, which yuv420p needs."""
    import imageio_ffmpeg

    width, height = size[0] // 2 * 2, size[1] // 2 * 2
    writer = imageio_ffmpeg.write_frames(
        str(path),
        (width, height),
        fps=fps,
        macro_block_size=2,
        ffmpeg_log_level="error",
        # half the encoding time of x264's default preset, and no larger a file for these
        output_params=["-preset", "veryfast"],
    )
    try:
        writer.send(None)  # finds ffmpeg and its H.264 encoder, and starts it
    except (RuntimeError, OSError) as exc:  # no working ffmpeg (IMAGEIO_FFMPEG_EXE, a platform)
        raise OSError(f"ffmpeg did not start: {exc}") from exc
    try:
        for image in images:
            if image.size != (width, height):
                image = image.crop((0, 0, width, height))
            writer.send(image.tobytes())
    finally:
        writer.close()  # waits for ffmpeg; on an interrupt, kills it
    if not path.is_file() or path.stat().st_size == 0:
        raise OutputError(f"{path}: ffmpeg wrote no video")
