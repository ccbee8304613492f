"""The plotting layer: figures of Fig. 6/7, the partition figure, the animation, lazy imports."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from PIL import Image

from terracover.errors import ArgumentError, OutputError
from terracover.partition import make_partitioner
from terracover.scenario.load import load_scenario
from terracover.simulate import Result, simulate_world
from terracover.viz import (
    SPECIES_COLORS,
    TERRAIN_COLORS,
    animate,
    frame_indices,
    plot_cost,
    plot_final,
    plot_initial,
    plot_partition,
    plot_world,
    save_figures,
    species_colors,
    terrain_colors,
    video_available,
)

SRC = Path(__file__).resolve().parents[2] / "src"
STEPS = 30


def _run(name: str, steps: int = STEPS, **options: object) -> Result:
    sc = load_scenario(name)
    config = dataclasses.replace(sc.simulation, steps=steps, **options)
    return simulate_world(
        sc.world,
        sc.species_of_team,
        sc.positions,
        gain=sc.gains,
        config=config,
        filter_config=sc.filter,
    )


@pytest.fixture(scope="module")
def run2() -> Result:
    return _run("paper-exp2")


@pytest.fixture(scope="module")
def run1() -> Result:
    return _run("paper-exp1")


def _by_gid(fig: Figure, gid: str) -> list:
    return [a for a in fig.findobj() if a.get_gid() == gid]


def _robot_count(fig: Figure, gid: str = "robots") -> int:
    return sum(len(c.get_offsets()) for c in _by_gid(fig, gid))


def test_import_does_not_load_matplotlib() -> None:
    code = (
        "import terracover, terracover.viz, terracover.simulate; import sys; "
        "assert 'matplotlib' not in sys.modules, 'matplotlib was imported'"
    )
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=False
    )
    assert out.returncode == 0, out.stderr


def test_palettes() -> None:
    sp = species_colors(["turtle", "rabbit", "frog", "newt"])
    assert sp["rabbit"] == SPECIES_COLORS["rabbit"]
    assert sp["turtle"] == SPECIES_COLORS["turtle"]
    assert len(set(sp.values())) == 4
    assert species_colors(["rabbit"], {"rabbit": "black"}) == {"rabbit": "black"}
    tc = terrain_colors(["water", "ground", "sand", "mud"])
    assert tc["ground"] == TERRAIN_COLORS["ground"] and tc["water"] == TERRAIN_COLORS["water"]
    assert len(set(tc.values())) == 4


def test_plot_world(run2: Result) -> None:
    world = run2.world
    fig = plot_world(world)
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    for t in world.terrains:
        (patch,) = _by_gid(fig, f"terrain:{t.name}")
        assert patch.get_facecolor() == to_rgba(terrain_colors([t.name])[t.name])
    assert len(_by_gid(fig, "density")) == 1
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["ground", "water"]
    assert ax.get_xlim() == (world.arena.xmin, world.arena.xmax)
    assert ax.get_ylim() == (world.arena.ymin, world.arena.ymax)
    assert ax.get_aspect() == 1.0
    assert len(fig.axes) == 2  # the axes and the density's colour bar
    fig.canvas.draw()


def test_plot_world_into_axes_without_density(run2: Result) -> None:
    fig = Figure()
    ax = fig.add_subplot()
    assert plot_world(run2.world, ax, density=False) is fig
    assert _by_gid(fig, "density") == []
    assert len(fig.axes) == 1


def test_plot_initial(run2: Result) -> None:
    fig = plot_initial(run2, labels=True)
    assert _robot_count(fig) == run2.n
    offsets = np.concatenate([c.get_offsets() for c in _by_gid(fig, "robots")])
    assert sorted(map(tuple, offsets)) == sorted(map(tuple, run2.positions[0]))
    rabbits = [c for c in _by_gid(fig, "robots") if c.get_label() == "rabbit"]
    assert tuple(rabbits[0].get_facecolor()[0]) == to_rgba(SPECIES_COLORS["rabbit"])
    assert len(_by_gid(fig, "robot-label")) == run2.n
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert legend == ["ground", "water", "rabbit", "turtle"]


def test_plot_initial_from_scenario() -> None:
    sc = load_scenario("paper-exp1")
    fig = plot_initial(sc, cells=True)  # no run: nothing to outline
    assert _robot_count(fig) == len(sc.team)
    assert _by_gid(fig, "cells") == []


def test_plot_final(run2: Result) -> None:
    fig = plot_final(run2)
    lines = _by_gid(fig, "trajectory")
    assert len(lines) == run2.n
    assert all(len(line.get_xdata()) == run2.steps + 1 for line in lines)
    assert _robot_count(fig) == run2.n
    assert _robot_count(fig, "start") == run2.n
    assert _robot_count(fig, "centroids") == run2.n
    assert len(_by_gid(fig, "cells")) == run2.n
    fig.canvas.draw()


def test_plot_final_grid_backend() -> None:
    res = _run("paper-exp2", steps=3, backend="grid", grid_shape=(160, 100))
    fig = plot_final(res)
    (cells,) = _by_gid(fig, "cells")  # the raster of cell boundaries
    assert cells.get_array().shape[:2] == (100, 160)
    assert _robot_count(fig) == res.n


def test_plot_cost(run2: Result) -> None:
    fig = plot_cost(run2)
    (drive,) = _by_gid(fig, "cost:capable")
    (other,) = _by_gid(fig, "cost:paper")
    assert len(drive.get_ydata()) == run2.steps + 1
    np.testing.assert_array_equal(drive.get_ydata(), run2.cost["capable"])
    np.testing.assert_array_equal(drive.get_xdata(), np.arange(run2.steps + 1))
    assert drive.get_linestyle() == "-" and other.get_linestyle() == "--"
    assert fig.axes[0].get_yscale() == "linear"
    assert plot_cost(run2, log=True).axes[0].get_yscale() == "log"


def test_plot_partition_exact(run2: Result) -> None:
    world = run2.world
    p = run2.positions[0]
    paper = make_partitioner(world, "exact", "paper")(p, run2.access)
    fig = plot_partition(paper, world)
    assert len(_by_gid(fig, "cells")) == run2.n
    assert len(_by_gid(fig, "unowned")) == 1  # experiment 2 leaves mass to nobody
    assert _robot_count(fig) == run2.n
    assert _robot_count(fig, "centroids") == run2.n
    capable = make_partitioner(world, "exact", "capable")(p, run2.access)
    assert _by_gid(plot_partition(capable, world), "unowned") == []


def test_plot_partition_grid(run2: Result) -> None:
    world = run2.world
    part = make_partitioner(world, "grid", "paper", shape=(160, 100))(
        run2.positions[0], run2.access
    )
    fig = plot_partition(part, world)  # the raster shape is inferred from the arena
    (cells,) = _by_gid(fig, "cells")
    assert cells.get_array().shape[:2] == (100, 160)
    assert _robot_count(fig) == run2.n


def test_figures_are_not_kept_by_pyplot(run1: Result) -> None:
    before = plt.get_fignums()
    plot_world(run1.world)
    plot_final(run1)
    assert plt.get_fignums() == before


def test_save_figures(run1: Result, tmp_path: Path) -> None:
    paths = save_figures(run1, tmp_path)
    assert [p.name for p in paths] == ["initial.png", "final.png", "cost.png"]
    for p in paths:
        data = p.read_bytes()
        assert data.startswith(b"\x89PNG") and len(data) > 10_000
        with Image.open(p) as im:
            assert im.size[0] > 600
    with pytest.raises(OutputError, match="no such folder"):
        save_figures(run1, tmp_path / "missing")


def test_frame_indices() -> None:
    assert frame_indices(31, 10).tolist()[::9] == [0, 30]
    for samples in (1, 2, 7, 31, 1001):
        for most in (1, 2, 5, 200):
            idx = frame_indices(samples, most)
            assert len(idx) == min(samples, most)
            assert len(np.unique(idx)) == len(idx)
            assert idx[-1] == samples - 1


@pytest.mark.parametrize("max_frames", [10, 200])
def test_animate_gif(run2: Result, tmp_path: Path, max_frames: int) -> None:
    out = animate(run2, tmp_path / "run.gif", max_frames=max_frames, fps=10, dpi=50)
    assert out == tmp_path / "run.gif"
    with Image.open(out) as im:
        assert im.format == "GIF"
        assert im.n_frames == min(max_frames, run2.steps + 1)
        assert im.info["duration"] == 100
    assert [p.name for p in tmp_path.iterdir()] == ["run.gif"]  # no partial file left


def test_animate_errors(run2: Result, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib

    # the module (terracover.viz.animate is the function of the same name)
    animate_module = importlib.import_module("terracover.viz.animate")

    with pytest.raises(OutputError, match=r"\.gif or \.mp4"):
        animate(run2, tmp_path / "run.avi")
    with pytest.raises(OutputError, match="does not exist"):
        animate(run2, tmp_path / "missing" / "run.gif")
    with pytest.raises(ArgumentError, match="max_frames"):
        animate(run2, tmp_path / "run.gif", max_frames=0)
    monkeypatch.setattr(animate_module, "video_available", lambda: False)
    with pytest.raises(OutputError, match=r"video extra \(pip install 'terracover\[video\]'"):
        animate(run2, tmp_path / "run.mp4")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(not video_available(), reason="the video extra (imageio-ffmpeg) is absent")
def test_mp4_without_a_working_ffmpeg_is_an_output_error(
    run2: Result, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("IMAGEIO_FFMPEG_EXE", str(tmp_path / "no-ffmpeg"))
    with pytest.raises(OutputError, match=r"run\.mp4: cannot write the animation: ffmpeg did not"):
        animate(run2, tmp_path / "run.mp4", max_frames=3)
    assert list(tmp_path.iterdir()) == []


def _frames(path: Path) -> list[np.ndarray]:
    with Image.open(path) as im:
        out = []
        for k in range(im.n_frames):
            im.seek(k)
            out.append(np.asarray(im.convert("RGB")).astype(int))
    return out


def _reference_frame(result: Result, k: int, dpi: float, *, moving: bool = True) -> np.ndarray:
    """Frame ``k`` of the animation drawn the plain way: every artist anew, the trails whole,
    no blitting (``moving`` False: without the trails and robots)."""
    from matplotlib.lines import Line2D

    from terracover.viz.drawing import (
        draw_world,
        legend_above,
        map_figsize,
        new_figure,
        species_handles,
    )

    fig, ax = new_figure(map_figsize(result.world))
    palette = species_colors(result.world.species_names)
    handles = draw_world(ax, result.world)
    p = result.positions
    if moving:
        for i in range(result.n):
            color = palette[result.species[i]]
            ax.add_line(Line2D(p[: k + 1, i, 0], p[: k + 1, i, 1], color=color, lw=1.2, zorder=4))
        colors = [palette[s] for s in result.species]
        ax.scatter(*p[k].T, s=60, c=colors, edgecolors="white", linewidths=1.0, zorder=6)
    ax.set_title(f"t = {result.times[k]:6.2f} s   (iteration {k})", fontsize=10)
    legend_above(ax, [*handles, *species_handles(result.species, palette)])
    fig.set_dpi(dpi)
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_animation_frames_are_the_figure_drawn_whole(
    run2: Result, tmp_path: Path, suffix: str
) -> None:
    """Blitting draws the world once and the trails a stretch per frame: a frame must still show
    what drawing every artist anew shows (the world, the trails whole, the robots, the title)."""
    if suffix == ".mp4" and not video_available():
        pytest.skip("the video extra (imageio-ffmpeg) is not installed")
    out = animate(run2, tmp_path / f"run{suffix}", max_frames=12, dpi=60)
    frames = _frames(out) if suffix == ".gif" else _video_frames(out)
    assert len(frames) == 12
    for k, frame in ((0, frames[0]), (run2.steps, frames[-1])):
        ref = _reference_frame(run2, k, dpi=60)
        bare = _reference_frame(run2, k, dpi=60, moving=False)
        h, w = frame.shape[:2]  # an MP4's frame is cropped to even sides
        ref, bare = ref[:h, :w], bare[:h, :w]
        # Beyond a palette's or a codec's rounding, and a pixel's shift (markers and text
        # land on the pixel grid a little differently when drawn alone).
        apart = _nearest_difference(frame, ref) > (80 if suffix == ".gif" else 110)
        assert apart.mean() < 0.005, (k, apart.mean())
        # What moves (the robots, and the trails so far: the pixels where they change the
        # figure) is there; at the last frame the trails are the most of it.
        moving = np.abs(ref - bare).max(axis=2) > 100
        assert moving.sum() > 200
        assert apart[moving].mean() < 0.05, (k, apart[moving].mean())


def _nearest_difference(frame: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Per pixel of ``ref``, the smallest difference to ``frame`` within one pixel of it."""
    h, w = ref.shape[:2]
    padded = np.pad(frame, ((1, 1), (1, 1), (0, 0)), mode="edge")
    return np.min(
        [
            np.abs(padded[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w] - ref).max(axis=2)
            for dy in (-1, 0, 1)
            for dx in (-1, 0, 1)
        ],
        axis=0,
    )


