"""Collision barriers and the coupled QP of clusters of neighbours."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import nnls

from terracover import Cubic, FilterConfig, SafetyFilter, load_scenario
from terracover.control.barriers.collision import CollisionBarrier
from terracover.control.filter import _clusters

DT = 0.033


@pytest.fixture(scope="module")
def exp2():
    return load_scenario("paper-exp2").world


def test_reach_is_where_rows_stop_binding():
    cb = CollisionBarrier(0.17, Cubic(), DT, 0.2)
    r = np.linspace(cb.reach, 3.0, 1000)
    h = r**2 - 0.17**2
    assert np.all(np.maximum(-100 * h**3, -h / DT) <= -4 * r * 0.2 + 1e-12)
    r_in = cb.reach - 1e-3
    h_in = r_in**2 - 0.17**2
    assert max(-100 * h_in**3, -h_in / DT) > -4 * r_in * 0.2


def test_a_speed_that_binds_every_pair_keeps_every_pair():
    # The search for the reach ends 10 m out; beyond it the reach used to index past its grid.
    cb = CollisionBarrier(0.17, Cubic(), DT, 1e6)
    assert cb.reach == np.inf
    assert cb.pairs(np.array([[0.0, 0.0], [50.0, 0.0]])).tolist() == [[0, 1]]


def test_clusters_link_chains():
    pairs = np.array([[0, 1], [1, 2], [4, 5]])
    assert _clusters(7, pairs).tolist() == [0, 0, 0, -1, 1, 1, -1]


def turtles_in_a_crowd(rng, n):
    return rng.uniform([-0.5, -0.4], [0.5, 0.4], size=(n, 2))


def kkt_residual(qp, u):
    """Distance of ``u`` from satisfying the KKT conditions of ``qp`` (feasible + stationary)."""
    G, lo = qp.G, qp.lower
    slack = G @ u - lo
    active = slack <= 1e-9
    grad = qp.P @ u + qp.q
    _, res = nnls(G[active].T, grad) if active.any() else (None, np.linalg.norm(grad))
    return max(0.0, -slack.min()), res


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 12))
def test_coupled_solution_is_optimal_and_safe(exp2, seed, n):
    rng = np.random.default_rng(seed)
    p = turtles_in_a_crowd(rng, n)
    # Spread robots closer than the safety distance apart (that is not a valid state).
    keep = [0]
    for i in range(1, n):
        if np.min(np.linalg.norm(p[keep] - p[i], axis=1)) > 0.18:
            keep.append(i)
    p = p[keep]
    access = np.full(len(p), 2)  # turtles: walls only
    flt = SafetyFilter(exp2, access, FilterConfig(collisions=True), DT)
    u_hat = rng.normal(scale=0.5, size=p.shape)
    out = flt(p, u_hat)
    assert not out.fallback.any()
    pairs = flt.collisions.pairs(p)
    qp_batch, _ = flt.build(p, u_hat)
    clusters = _clusters(len(p), pairs)
    for c in range(int(clusters.max()) + 1 if len(pairs) else 0):
        members = np.flatnonzero(clusters == c)
        qp = flt._coupled(qp_batch, p, pairs, members)
        infeas, stationarity = kkt_residual(qp, out.u[members].ravel())
        assert infeas <= 1e-9 and stationarity <= 1e-7
    after = p + DT * out.u
    d = np.linalg.norm(after[:, None] - after[None], axis=2) + np.eye(len(p))
    assert d.min() >= 0.17


def test_closed_loop_crowd_never_collides(exp2):
    """Turtles all driven to one point: they gather but never come closer than d."""
    rng = np.random.default_rng(1)
    p = np.array([[x, y] for x in np.linspace(-1.2, 1.2, 7) for y in np.linspace(-0.7, 0.7, 4)])
    p += rng.normal(scale=0.01, size=p.shape)
    flt = SafetyFilter(exp2, np.full(len(p), 2), FilterConfig(collisions=True), DT)
    closest = np.inf
    for _ in range(300):
        out = flt(p, 3.0 * (np.zeros(2) - p))
        p = p + DT * out.u
        d = np.linalg.norm(p[:, None] - p[None], axis=2) + 9 * np.eye(len(p))
        closest = min(closest, d.min())
    assert closest >= 0.17
    assert closest < 0.25  # they did crowd together (alpha = 100 h^3 slows the approach)
