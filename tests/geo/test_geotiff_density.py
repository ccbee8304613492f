"""A density from a GeoTIFF: placed in a geographic site's frame, the same as its array."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from terracover.errors import ScenarioError
from terracover.geo import GeoFrame, write_geotiff
from terracover.scenario.load import scenario_from_text
from terracover.world.raster_density import RasterDensity

pytest.importorskip("pyproj")
pytest.importorskip("rasterio")

ORIGIN = (2.35, 48.85)  # lon, lat
ARENA = "arena: {xmin: -1.6, xmax: 1.6, ymin: -1.0, ymax: 1.0}\n"
BODY = """terrains:
  - {name: ground, rest: true}
species:
  rabbit: {terrains: [ground]}
team:
  - {species: rabbit, position: [-1.0, 0.5]}
  - {species: rabbit, position: [1.0, -0.5]}
"""
GEO = f"geo: {{crs: utm, lon: {ORIGIN[0]}, lat: {ORIGIN[1]}}}\n"


def _heat() -> np.ndarray:
    rng = np.random.default_rng(3)
    return rng.uniform(0.0, 5.0, (40, 64))


def _scenario(folder: Path, head: str, density: str):
    text = "name: d\n" + head + ARENA + BODY + density
    return scenario_from_text(text, "d.yaml", base=folder)


def test_a_geotiff_density_in_the_frames_crs_is_its_array_on_its_extent(tmp_path: Path) -> None:
    frame = GeoFrame("utm", *ORIGIN)
    e0, n0 = frame.offset
    heat = _heat()
    # 5 cm pixels, the top-left corner at frame (-1.6, 1.0): the arena exactly.
    write_geotiff(
        tmp_path / "heat.tif", heat, (0.05, 0.0, e0 - 1.6, 0.0, -0.05, n0 + 1.0), frame.projected
    )
    np.save(tmp_path / "heat.npy", heat)
    geo = _scenario(tmp_path, GEO, "density: {kind: raster, file: heat.tif}\n")
    plain = _scenario(tmp_path, "", "density: {kind: raster, file: heat.npy}\n")
    assert isinstance(geo.density, RasterDensity)
    for k in ("xmin", "xmax", "ymin", "ymax"):
        assert getattr(geo.density.extent, k) == pytest.approx(
            getattr(plain.density.extent, k), abs=1e-6
        )
    q = np.random.default_rng(4).uniform([-1.59, -0.99], [1.59, 0.99], (500, 2))
    np.testing.assert_allclose(geo.density(q), plain.density(q))


def test_a_geotiff_density_in_another_crs_or_without_geo_is_refused(tmp_path: Path) -> None:
    write_geotiff(
        tmp_path / "lonlat.tif",
        _heat(),
        (1e-5, 0.0, ORIGIN[0] - 2e-5, 0.0, -1e-5, ORIGIN[1] + 1e-5),
        "EPSG:4326",
    )
    with pytest.raises(ScenarioError) as info:
        _scenario(tmp_path, GEO, "density: {kind: raster, file: lonlat.tif}\n")
    message = str(info.value)
    assert "density.file" in message and "EPSG:4326" in message and "geo.crs" in message
    with pytest.raises(ScenarioError, match="needs a 'geo' section"):
        _scenario(tmp_path, "", "density: {kind: raster, file: lonlat.tif}\n")
