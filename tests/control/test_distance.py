"""Synthesised barriers on map terrain: {h >= 0} lies inside the true component, always."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from terracover import (
    FilterConfig,
    Gaussian,
    SafetyFilter,
    Species,
    TerrainSpec,
    build_world,
)
from terracover.control.barriers.distance import synthesise_barrier
from terracover.io.maps import load_label_image, raster_terrains, read_vector_map
from terracover.world.arena import Arena

DT = 0.033
V = 0.2
MAPS = Path(__file__).resolve().parents[2] / "src/terracover/scenario/builtin/maps"
PHI = Gaussian([0.0, 0.0], [[0.3, 0.0], [0.0, 0.3]])
SPECIES = [Species("rabbit", ("ground",)), Species("turtle", ("ground", "water"))]


def blob_map(seed: int) -> shapely.Polygon:
    """Random ground: a union of random discs and ellipses, with a pond cut out of it."""
    rng = np.random.default_rng(seed)
    parts = []
    for _ in range(rng.integers(2, 6)):
        c = rng.uniform([-1.2, -0.7], [1.2, 0.7])
        e = shapely.affinity.scale(shapely.Point(c).buffer(1.0, 32), *rng.uniform(0.15, 0.6, 2))
        parts.append(shapely.affinity.rotate(e, rng.uniform(0, 180)))
    ground = shapely.unary_union(parts)
    pond = shapely.Point(rng.uniform([-1, -0.6], [1, 0.6])).buffer(rng.uniform(0.05, 0.2))
    return shapely.difference(ground, pond)


def map_world(ground):
    return build_world(
        [TerrainSpec("ground", geometry=ground), TerrainSpec("water", rest=True)], SPECIES, PHI
    )


def pull_outwards(world, n_per_domain, steps, seed):
    """Rabbits pulled at full speed towards targets outside their component."""
    rng = np.random.default_rng(seed)
    pts, acc = [], []
    for d in world.domains:
        if d.species != "rabbit":
            continue
        xmin, ymin, xmax, ymax = d.geometry.bounds
        cand = rng.uniform([xmin, ymin], [xmax, ymax], size=(20 * n_per_domain, 2))
        cand = cand[shapely.contains_xy(d.geometry, cand[:, 0], cand[:, 1])][:n_per_domain]
        pts.append(cand)
        acc.append(np.full(len(cand), d.index))
    p, access = np.concatenate(pts), np.concatenate(acc)
    flt = SafetyFilter(world, access, FilterConfig(speed_limit=V), DT)
    keep = flt.barrier_values(p) >= 0  # starts inside the synthesised safe set
    p, access = p[keep], access[keep]
    flt = SafetyFilter(world, access, FilterConfig(speed_limit=V), DT)
    targets = rng.uniform([-1.6, -1.0], [1.6, 1.0], size=p.shape)
    worst = 0.0
    for _ in range(steps):
        out = flt(p, 50.0 * (targets - p))  # far over the speed limit: always at 0.2 m/s
        p = p + DT * out.u
        for d in np.unique(access):
            geom = world.domains[int(d)].geometry
            q = p[access == d]
            out_of = ~shapely.contains_xy(geom, q[:, 0], q[:, 1])
            if out_of.any():  # on the boundary (distance 0) or outside (negative)
                dist = shapely.distance(geom, shapely.points(q[out_of]))
                worst = min(worst, -float(dist.max()))
        targets[rng.random(len(p)) < 0.01] = rng.uniform([-1.6, -1.0], [1.6, 1.0])
    return worst, len(p), flt


@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**16))
def test_random_blob_maps_keep_every_rabbit_inside(seed):
    world = map_world(blob_map(seed))
    worst, n, flt = pull_outwards(world, 60, 1000, seed)
    assert n >= 30
    assert worst >= 0.0
    for report in flt.synthesised.values():
        assert report.worst_outside < 0 and report.margin >= 0


def test_lake_map_closed_loop():
    water = read_vector_map(MAPS / "lake.geojson")["water"]
    world = build_world(
        [TerrainSpec("water", geometry=water), TerrainSpec("ground", rest=True)], SPECIES, PHI
    )
    worst, n, _ = pull_outwards(world, 150, 1000, 0)
    assert n >= 100 and worst >= 0.0


def test_river_map_closed_loop():
    labels, names = load_label_image(
        MAPS / "river.png", colors={"ground": "#9ccc65", "water": "#1e5aa8"}
    )
    world = build_world(raster_terrains(labels, names, Arena()), SPECIES, PHI)
    assert [a.name for a in world.atoms] == ["ground.1", "ground.2", "ground.3", "water.1"]
    worst, n, _ = pull_outwards(world, 70, 1000, 1)
    assert n >= 100 and worst >= 0.0


def test_report_of_a_square():
    square = shapely.box(-0.5, -0.5, 0.5, 0.5)
    barrier, rep = synthesise_barrier(square, Arena(), smoothing=0.0132)
    assert rep.worst_outside < 0
    assert 0 <= rep.margin < 0.003
    # Smoothing rounds the four convex corners: a little area is given up there only.
    assert 0 < rep.area_lost < 0.01 and rep.deepest_lost < 0.02
    inside = barrier.value(np.array([[0.0, 0.0], [0.49, 0.0]]))
    outside = barrier.value(np.array([[0.51, 0.0], [0.6, 0.6]]))
    assert np.all(inside > 0) and np.all(outside < 0)


def test_too_thin_domain_is_refused():
    from terracover.errors import TerrainError

    sliver = shapely.box(-0.5, -0.004, 0.5, 0.004)
    with pytest.raises(TerrainError, match="too thin"):
        synthesise_barrier(sliver, Arena(), smoothing=0.02)