def _video_frames(path: Path) -> list[np.ndarray]:
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = reader.__next__()
    w, h = meta["size"]
    return [np.frombuffer(f, np.uint8).reshape(h, w, 3).astype(int) for f in reader]


def test_animation_progress_counts_every_frame(run2: Result, tmp_path: Path) -> None:
    calls: list[tuple[int, int]] = []
    animate(run2, tmp_path / "run.gif", max_frames=7, dpi=40, progress=lambda *a: calls.append(a))
    assert calls == [(k, 7) for k in range(1, 8)]


def _placed(ax) -> list[tuple[float, ...]]:
    """Where the axes, its title and its legend are (pixels: x, y, width, height)."""
    return [tuple(a.get_window_extent().bounds) for a in (ax, ax.title, ax.get_legend())]


def test_save_figures_progress_and_its_one_layout(run1: Result, tmp_path: Path) -> None:
    """save_figures keeps the layout made when the legend was placed: laying the figure out
    again (what savefig would do) moves nothing by more than a pixel."""
    from terracover.viz.drawing import map_figsize, new_figure

    calls: list[tuple[int, int]] = []
    save_figures(run1, tmp_path, progress=lambda *a: calls.append(a))
    assert calls == [(1, 3), (2, 3), (3, 3)]
    for make in (plot_initial, plot_final):
        fig, ax = new_figure(map_figsize(run1.world), dpi=150)
        make(run1, ax)
        kept = _placed(ax)
        fig.canvas.draw()  # the layout engine runs again
        np.testing.assert_allclose(kept, _placed(ax), atol=1.5)
        (_, y, _, h), title, legend = kept
        assert title[1] >= legend[1] + legend[3] and legend[1] >= y + h
        assert title[1] + title[3] <= fig.bbox.y1
    with Image.open(tmp_path / "final.png") as im:
        assert im.size == (round(6.4 * 150), round(map_figsize(run1.world)[1] * 150))


