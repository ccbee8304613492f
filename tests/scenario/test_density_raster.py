"""``density: {kind: raster}``: reading, located errors, round trip, and both backends."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from terracover.errors import ScenarioError
from terracover.io.density_maps import READERS, read_density_raster
from terracover.partition import make_partitioner
from terracover.scenario.load import load_scenario
from terracover.scenario.parse import parse_scenario
from terracover.scenario.yamlsource import load_yaml
from terracover.world.arena import Arena
from terracover.world.raster_density import RasterDensity

HEAD = """\
name: heat
arena: {xmin: -1.6, xmax: 1.6, ymin: -1.0, ymax: 1.0}
terrains:
  - {name: ground, rest: true}
species:
  rabbit: {terrains: [ground]}
team:
  - {species: rabbit, position: [-0.5, 0.2]}
  - {species: rabbit, position: [0.7, -0.3]}
  - {species: rabbit, position: [0.1, 0.6]}
"""


def _heat() -> np.ndarray:
    v = np.full((40, 64), 0.5)
    v[5:15, 8:30] = 4.0
    v[25:35, 40:60] = 9.0
    return v


def _write(tmp_path: Path, density: str) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(HEAD + density, encoding="utf-8")
    return path


def _error(path: Path) -> str:
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    return str(info.value)


def test_npy_and_png_give_the_same_density(tmp_path: Path) -> None:
    v = _heat()
    np.save(tmp_path / "heat.npy", v)
    Image.fromarray((v * 20).astype(np.uint8), mode="L").save(tmp_path / "heat.png")
    a = load_scenario(_write(tmp_path, "density: {kind: raster, file: heat.npy}\n"))
    b = load_scenario(_write(tmp_path, "density: {kind: raster, file: heat.png}\n"))
    assert isinstance(a.density, RasterDensity) and a.density.extent == a.arena
    np.testing.assert_array_equal(a.density.values * 20, b.density.values)
    # Row 0 is the top: the 9.0 block is bottom right.
    assert a.density([[1.2, -0.6]])[0] == 9.0 and a.density([[-1.0, 0.6]])[0] == 4.0


def test_extent_and_round_trip(tmp_path: Path) -> None:
    np.save(tmp_path / "heat.npy", _heat())
    text = "density:\n  kind: raster\n  file: heat.npy\n  extent: {xmin: -1.0, xmax: 1.0}\n"
    s = load_scenario(_write(tmp_path, text))
    assert s.density.extent == Arena(-1.0, 1.0, -1.0, 1.0)
    assert s.density([[1.3, 0.0]])[0] == 0.0  # outside the extent
    data = s.to_data()
    assert data["density"] == {
        "kind": "raster",
        "file": "heat.npy",
        "extent": {"xmin": -1.0, "xmax": 1.0},
    }
    again = tmp_path / "again.yaml"
    again.write_text(yaml.safe_dump(data), encoding="utf-8")
    assert load_scenario(again).density == s.density


def test_both_backends_integrate_the_raster(tmp_path: Path) -> None:
    np.save(tmp_path / "heat.npy", _heat())
    s = load_scenario(_write(tmp_path, "density: {kind: raster, file: heat.npy}\n"))
    world = s.world
    pos = np.array([r.position for r in s.team])
    access = world.locate([r.species for r in s.team], pos)
    exact = make_partitioner(world, "exact")(pos, access)
    total = s.density.total_mass
    assert abs(exact.mass.sum() - total) <= 1e-12 * total
    # The grid integrates the pixels exactly over its own cells, aligned with them or not.
    for shape in ((320, 200), (123, 77)):
        grid = make_partitioner(world, "grid", shape=shape)(pos, access)
        assert abs(grid.mass.sum() - total) <= 1e-12 * total
        np.testing.assert_allclose(grid.centroid, exact.centroid, atol=2e-2)


@pytest.mark.parametrize(
    ("make", "words"),
    [
        (None, "density.file: density file does not exist"),
        (lambda p: np.save(p / "heat.npy", np.ones(5)), "expected a 2-D array of real numbers"),
        (
            lambda p: np.save(p / "heat.npy", np.array([[1.0, -2.0]])),
            "heat.npy: raster density values must be >= 0, found -2.0 at row 0, column 1",
        ),
        (
            lambda p: np.save(p / "heat.npy", np.array([[1.0], [np.nan]])),
            "must be finite, found nan at row 1, column 0",
        ),
        (lambda p: (p / "heat.npy").write_text("nope"), "not a readable .npy array"),
    ],
)
def test_bad_files_are_located_at_density_file(tmp_path: Path, make, words: str) -> None:
    if make is not None:
        make(tmp_path)
    message = _error(_write(tmp_path, "density:\n  kind: raster\n  file: heat.npy\n"))
    assert "s.yaml:" in message and "density.file" in message and words in message, message


def test_colour_and_unknown_files_are_refused(tmp_path: Path) -> None:
    rgb = np.zeros((4, 4, 3), dtype=np.uint8)
    rgb[1, 2] = (200, 10, 10)
    Image.fromarray(rgb, mode="RGB").save(tmp_path / "heat.png")
    message = _error(_write(tmp_path, "density: {kind: raster, file: heat.png}\n"))
    assert "expected a grayscale image, found the colour #c80a0a at row 1, column 2" in message
    (tmp_path / "heat.txt").write_text("1 2 3")
    message = _error(_write(tmp_path, "density: {kind: raster, file: heat.txt}\n"))
    assert "expected a density raster ending in .png, .npy, .tif, .tiff" in message
    # GeoTIFF goes to its one reader, which is terracover.geo's.
    (tmp_path / "heat.tif").write_bytes(b"II*\x00")
    message = _error(_write(tmp_path, "density: {kind: raster, file: heat.tif}\n"))
    assert "GeoTIFF" in message and "density.file" in message
    assert READERS[".tif"] is READERS[".tiff"]


def test_a_raster_outside_the_arena_has_no_mass_there(tmp_path: Path) -> None:
    np.save(tmp_path / "heat.npy", _heat())
    text = "density:\n  kind: raster\n  file: heat.npy\n  extent: {xmin: 5, xmax: 6}\n"
    assert "expected a density with mass in the arena" in _error(_write(tmp_path, text))


def test_bad_extent_and_unknown_keys(tmp_path: Path) -> None:
    np.save(tmp_path / "heat.npy", _heat())
    text = "density:\n  kind: raster\n  file: heat.npy\n  extent: {xmin: 1, xmax: 0}\n"
    assert "density.extent" in _error(_write(tmp_path, text))
    text = "density:\n  kind: raster\n  file: heat.npy\n  colours: 3\n"
    assert "unknown key 'colours'" in _error(_write(tmp_path, text))


def test_without_a_file_to_be_relative_to(tmp_path: Path) -> None:
    located = load_yaml(HEAD + "density: {kind: raster, file: heat.npy}\n", "<text>")
    with pytest.raises(ScenarioError, match="need a scenario file to be relative to"):
        parse_scenario(located)


def test_sixteen_bit_png(tmp_path: Path) -> None:
    v = np.array([[0, 1000], [65535, 7]], dtype=np.uint16)
    Image.fromarray(v).save(tmp_path / "h.png")
    assert read_density_raster(tmp_path / "h.png").values.tolist() == [[0, 1000], [65535, 7]]
