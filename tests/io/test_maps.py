"""Map terrains: label images and polygons, their errors, and grid/exact agreement."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import shapely
from PIL import Image

from terracover import (
    ArgumentError,
    Gaussian,
    ScenarioError,
    Species,
    TerrainSpec,
    build_world,
    make_partitioner,
)
from terracover.io.maps import load_label_image, raster_terrains, read_vector_map
from terracover.scenario.load import scenario_from_text
from terracover.world.arena import Arena

PHI = Gaussian([0.0, 0.0], [[0.3, 0.0], [0.0, 0.3]])
SPECIES = [Species("rabbit", ("ground",)), Species("turtle", ("ground", "water"))]
COLORS = {"ground": "#00ff00", "water": "#0000ff"}


def png(path: Path, labels: np.ndarray) -> Path:
    rgb = np.where(labels[..., None] == 0, [0, 255, 0], [0, 0, 255]).astype(np.uint8)
    Image.fromarray(rgb, "RGB").save(path)
    return path


def test_png_and_npy_give_the_same_terrains(tmp_path):
    labels = np.zeros((20, 32), dtype=np.intp)
    labels[:, 10:20] = 1  # a water band
    a, names_a = load_label_image(png(tmp_path / "m.png", labels), colors=COLORS)
    np.save(tmp_path / "m.npy", labels)
    b, names_b = load_label_image(tmp_path / "m.npy", values={"ground": 0, "water": 1})
    np.testing.assert_array_equal(a, b)
    assert names_a == names_b == ["ground", "water"]
    specs = raster_terrains(a, names_a, Arena())
    ground = next(s for s in specs if s.name == "ground")
    assert len(ground.components) == 2  # the two banks
    assert sum(c.area for c in ground.components) == pytest.approx(6.4 * 22 / 32)


def test_connectivity_4_and_8(tmp_path):
    labels = np.ones((4, 4), dtype=np.intp)
    labels[0, 0] = labels[1, 1] = 0  # two ground pixels touching at a corner
    four = raster_terrains(labels, ["ground", "water"], Arena(), connectivity=4)
    eight = raster_terrains(labels, ["ground", "water"], Arena(), connectivity=8)
    assert len(four[0].components) == 2 and len(eight[0].components) == 1
    with pytest.raises(ArgumentError, match="connectivity must be 4 or 8"):
        raster_terrains(labels, ["ground", "water"], Arena(), connectivity=6)
    with pytest.raises(ArgumentError, match="indices into names"):
        raster_terrains(labels, ["ground"], Arena())


def test_unknown_colour_names_a_pixel(tmp_path):
    path = tmp_path / "bad.png"
    rgb = np.zeros((4, 4, 3), dtype=np.uint8)
    rgb[..., 1] = 255
    rgb[2, 3] = [255, 0, 0]
    Image.fromarray(rgb, "RGB").save(path)
    with pytest.raises(
        ScenarioError,
        match=r"1 pixel\(s\) have a colour of no terrain, e.g. "
        r"#ff0000 at row 2, column 3",
    ):
        load_label_image(path, colors=COLORS)


def test_empty_terrain_and_unloadable_image(tmp_path):
    labels = np.zeros((4, 4), dtype=np.intp)
    with pytest.raises(ScenarioError, match="terrain 'water' has no pixel in the map"):
        raster_terrains(labels, ["ground", "water"], Arena())
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"not an image")
    with pytest.raises(ScenarioError, match="image does not load"):
        load_label_image(junk, colors=COLORS)
    with pytest.raises(ScenarioError, match="map file does not exist"):
        load_label_image(tmp_path / "missing.png", colors=COLORS)


def test_self_intersecting_polygon_is_refused(tmp_path):
    bowtie = {"type": "Polygon", "coordinates": [[[0, 0], [1, 1], [1, 0], [0, 1], [0, 0]]]}
    path = tmp_path / "bad.geojson"
    path.write_text(
        json.dumps(
            {
                "type": "FeatureCollection",
                "features": [
                    {"type": "Feature", "properties": {"terrain": "water"}, "geometry": bowtie}
                ],
            }
        )
    )
    with pytest.raises(ScenarioError, match="invalid polygon: Self-intersection"):
        read_vector_map(path)
    wkt = tmp_path / "bad.wkt"
    wkt.write_text("POLYGON ((0 0, 1 1, 1 0, 0 1, 0 0))")
    with pytest.raises(ScenarioError, match="invalid polygon"):
        read_vector_map(wkt)


def _collection(features: object) -> str:
    return json.dumps({"type": "FeatureCollection", "features": features})


def _feature(geometry: object) -> dict[str, object]:
    return {"type": "Feature", "properties": {"terrain": "water"}, "geometry": geometry}


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (_collection(5), "expected 'features' to be a list, found int"),
        (_collection([_feature({"type": "Bogus", "coordinates": []})]), "bad geometry"),
        (_collection([_feature(None)]), "bad geometry"),
        ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
        (b"\xff\xfe\x00", "not UTF-8 text"),
        (None, "cannot be read: Is a directory"),
    ],
    ids=["features-not-a-list", "unknown-type", "no-geometry", "deep", "binary", "folder"],
)
def test_a_broken_vector_map_is_a_scenario_error(tmp_path, text, message):
    path = tmp_path / "map.geojson"
    if text is None:
        path.mkdir()
    elif isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    with pytest.raises(ScenarioError, match=message) as info:
        read_vector_map(path)
    assert info.value.where is not None and str(path) in info.value.where


def test_polygon_with_a_hole(tmp_path):
    ring = shapely.Polygon(
        [(-1, -0.8), (1, -0.8), (1, 0.8), (-1, 0.8)],
        [[(-0.3, -0.3), (0.3, -0.3), (0.3, 0.3), (-0.3, 0.3)]],
    )
    path = tmp_path / "ring.wkt"
    path.write_text(ring.wkt)
    geom = read_vector_map(path)[""]
    world = build_world(
        [TerrainSpec("water", geometry=geom), TerrainSpec("ground", rest=True)], SPECIES, PHI
    )
    assert [a.name for a in world.atoms] == ["water.1", "ground.1", "ground.2"]
    assert world.atoms[0].area == pytest.approx(2.0 * 1.6 - 0.36)


def test_grid_and_exact_agree_on_a_rasterised_polygon_map():
    """The lake polygon, and the same lake rasterised at 2 mm, partitioned both ways."""
    water = read_vector_map(_lake())["water"]
    vector = build_world(
        [TerrainSpec("water", geometry=water), TerrainSpec("ground", rest=True)], SPECIES, PHI
    )
    nx, ny = 1600, 1000
    xs = -1.6 + 3.2 * (np.arange(nx) + 0.5) / nx
    ys = 1.0 - 2.0 * (np.arange(ny) + 0.5) / ny
    X, Y = np.meshgrid(xs, ys)
    labels = np.where(shapely.contains_xy(water, X, Y), 0, 1)
    raster = build_world(raster_terrains(labels, ["water", "ground"], Arena()), SPECIES, PHI)
    species = ["rabbit", "rabbit", "rabbit", "turtle", "turtle", "turtle"]
    p = np.array([[-1.4, 0.8], [1.3, -0.7], [1.0, 0.3], [0.0, 0.0], [-0.8, -0.2], [0.4, 0.85]])
    exact = make_partitioner(vector, "exact")(p, vector.locate(species, p))
    grid = make_partitioner(raster, "grid", shape=(nx, ny))(p, raster.locate(species, p))
    np.testing.assert_allclose(grid.mass, exact.mass, rtol=5e-3, atol=1e-4)
    assert np.max(np.linalg.norm(grid.centroid - exact.centroid, axis=1)) < 2e-3


def _lake() -> Path:
    return Path(__file__).resolve().parents[2] / "src/terracover/scenario/builtin/maps/lake.geojson"


def test_map_terrain_in_a_scenario_file(tmp_path):
    (tmp_path / "pond.wkt").write_text(
        "POLYGON ((-0.5 -0.5, 0.5 -0.5, 0.5 0.5, -0.5 0.5, -0.5 -0.5))"
    )
    text = (
        "name: pond\nterrains:\n  - {name: water, map: {file: pond.wkt}}\n"
        "  - {name: ground, rest: true}\n"
        "species: {rabbit: {terrains: [ground]}}\n"
        "density: {kind: uniform}\n"
        "team: [{species: rabbit, position: [1.0, 0.0]}]\n"
    )
    sc = scenario_from_text(text, str(tmp_path / "s.yaml"), tmp_path)
    assert sc.world.atoms[0].area == pytest.approx(1.0)
    assert sc.to_data()["terrains"][0] == {"name": "water", "map": {"file": "pond.wkt"}}
    bad = text.replace("pond.wkt", "nowhere.wkt")
    with pytest.raises(
        ScenarioError,
        match=r"s.yaml:3:\d+: terrains\[0\].map.file: "
        r"map file does not exist",
    ):
        scenario_from_text(bad, str(tmp_path / "s.yaml"), tmp_path)
