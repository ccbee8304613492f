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
    from matplotlib.animation import FFMpegWriter

    with pytest.raises(OutputError, match=r"\.gif or \.mp4"):
        animate(run2, tmp_path / "run.avi")
    with pytest.raises(OutputError, match="does not exist"):
        animate(run2, tmp_path / "missing" / "run.gif")
    with pytest.raises(ArgumentError, match="max_frames"):
        animate(run2, tmp_path / "run.gif", max_frames=0)
    monkeypatch.setattr(FFMpegWriter, "isAvailable", classmethod(lambda cls: False))
    with pytest.raises(OutputError, match="ffmpeg"):
        animate(run2, tmp_path / "run.mp4")
    assert list(tmp_path.iterdir()) == []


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
