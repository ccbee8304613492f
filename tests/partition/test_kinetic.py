"""Triangulations carried across steps give the diagram a new build gives, whatever the motion."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from terracover.partition import compiled
from terracover.partition.kinetic import Triangulations, site_ids
from terracover.partition.voronoi import Rings, voronoi_rings

BOX = (0.0, 0.0, 1.0, 1.0)


def ring_area_centroid(r: Rings) -> tuple[np.ndarray, np.ndarray]:
    x, y = r.coords[:, 0], r.coords[:, 1]
    nxt = r.next
    cross = x * y[nxt] - x[nxt] * y
    area = np.bincount(r.ring, cross, minlength=r.n) / 2
    cx = np.bincount(r.ring, (x + x[nxt]) * cross, minlength=r.n) / (6 * area)
    cy = np.bincount(r.ring, (y + y[nxt]) * cross, minlength=r.n) / (6 * area)
    return area, np.column_stack([cx, cy])


def assert_same_diagram(got: Rings, want: Rings) -> None:
    assert got.n == want.n
    a1, c1 = ring_area_centroid(got)
    a2, c2 = ring_area_centroid(want)
    np.testing.assert_allclose(a1, a2, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(c1, c2, atol=1e-9)
    # Every edge's bisector is the one between the ring's site and the site across it.
    n1, o1 = got.half_planes()
    on = np.einsum("ij,ij->i", n1, got.coords) - o1
    np.testing.assert_allclose(on, 0.0, atol=1e-9)
    np.testing.assert_array_equal(got.points[: got.n], want.points[: want.n])


def sorted_sites(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    order = np.lexsort((points[:, 1], points[:, 0]))
    return points[order], order


def follow(n: int, steps: int, step: float, seed: int) -> Triangulations:
    """``steps`` random steps of ``n`` sites, each diagram checked against a new build."""
    rng = np.random.default_rng(seed)
    p = rng.uniform(0.05, 0.95, (n, 2))
    kept = Triangulations()
    for _ in range(steps):
        sites, ids = sorted_sites(p)
        got = kept.rings("team", ids, sites, BOX)
        want = voronoi_rings(sites, BOX)
        assert got is not None and want is not None
        assert_same_diagram(got, want)
        p = np.clip(p + rng.normal(0.0, step, p.shape), 0.01, 0.99)
    return kept


def test_a_small_motion_reuses_the_triangulation():
    """Random steps of 1/100 of the spacing: edges flip, no triangle folds over for long."""
    kept = follow(300, 20, 5e-4, seed=1)
    assert kept.reused == 19 and kept.built == 1


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(17, 120),
    step=st.sampled_from([1e-5, 1e-3, 1e-2, 0.1, 0.5]),
)
def test_any_motion_gives_the_new_builds_diagram(seed, n, step):
    """Small motions are repaired by flips, large ones rebuilt: the diagram is always Qhull's."""
    rng = np.random.default_rng(seed)
    p = rng.uniform(0.0, 1.0, (n, 2))
    kept = Triangulations()
    for _ in range(6):
        sites, ids = sorted_sites(p)
        got = kept.rings("k", ids, sites, BOX)
        want = voronoi_rings(sites, BOX)
        assert (got is None) == (want is None)
        if got is not None and want is not None:
            assert_same_diagram(got, want)
        p = np.clip(p + rng.normal(0.0, step, p.shape), 0.0, 1.0)


def test_cocircular_sites_are_left_to_qhull():
    """A mirror-symmetric grid stays cocircular as it moves: never decided by the check."""
    g = np.linspace(0.1, 0.9, 6)
    p = np.array([[x, y] for x in g for y in g])
    kept = Triangulations()
    for k in range(4):
        sites, ids = sorted_sites(p * (1.0 - 0.01 * k) + 0.005 * k)
        got = kept.rings("grid", ids, sites, BOX)
        want = voronoi_rings(sites, BOX)
        assert got is not None and want is not None
        assert_same_diagram(got, want)
    assert kept.reused == 0


def test_a_changed_team_is_built_anew():
    rng = np.random.default_rng(3)
    p = rng.uniform(0.0, 1.0, (40, 2))
    kept = Triangulations()
    sites, ids = sorted_sites(p)
    kept.rings("k", ids, sites, BOX)
    sites, ids = sorted_sites(p[:39])
    got = kept.rings("k", ids, sites, BOX)
    assert kept.built == 2 and got is not None
    assert_same_diagram(got, voronoi_rings(sites, BOX))  # type: ignore[arg-type]
    # the same robots under other ids
    sites, ids = sorted_sites(p[:39])
    kept.rings("k", ids + 100, sites, BOX)
    assert kept.built == 3


@pytest.mark.parametrize("merged", [False, True])
def test_site_ids(merged):
    robots = np.array([5, 2, 8])
    site_of = np.array([0, 0, 1]) if merged else np.array([1, 2, 0])
    got = site_ids(robots, site_of)
    assert (got is None) if merged else (got.tolist() == [8, 5, 2])


def test_the_flips_run_as_python_too(monkeypatch):
    """Without the compiled kernels, the same flip loop runs interpreted, to the same diagram."""
    monkeypatch.setattr(compiled, "ENABLED", False)
    assert follow(80, 8, 1e-3, seed=4).reused > 0


@pytest.mark.parametrize("backend", ["exact", "grid"])
def test_a_warm_partitioner_gives_a_fresh_ones_cells(backend):
    """Kept triangulations and robot sets, across teams that shrink, grow and permute."""
    from terracover import load_scenario
    from terracover.partition import make_partitioner

    world = load_scenario("paper-exp2").world
    rng = np.random.default_rng(8)
    warm = make_partitioner(world, backend, "capable")
    xmin, ymin, xmax, ymax = -1.5, -0.9, 1.5, 0.9
    for n in (120, 100, 120, 60):
        p = np.column_stack([rng.uniform(xmin, xmax, n), rng.uniform(ymin, ymax, n)])
        access = world.locate(["turtle"] * n, p)
        for _ in range(3):
            got = warm(p, access)
            want = make_partitioner(world, backend, "capable")(p, access)
            np.testing.assert_allclose(got.mass, want.mass, rtol=1e-12, atol=1e-15)
            np.testing.assert_allclose(got.centroid, want.centroid, atol=1e-12)
            p = p + rng.normal(0.0, 2e-3, p.shape)
            p[:, 0] = np.clip(p[:, 0], xmin, xmax)
            p[:, 1] = np.clip(p[:, 1], ymin, ymax)
