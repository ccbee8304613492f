"""Geographic sites: lon/lat and projected maps give the same world; bad maps are refused."""

from __future__ import annotations

import json
import sys
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
import shapely

import terracover as tc
from terracover.errors import ScenarioError
from terracover.geo import GEO_EXTRA, GeoFrame, read_geotiff, write_geotiff
from terracover.io.results import summary_data
from terracover.io.trajectory import TrajectoryWriter, read_trajectory
from terracover.scenario.load import scenario_from_text

pyproj = pytest.importorskip("pyproj")

ORIGIN = (2.35, 48.85)  # lon, lat
LAKE = resources.files("terracover.scenario") / "builtin" / "maps" / "lake.geojson"
BUILTIN = resources.files("terracover.scenario") / "builtin"

BODY = """
species:
  rabbit: {terrains: [ground]}
  turtle: {terrains: [ground, water]}
density: {kind: gaussian, mean: [0.0, 0.0], covariance: [[0.3, 0.0], [0.0, 0.3]]}
team:
  - {species: rabbit, position: [-1.4, 0.8]}
  - {species: rabbit, position: [1.3, -0.7]}
  - {species: turtle, position: [0.0, 0.0]}
  - {species: turtle, position: [-0.8, -0.2]}
"""


def _lake_in(path: Path, move, crs: str | None = None) -> None:
    """lake.geojson (arena metres) written with every vertex moved by ``move``."""
    data = json.loads(LAKE.read_text(encoding="utf-8"))
    for feat in data["features"]:
        geom = shapely.geometry.shape(feat["geometry"])
        feat["geometry"] = shapely.transform(geom, move).__geo_interface__
    if crs is not None:
        data["crs"] = {"type": "name", "properties": {"name": crs}}
    path.write_text(json.dumps(data), encoding="utf-8")


def _scenario(folder: Path, geo: str, file: str, arena: str = "") -> tc.Scenario:
    text = f"""name: geo-lake
{geo}
{arena}
terrains:
  - {{name: water, map: {{file: {file}}}}}
  - {{name: ground, rest: true}}
{BODY}"""
    return scenario_from_text(text, "geo-lake.yaml", base=folder)


def _same_world(a: tc.Scenario, b: tc.Scenario, tol: float) -> None:
    wa, wb = a.world, b.world
    for k in ("xmin", "xmax", "ymin", "ymax"):
        assert getattr(wa.arena, k) == pytest.approx(getattr(wb.arena, k), abs=tol)
    assert [t.name for t in wa.terrains] == [t.name for t in wb.terrains]
    for ta, tb in zip(wa.terrains, wb.terrains, strict=True):
        assert shapely.hausdorff_distance(ta.geometry, tb.geometry) < tol
        assert len(ta.components) == len(tb.components)
    assert [d.name for d in wa.domains] == [d.name for d in wb.domains]
    assert a.locate_team().tolist() == b.locate_team().tolist()


@pytest.mark.parametrize("crs", ["local", "utm"])
def test_the_same_site_in_lonlat_and_in_metres_is_the_same_world(tmp_path: Path, crs: str) -> None:
    frame = GeoFrame(crs, *ORIGIN)
    _lake_in(tmp_path / "lonlat.geojson", frame.to_lonlat)
    projected = frame.projected
    urn = projected.replace("EPSG:", "urn:ogc:def:crs:EPSG::") if crs == "utm" else projected
    _lake_in(tmp_path / "metres.geojson", lambda p: p + frame.offset, urn)
    geo = f"geo: {{crs: {crs}, lon: {ORIGIN[0]}, lat: {ORIGIN[1]}}}"
    arena = "arena: {xmin: -1.6, xmax: 1.6, ymin: -1.0, ymax: 1.0}"
    from_lonlat = _scenario(tmp_path, geo, "lonlat.geojson", arena)
    from_metres = _scenario(tmp_path, geo, "metres.geojson", arena)
    plain = _scenario(tmp_path, "", str(LAKE), arena)
    assert from_lonlat.frame is not None and from_lonlat.world.frame == from_lonlat.frame
    _same_world(from_lonlat, from_metres, 1e-6)
    _same_world(from_lonlat, plain, 1e-6)
    # The frame's own CRS passes through: only the origin's shift, to the last bits.
    water = next(t for t in from_metres.world.terrains if t.name == "water")
    ref = next(t for t in plain.world.terrains if t.name == "water")
    assert shapely.hausdorff_distance(water.geometry, ref.geometry) < 1e-9


