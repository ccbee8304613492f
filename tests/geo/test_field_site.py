"""The built-in field site: its map is the project's script's, its world and team build."""

from __future__ import annotations

import json
import sys
from importlib import resources
from pathlib import Path

import pytest
import shapely

import terracover as tc
from terracover.geo import GeoFrame

pytest.importorskip("pyproj")

# tools/ sits beside src/, outside the package: import it from the repository root.
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from tools import make_field_site

MAP = resources.files("terracover.scenario") / "builtin" / "maps" / "coast-site.geojson"


def test_the_shipped_map_is_what_the_script_makes() -> None:
    """Within 0.5 m (the file has six decimals; GEOS versions may round differently)."""
    frame = GeoFrame(lon=make_field_site.ORIGIN[0], lat=make_field_site.ORIGIN[1])
    shipped = json.loads(MAP.read_text(encoding="utf-8"))["features"]
    made = make_field_site.lonlat_features()["features"]
    assert [f["properties"] for f in shipped] == [f["properties"] for f in made]
    for a, b in zip(shipped, made, strict=True):
        ga, gb = (
            shapely.transform(shapely.geometry.shape(f["geometry"]), frame.to_metres)
            for f in (a, b)
        )
        assert shapely.hausdorff_distance(ga, gb) < 0.5


def test_the_field_site_builds_its_world() -> None:
    """field-coast's world and team (running it needs the scale-free barrier synthesis)."""
    s = tc.load_scenario("field-coast")
    w = s.world
    assert w.frame is not None and w.frame.origin == (-4.5, 48.3)
    assert (w.arena.width, w.arena.height) == (1200.0, 1000.0)
    areas = {t.name: t.area for t in w.terrains}
    assert set(areas) == {"ground", "shallow", "deep"}
    assert sum(areas.values()) == pytest.approx(w.arena.area, rel=1e-6)
    ground = next(t for t in w.terrains if t.name == "ground")
    assert len(ground.components) == 2  # the mainland and the island
    assert sorted(d.name for d in w.domains) == [
        "shallow+deep+ground",
        "shallow.1+ground.1",
        "shallow.2+ground.2",
    ]
    access = [w.domains[int(k)].name for k in s.locate_team()]
    assert set(access) == {"shallow.1+ground.1", "shallow+deep+ground"}
    assert s.filter.speed_limit == 1.5


def test_the_field_site_map_is_lonlat() -> None:
    features = json.loads(MAP.read_text(encoding="utf-8"))["features"]
    xy = shapely.get_coordinates(
        shapely.unary_union([shapely.geometry.shape(f["geometry"]) for f in features])
    )
    assert (abs(xy[:, 0] + 4.5) < 0.02).all() and (abs(xy[:, 1] - 48.3) < 0.02).all()