@pytest.fixture(scope="module")
def busy() -> Result:
    """3 terrains and 3 species: the docs' example scenario, a few steps."""
    from terracover.scenario.load import scenario_from_text
    from terracover.simulate import simulate

    docs = (SRC.parent / "docs" / "scenarios.md").read_text("utf-8")
    sc = scenario_from_text(docs.split("```yaml\n")[1].split("```", 1)[0], "pond.yaml")
    return simulate(sc, steps=3)


@pytest.mark.parametrize("plot", ["initial", "final", "partition"])
def test_the_title_stays_clear_of_a_two_row_legend(busy: Result, plot: str) -> None:
    if plot == "partition":
        fig = plot_partition(busy.final, busy.world, title="cells")
    else:
        fig = {"initial": plot_initial, "final": plot_final}[plot](busy)
    fig.canvas.draw()
    ax = fig.axes[0]
    legend = ax.get_legend().get_window_extent()
    title = ax.title.get_window_extent()
    assert legend.height > 20  # two rows of entries here
    assert title.y0 >= legend.y1, (title, legend)
    assert legend.x0 >= fig.bbox.x0 and legend.x1 <= fig.bbox.x1


def test_the_legend_swatches_are_the_colours_the_terrains_show(busy: Result) -> None:
    """Each swatch is its terrain's colour as drawn (alpha, under the faint density tint)."""
    from matplotlib.colors import to_rgb

    from terracover.viz.drawing import shown_color

    names = [t.name for t in busy.world.terrains]
    for fig, alpha in [
        (plot_initial(busy), 1.0),
        (plot_partition(busy.final, busy.world, density=True), 0.45),
    ]:
        patches = fig.axes[0].get_legend().get_patches()
        for t, patch in zip(busy.world.terrains, patches, strict=False):
            (drawn,) = _by_gid(fig, f"terrain:{t.name}")
            assert patch.get_label() == t.name
            expected = shown_color(terrain_colors(names)[t.name], drawn.get_alpha() or 1.0)
            assert to_rgb(patch.get_facecolor()) == pytest.approx(expected)
            assert (drawn.get_alpha() or 1.0) == alpha