def test_the_origin_and_the_arena_default_to_the_maps(tmp_path: Path) -> None:
    frame = GeoFrame("local", *ORIGIN)
    _lake_in(tmp_path / "lonlat.geojson", frame.to_lonlat)
    s = _scenario(tmp_path, "geo: {margin: 0.1}", "lonlat.geojson")
    assert s.frame is not None
    lon, lat = s.frame.origin
    water = shapely.unary_union(
        [shapely.geometry.shape(f["geometry"]) for f in json.loads(LAKE.read_text())["features"]]
    )
    ll = frame.to_lonlat(shapely.get_coordinates(water))
    assert (lon, lat) == pytest.approx(tuple(0.5 * (ll.min(0) + ll.max(0))), abs=1e-12)
    x0, y0, x1, y1 = s.world.terrains[0].geometry.bounds
    a = s.arena
    assert (a.xmin, a.ymin, a.xmax, a.ymax) == pytest.approx(
        (x0 - 0.1, y0 - 0.1, x1 + 0.1, y1 + 0.1)
    )


def test_the_arena_as_a_lonlat_box(tmp_path: Path) -> None:
    frame = GeoFrame("local", *ORIGIN)
    _lake_in(tmp_path / "lonlat.geojson", frame.to_lonlat)
    (w, s_), (e, n) = frame.to_lonlat([[-1.6, -1.0], [1.6, 1.0]]).tolist()
    area = f"{{west: {w!r}, east: {e!r}, south: {s_!r}, north: {n!r}}}"
    geo = f"geo: {{lon: {ORIGIN[0]}, lat: {ORIGIN[1]}, area: {area}}}"
    s = _scenario(tmp_path, geo, "lonlat.geojson")
    assert (s.arena.xmin, s.arena.xmax, s.arena.ymin, s.arena.ymax) == pytest.approx(
        (-1.6, 1.6, -1.0, 1.0), abs=1e-3
    )


def test_a_geojson_in_metres_without_its_crs_is_refused(tmp_path: Path) -> None:
    frame = GeoFrame("utm", *ORIGIN)
    _lake_in(tmp_path / "metres.geojson", lambda p: p + frame.offset)  # no 'crs' member
    with pytest.raises(ScenarioError) as info:
        _scenario(tmp_path, "geo: {crs: utm}", "metres.geojson")
    msg = str(info.value)
    assert "terrains[0].map.file" in msg
    assert "not longitude/latitude (longitude 4" in msg and "RFC 7946" in msg


def test_a_map_outside_the_arena_is_refused(tmp_path: Path) -> None:
    frame = GeoFrame("local", *ORIGIN)
    _lake_in(tmp_path / "lonlat.geojson", frame.to_lonlat)
    arena = "arena: {xmin: 100.0, xmax: 103.2, ymin: 100.0, ymax: 102.0}"
    with pytest.raises(ScenarioError) as info:
        _scenario(tmp_path, f"geo: {{lon: {ORIGIN[0]}, lat: {ORIGIN[1]}}}", "lonlat.geojson", arena)
    assert "terrains[0].map.file" in str(info.value)
    assert "does not overlap the arena" in str(info.value)


def test_a_crs_in_degrees_is_refused_as_the_frame(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError) as info:
        _scenario(tmp_path, "geo: {crs: 'EPSG:4326'}", "x.geojson")
    assert "geo.crs" in str(info.value) and "not projected" in str(info.value)


def test_a_geotiff_label_map_in_utm_passes_through(tmp_path: Path) -> None:
    frame = GeoFrame("utm", *ORIGIN)
    labels = np.zeros((20, 32), dtype=np.uint8)
    labels[5:15, 8:20] = 7  # water
    e0, n0 = frame.offset
    write_geotiff(
        tmp_path / "site.tif", labels, (0.1, 0.0, e0 - 1.6, 0.0, -0.1, n0 + 1.0), frame.projected
    )
    assert read_geotiff(tmp_path / "site.tif").crs == frame.projected
    np.save(tmp_path / "site.npy", labels)
    raster = "raster: {{file: {}, values: {{ground: 0, water: 7}}}}"
    body = BODY.replace("[-0.8, -0.2]", "[-0.5, -0.3]").replace("[0.0, 0.0]}", "[0.0, 0.2]}")
    geo = scenario_from_text(
        f"name: g\ngeo: {{crs: utm, lon: {ORIGIN[0]}, lat: {ORIGIN[1]}}}\n"
        + raster.format("site.tif")
        + body,
        "g.yaml",
        base=tmp_path,
    )
    plain = scenario_from_text(
        "name: p\n" + raster.format("site.npy") + body, "p.yaml", base=tmp_path
    )
    _same_world(geo, plain, 1e-9)


