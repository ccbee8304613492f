"""The metric frame of a geographic site: round trips and true distances."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from terracover.errors import ArgumentError
from terracover.geo import GEO_EXTRA, GeoFrame
from terracover.geo.frame import geo_module

pyproj = pytest.importorskip("pyproj")

SITES = st.tuples(st.floats(-179.0, 179.0), st.floats(-80.0, 80.0))
OFFSETS = st.lists(
    st.tuples(st.floats(-0.02, 0.02), st.floats(-0.02, 0.02)), min_size=1, max_size=20
)


@settings(max_examples=60, deadline=None)
@given(SITES, OFFSETS, st.sampled_from(["local", "utm"]))
def test_lonlat_to_metres_and_back_is_within_a_millimetre(site, offsets, crs) -> None:
    frame = GeoFrame(crs, *site)
    lonlat = np.array(site) + np.array(offsets)
    xy = frame.to_metres(lonlat)
    back = frame.to_lonlat(xy)
    geod = pyproj.Geod(ellps="WGS84")
    _, _, apart = geod.inv(lonlat[:, 0], lonlat[:, 1], back[:, 0], back[:, 1])
    assert np.max(apart) < 1e-3
    again = frame.to_metres(back)
    assert np.max(np.linalg.norm(again - xy, axis=1)) < 1e-3


@settings(max_examples=60, deadline=None)
@given(SITES, OFFSETS)
def test_the_local_frame_keeps_true_distances_from_its_origin(site, offsets) -> None:
    """Against an independent reference: the geodesic distance (Karney's, pyproj.Geod)."""
    frame = GeoFrame("local", *site)
    lonlat = np.array(site) + np.array(offsets)
    xy = frame.to_metres(lonlat)
    n = len(lonlat)
    _, _, true = pyproj.Geod(ellps="WGS84").inv(
        np.full(n, site[0]), np.full(n, site[1]), lonlat[:, 0], lonlat[:, 1]
    )
    assert np.allclose(np.linalg.norm(xy, axis=1), true, atol=1e-3)


def test_without_the_geo_extra_one_error_names_it(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "rasterio", None)
    with pytest.raises(ArgumentError) as info:
        geo_module("rasterio")
    assert GEO_EXTRA in str(info.value)