def test_a_run_gives_lonlat_columns_and_records_its_frame(tmp_path: Path) -> None:
    frame = GeoFrame("local", *ORIGIN)
    _lake_in(tmp_path / "lonlat.geojson", frame.to_lonlat)
    arena = "arena: {xmin: -1.6, xmax: 1.6, ymin: -1.0, ymax: 1.0}"
    s = _scenario(tmp_path, f"geo: {{lon: {ORIGIN[0]}, lat: {ORIGIN[1]}}}", "lonlat.geojson", arena)
    writers = [TrajectoryWriter(tmp_path / "t.parquet"), TrajectoryWriter(tmp_path / "t.csv")]
    result = tc.simulate_to(s, writers, steps=3)
    for name in ("t.parquet", "t.csv"):
        back = read_trajectory(tmp_path / name)
        expected = frame.to_lonlat(result.positions.reshape(-1, 2)).reshape(back["lonlat"].shape)
        assert np.allclose(back["lonlat"], expected, rtol=0, atol=1e-12)
    import pyarrow.parquet as pq

    meta = pq.read_schema(tmp_path / "t.parquet").metadata
    assert json.loads(meta[b"terracover_frame"])["origin_lon"] == ORIGIN[0]
    summary = summary_data(result, "geo-lake")
    assert summary["frame"]["crs"] == "local" and summary["frame"]["origin_lat"] == ORIGIN[1]
    off = s.with_settings()  # no lonlat setting: the columns are an option of the frame
    assert off.frame is not None and off.frame.lonlat


def test_without_pyproj_a_geo_scenario_gets_one_located_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from terracover.geo import frame as frame_module

    frame = GeoFrame("local", *ORIGIN)
    _lake_in(tmp_path / "lonlat.geojson", frame.to_lonlat)
    monkeypatch.setitem(sys.modules, "pyproj", None)
    for cached in (frame_module._crs, frame_module._transformer, frame_module._offset):
        cached.cache_clear()
    try:
        with pytest.raises(ScenarioError) as info:
            _scenario(tmp_path, "geo: {crs: local}", "lonlat.geojson")
    finally:
        for cached in (frame_module._crs, frame_module._transformer, frame_module._offset):
            cached.cache_clear()
    assert "terrains[0].map.file" in str(info.value) and GEO_EXTRA in str(info.value)


def test_a_geotiff_needs_the_geo_section(tmp_path: Path) -> None:
    write_geotiff(
        tmp_path / "site.tif", np.zeros((4, 4), np.uint8), (1, 0, 0, 0, -1, 4), "EPSG:32631"
    )
    with pytest.raises(ScenarioError) as info:
        scenario_from_text(
            "name: p\nraster: {file: site.tif, values: {ground: 0, water: 1}}" + BODY,
            "p.yaml",
            base=tmp_path,
        )
    assert "raster.file" in str(info.value) and "'geo' section" in str(info.value)


def test_a_geo_scenario_as_data_reads_back_to_the_same_world(tmp_path: Path) -> None:
    frame = GeoFrame("local", *ORIGIN)
    _lake_in(tmp_path / "lonlat.geojson", frame.to_lonlat)
    arena = "arena: {xmin: -1.6, xmax: 1.6, ymin: -1.0, ymax: 1.0}"
    s = _scenario(tmp_path, "geo: {crs: utm}", "lonlat.geojson", arena)  # origin: the map's
    data = s.to_data()
    assert data["geo"]["lon"] == s.frame.origin[0] and data["geo"]["lonlat"] is True
    again = scenario_from_text(json.dumps(data), "again.yaml", base=tmp_path)
    assert again.frame == s.frame
    _same_world(s, again, 1e-12)


def test_check_names_the_frame(tmp_path: Path) -> None:
    from terracover.scenario.summary import describe

    frame = GeoFrame("local", *ORIGIN)
    _lake_in(tmp_path / "lonlat.geojson", frame.to_lonlat)
    arena = "arena: {xmin: -1.6, xmax: 1.6, ymin: -1.0, ymax: 1.0}"
    s = _scenario(tmp_path, f"geo: {{lon: {ORIGIN[0]}, lat: {ORIGIN[1]}}}", "lonlat.geojson", arena)
    assert "frame local (+proj=aeqd +lat_0=48.85 +lon_0=2.35" in describe(s)
