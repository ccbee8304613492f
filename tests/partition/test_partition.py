"""Tests of the partition layer: mobility-constrained Voronoi cells (paper, Sections II-III).

Property tests draw random teams of rabbits and turtles on the paper-exp2 world; every start is
valid by construction (area-uniform points of a triangulated accessible domain, see
``tests/conftest.py``). Both backends (``exact`` and ``grid``) and both cell definitions
(``capable`` and ``paper``) are checked against the definitions themselves, against each other,
against a converged reference and against closed-form / ``scipy.integrate.quad`` numbers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray
from scipy.integrate import quad
from scipy.special import erf

from terracover.errors import ArgumentError
from terracover.partition import (
    BACKENDS,
    DEFINITIONS,
    MERGE_DISTANCE,
    PARTITIONERS,
    Partition,
    Partitioner,
    make_partitioner,
    partition,
)
from terracover.partition.quadrature import polygon_moments
from terracover.world.density import CallableDensity, Gaussian
from terracover.world.world import World, build_world

COMBOS = [(b, d) for b in BACKENDS for d in DEFINITIONS]
#: Raster of the property tests (labels are checked cell by cell, so any resolution will do).
GRID_SHAPE = (160, 100)
#: The exp-2 density, N(0, 0.3 I).
SIGMA = math.sqrt(0.3)

# A robot is (kind, u0, u1, u2): kind 0/1 is a rabbit on the left/right ground, 2 a turtle.
KINDS = (("rabbit", 0), ("rabbit", 1), ("turtle", 0))
unit = st.floats(0.0, 1.0, allow_nan=False)
robots = st.tuples(st.integers(0, 2), unit, unit, unit)
teams = st.lists(robots, min_size=1, max_size=10, unique_by=lambda r: r)
PROPERTY = settings(max_examples=40, deadline=None)


# ----------------------------------------------------------------------------- helpers


def make_team(
    world: World, sampler, raw: list[tuple[int, float, float, float]]
) -> tuple[list[str], NDArray[np.float64], NDArray[np.intp]]:
    """Species, positions and accessible domains of a drawn team (checks ``locate`` too)."""
    species, points, wanted = [], [], []
    for kind, u0, u1, u2 in raw:
        name, k = KINDS[kind]
        dom = [d.index for d in world.domains if d.species == name][k]
        species.append(name)
        points.append(sampler(dom, u0, u1, u2))
        wanted.append(dom)
    p = np.array(points)
    access = world.locate(species, p)
    assert access.tolist() == wanted
    return species, p, access


def min_separation(p: NDArray[np.float64]) -> float:
    if len(p) < 2:
        return math.inf
    d = np.linalg.norm(p[:, None] - p[None, :], axis=-1)
    return float(d[np.triu_indices(len(p), 1)].min())


#: Snap-rounded overlay (robust) for measuring cells: GEOS 3.14's floating overlay can return a
#: whole polygon as the intersection of two cells that only share an edge (shapely #1623).
SNAP = 1e-12


def reach_of(world: World, access: NDArray[np.intp]) -> NDArray[np.bool_]:
    """``(n, n_atoms)``: which terrain components each robot can reach."""
    return world.domain_atoms[access]


@pytest.fixture(scope="module")
def partitioners(exp2_world: World) -> dict[tuple[str, str], Partitioner]:
    out = {}
    for b, d in COMBOS:
        opts = {"shape": GRID_SHAPE} if b == "grid" else {}
        out[b, d] = make_partitioner(exp2_world, b, d, **opts)
    return out


@pytest.fixture(scope="module")
def probes(exp2_world: World) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """Jittered probe points of the arena and their terrain component, away from boundaries."""
    rng = np.random.default_rng(7)
    a = exp2_world.arena
    q = np.column_stack([rng.uniform(a.xmin, a.xmax, 1500), rng.uniform(a.ymin, a.ymax, 1500)])
    atoms = np.array([t.geometry for t in exp2_world.atoms], dtype=object)
    inside = np.array([shapely.contains_xy(g, q[:, 0], q[:, 1]) for g in atoms])
    edge = np.array([shapely.distance(g.boundary, shapely.points(q)) for g in atoms])
    keep = (inside.sum(axis=0) == 1) & ((edge > 1e-4) | ~inside).all(axis=0)
    return q[keep], np.argmax(inside[:, keep], axis=0)


# ----------------------------------------------------------------------------- 1. ownership


@pytest.mark.parametrize("definition", DEFINITIONS)
@PROPERTY
@given(raw=teams)
def test_exact_cells_are_disjoint_accessible_and_voronoi(
    exp2_world, domain_sampler, partitioners, probes, definition, raw
):
    """Every point is owned at most once, only by a robot that can reach it, and by the right one.

    Cells overlap pairwise in < 1e-9 m^2 and stick out of their robot's accessible domain by
    < 1e-9 m^2. Probe points (away from terrain boundaries and bisectors) lie in the cell of the
    nearest capable robot (``capable``), or of the nearest robot if it can reach them (``paper``),
    and in no other cell.
    """
    _, p, access = make_team(exp2_world, domain_sampler, raw)
    assume(min_separation(p) > 1e-6)
    part = partitioners["exact", definition](p, access)
    cells = np.array(part.cells, dtype=object)
    n = len(p)

    overlap = shapely.area(shapely.intersection(cells[:, None], cells[None, :], grid_size=SNAP))
    overlap[np.diag_indices(n)] = 0.0
    assert overlap.max() < 1e-9

    domains = np.array([exp2_world.domains[k].geometry for k in access], dtype=object)
    assert shapely.area(shapely.difference(cells, domains, grid_size=SNAP)).max() < 1e-9

    q, atom = probes
    holds = np.array([shapely.contains_xy(c, q[:, 0], q[:, 1]) for c in cells])  # (n, m)
    dist = np.linalg.norm(q[None, :, :] - p[:, None, :], axis=-1)
    can = reach_of(exp2_world, access)[:, atom]  # (n, m)
    cand = np.where(can, dist, np.inf) if definition == "capable" else dist
    best = np.argmin(cand, axis=0)
    ordered = np.sort(np.vstack([cand, np.full(len(q), np.inf)]), axis=0)
    with np.errstate(invalid="ignore"):  # inf - inf: nobody can reach the probe
        clear = ~(ordered[1] - ordered[0] <= 1e-7)
    owned = np.isfinite(ordered[0]) & can[best, np.arange(len(q))]
    expected = np.zeros_like(holds)
    expected[best[owned], np.flatnonzero(owned)] = True
    assert np.array_equal(holds[:, clear], expected[:, clear])


@pytest.mark.parametrize("definition", DEFINITIONS)
@PROPERTY
@given(raw=teams)
def test_grid_labels_are_consistent(exp2_world, domain_sampler, partitioners, definition, raw):
    """Grid: each raster cell is owned by (a share of) one fragment, of robots that can reach it
    and are nearest among the capable robots (``capable``) or overall (``paper``); unowned cells
    are exactly the unreachable ones (``capable``) or those whose nearest robot cannot reach them
    (``paper``); and the masses are the labelled raster weights.
    """
    _, p, access = make_team(exp2_world, domain_sampler, raw)
    grid = partitioners["grid", definition]
    part = grid(p, access)
    labels, owners = part.labels, part.owners
    frag, robot, share = owners[:, 0].astype(int), owners[:, 1].astype(int), owners[:, 2]
    n_frag = frag.max() + 1

    assert labels.shape == (len(grid.points),)
    assert np.allclose(np.bincount(frag, share, minlength=n_frag)[np.unique(frag)], 1.0)
    assert set(np.unique(labels[labels >= 0])) <= set(frag.tolist())

    reach = reach_of(exp2_world, access)[:, grid.atom]  # (n, cells)
    dist = np.linalg.norm(grid.points[None, :, :] - p[:, None, :], axis=-1)
    capable_min = np.where(reach, dist, np.inf).min(axis=0)
    overall = dist.argmin(axis=0)
    # Robots closer than MERGE_DISTANCE share a site: a twin may be that much farther.
    slack = 1e-12 + MERGE_DISTANCE
    for f, i in zip(frag, robot, strict=True):
        mine = labels == f
        assert reach[i, mine].all()
        if definition == "capable":
            assert (dist[i, mine] <= capable_min[mine] + slack).all()
        else:
            assert (dist[i, mine] <= dist[:, mine].min(axis=0) + slack).all()
    free = labels < 0
    if definition == "capable":
        assert np.array_equal(free, ~reach.any(axis=0))
    else:
        assert np.array_equal(free, ~reach[overall, np.arange(len(overall))])

    held = labels >= 0
    per_frag = np.bincount(labels[held], grid.weight[held], minlength=n_frag)
    mass = np.bincount(robot, share * per_frag[frag], minlength=len(p))
    np.testing.assert_allclose(part.mass, mass, rtol=1e-12, atol=1e-15)


# ----------------------------------------------------------------------------- 2. mass balance


@pytest.mark.parametrize(("backend", "definition"), COMBOS)
@PROPERTY
@given(raw=teams)
def test_masses_add_up(exp2_world, domain_sampler, partitioners, backend, definition, raw):
    """``capable`` cells hold all of the accessible mass; ``paper`` cells at most that."""
    _, p, access = make_team(exp2_world, domain_sampler, raw)
    part = partitioners[backend, definition](p, access)
    acc = part.accessible_mass
    assert (part.mass >= 0).all()
    if definition == "capable":
        assert abs(part.mass.sum() - acc) <= 1e-9 * acc
        assert part.unassigned_mass <= 1e-9 * acc
    else:
        assert part.unassigned_mass >= 0.0
        assert part.mass.sum() <= acc * (1 + 1e-12)
        assert part.unassigned_mass == pytest.approx(acc - part.mass.sum(), abs=1e-12)

    # accessible_mass is the density mass of the union of the robots' accessible domains.
    union = shapely.unary_union([exp2_world.domains[k].geometry for k in set(access.tolist())])
    ref = polygon_moments([union], exp2_world.density).mass[0]
    assert acc == pytest.approx(ref, rel=1e-9 if backend == "exact" else 1e-2)  # 160x100 raster


# ----------------------------------------------------------------------------- 3. paper in capable


@pytest.mark.parametrize("backend", BACKENDS)
@PROPERTY
@given(raw=teams)
def test_paper_cell_inside_capable_cell(exp2_world, domain_sampler, partitioners, backend, raw):
    """``V_i`` (paper) is a subset of the capable cell of the same robot."""
    _, p, access = make_team(exp2_world, domain_sampler, raw)
    assume(min_separation(p) > 1e-6)
    paper = partitioners[backend, "paper"](p, access)
    capable = partitioners[backend, "capable"](p, access)
    assert (paper.mass <= capable.mass + 1e-12).all()
    if backend == "exact":
        a = np.array(paper.cells, dtype=object)
        b = np.array(capable.cells, dtype=object)
        assert shapely.area(shapely.difference(a, b, grid_size=SNAP)).max() < 1e-9
    else:
        robot_of = {}
        for part in (paper, capable):
            o = part.owners
            lut = np.full(int(o[:, 0].max()) + 2, -1)
            lut[o[:, 0].astype(int)] = o[:, 1].astype(int)  # distinct sites: one robot each
            robot_of[part.definition] = np.where(part.labels >= 0, lut[part.labels], -1)
        owned = robot_of["paper"] >= 0
        assert np.array_equal(robot_of["paper"][owned], robot_of["capable"][owned])


# ----------------------------------------------------------------------------- 4. robot order


@pytest.mark.parametrize(("backend", "definition"), COMBOS)
@PROPERTY
@given(raw=teams, data=st.data())
def test_robot_order_does_not_matter(
    exp2_world, domain_sampler, partitioners, backend, definition, raw, data
):
    _, p, access = make_team(exp2_world, domain_sampler, raw)
    perm = np.array(data.draw(st.permutations(range(len(p)))), dtype=int)
    P = partitioners[backend, definition]
    a, b = P(p, access), P(p[perm], access[perm])
    np.testing.assert_allclose(b.mass, a.mass[perm], rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.centroid, a.centroid[perm], rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.cost, a.cost[perm], rtol=0, atol=1e-12)
    assert np.array_equal(b.empty, a.empty[perm])
    assert b.accessible_mass == pytest.approx(a.accessible_mass, rel=1e-14)


@pytest.mark.parametrize(("backend", "definition"), COMBOS)
def test_robot_order_does_not_matter_for_the_symmetric_builtin_team(exp2, backend, definition):
    """The left half of the exp-2 team is mirror-symmetric: raster centres tie between robots
    (grid) and GEOS sees cocircular sites (exact)."""
    world = exp2.world
    p, access = exp2.positions, world.locate(exp2.species_of_team, exp2.positions)
    P = make_partitioner(
        world, backend, definition, **({"shape": (200, 125)} if backend == "grid" else {})
    )
    a = P(p, access)
    for seed in range(3):
        perm = np.random.default_rng(seed).permutation(len(p))
        b = P(p[perm], access[perm])
        np.testing.assert_allclose(b.mass, a.mass[perm], rtol=0, atol=1e-12)
        np.testing.assert_allclose(b.centroid, a.centroid[perm], rtol=0, atol=1e-12)
        np.testing.assert_allclose(b.cost, a.cost[perm], rtol=0, atol=1e-12)


# ----------------------------------------------------------------------------- symmetric teams

# A robot of exp 1 is (is_rabbit, u, v): x = 1.6 u for a rabbit (ground: x >= 0), else 3.2 u - 1.6.
exp1_robots = st.tuples(st.booleans(), unit, st.floats(0.05, 1.0))


@pytest.mark.parametrize(("backend", "definition"), COMBOS)
@settings(max_examples=30, deadline=None)
@given(raw=st.lists(exp1_robots, min_size=1, max_size=6, unique_by=lambda r: r))
def test_mirror_symmetric_teams(exp1, backend, definition, raw):
    """A team mirrored about y = 0 on the (mirror-symmetric) exp-1 world: mirror robots get
    mirror cells. Mirror-symmetric sites are cocircular, on which GEOS 3.14's Voronoi diagram
    is often wrong (caught and recomputed by the exact backend)."""
    world = exp1.world
    half = np.array([[1.6 * u if rabbit else 3.2 * u - 1.6, v] for rabbit, u, v in raw])
    species = ["rabbit" if r[0] else "turtle" for r in raw] * 2
    p = np.vstack([half, half * [1.0, -1.0]])
    assume(min_separation(p) > 1e-6)
    access = world.locate(species, p)
    opts = {"shape": (160, 100)} if backend == "grid" else {}  # y = 0 is no raster centre
    partitioner = make_partitioner(world, backend, definition, **opts)
    if backend == "grid":
        # A raster centre equidistant from two robots goes to one of them by rounding, which
        # the mirror image need not repeat: such teams have no mirror-exact raster partition.
        d = np.sort(np.linalg.norm(partitioner.points[:, None] - p[None], axis=-1), axis=1)
        assume(float((d[:, 1] - d[:, 0]).min()) > 1e-9)
    part = partitioner(p, access)
    n = len(half)
    np.testing.assert_allclose(part.mass[:n], part.mass[n:], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(part.centroid[:n], part.centroid[n:] * [1, -1], atol=1e-9)
    if definition == "capable":
        assert part.mass.sum() == pytest.approx(part.accessible_mass, rel=1e-9)
    if backend == "exact":
        cells = np.array(part.cells, dtype=object)
        overlap = shapely.area(shapely.intersection(cells[:, None], cells[None, :], grid_size=SNAP))
        overlap[np.diag_indices(len(p))] = 0.0
        assert overlap.max() < 1e-9


# ----------------------------------------------------------------------------- 5. gradient

FD_STEP = 1e-5


def fd_gradient(P: Partitioner, p: NDArray[np.float64], access: NDArray[np.intp]) -> NDArray:
    """Central finite differences of ``H_m`` wrt each robot coordinate (domains held fixed)."""
    out = np.zeros_like(p)
    for i in range(len(p)):
        for k in range(2):
            hi, lo = p.copy(), p.copy()
            hi[i, k] += FD_STEP
            lo[i, k] -= FD_STEP
            out[i, k] = (P(hi, access).total_cost - P(lo, access).total_cost) / (2 * FD_STEP)
    return out


def gradient_error(P: Partitioner, p, access) -> float:
    """Largest FD-vs-``2 m_i (p_i - c_i)`` difference relative to the team's gradient norm."""
    g = P(p, access).gradient()
    return float(np.abs(fd_gradient(P, p, access) - g).max() / max(np.linalg.norm(g), 1e-6))


@settings(max_examples=30, deadline=None)
@given(raw=st.lists(robots, min_size=1, max_size=7, unique_by=lambda r: r))
def test_capable_gradient_matches_finite_differences(exp2_world, domain_sampler, raw):
    """``dH_m/dp_i = 2 m_i (p_i - c_i)`` holds exactly under ``capable`` (exact backend)."""
    _, p, access = make_team(exp2_world, domain_sampler, raw)
    assume(min_separation(p) > 1e-3)
    P = make_partitioner(exp2_world, "exact", "capable", order=8)
    assert gradient_error(P, p, access) < 1e-5


def test_paper_gradient_does_not_match_finite_differences(exp2):
    """Under ``paper`` a cell can end where points become nearer to a robot that cannot reach
    them (and so belong to nobody); the Leibniz boundary terms there have no partner to cancel,
    so ``2 m_i (p_i - c_i)`` is not the gradient of ``H_m``.

    Measured relative errors (FD step 1e-5, ``order=8``, relative to the team's gradient norm):

    ======================  ==========  ===================================
    team                    capable     paper
    ======================  ==========  ===================================
    built-in exp-2 team     1.3e-10     1.51
    60 random exp-2 teams   max 1.7e-9  median 0.56, max 5.6; 88% > 1e-3
    ======================  ==========  ===================================
    """
    world = exp2.world
    p, access = exp2.positions, world.locate(exp2.species_of_team, exp2.positions)
    capable = gradient_error(make_partitioner(world, "exact", "capable", order=8), p, access)
    paper = gradient_error(make_partitioner(world, "exact", "paper", order=8), p, access)
    assert capable < 1e-8
    assert paper > 0.1
    assert paper > 1e4 * capable


# ----------------------------------------------------------------------------- 6. accuracy


@pytest.fixture(scope="module")
def reference_world(exp2) -> World:
    """The exp-2 world traced 200x more finely than the default (2e-6 m) and on a finer grid."""
    return build_world(
        exp2.terrains, exp2.species, exp2.density, exp2.arena, tolerance=1e-8, resolution=800
    )


@pytest.mark.parametrize("definition", DEFINITIONS)
def test_accuracy_against_converged_reference(exp2, reference_world, definition):
    """Measured (built-in team): exact default centroid error 5.0e-7 m, mass error 2.2e-6
    (relative); grid 800x500 centroid error 8.2e-4 m (mass 4.6e-3 relative)."""
    world = exp2.world
    p = exp2.positions
    access = world.locate(exp2.species_of_team, p)
    assert np.array_equal(reference_world.locate(exp2.species_of_team, p), access)
    ref = make_partitioner(reference_world, "exact", definition, order=8, max_edge=0.01)(p, access)
    exact = make_partitioner(world, "exact", definition)(p, access)
    grid = make_partitioner(world, "grid", definition, shape=(800, 500))(p, access)

    def centroid_error(part: Partition) -> float:
        return float(np.linalg.norm(part.centroid - ref.centroid, axis=1).max())

    assert centroid_error(exact) <= 1e-5
    assert np.max(np.abs(exact.mass - ref.mass) / ref.mass) <= 1e-4
    assert exact.accessible_mass == pytest.approx(ref.accessible_mass, rel=1e-6)
    assert centroid_error(grid) <= 1e-3
    assert np.max(np.abs(grid.mass - ref.mass) / ref.mass) <= 1e-2
    # The backends agree within the grid's accuracy.
    assert np.linalg.norm(exact.centroid - grid.centroid, axis=1).max() <= 1e-3
    assert grid.total_cost == pytest.approx(exact.total_cost, rel=1e-3)
    assert grid.unassigned_mass == pytest.approx(exact.unassigned_mass, abs=1e-3)
    if definition == "paper":  # points nearer to a robot that cannot reach them: ~0.114 of 0.929
        assert exact.unassigned_mass > 0.1


def _gauss_1d(t: float) -> float:
    return math.exp(-t * t / (2 * SIGMA**2)) / (SIGMA * math.sqrt(2 * math.pi))


def _cdf(t: float) -> float:
    return 0.5 * (1 + math.erf(t / (SIGMA * math.sqrt(2))))


def _strip_moments(lo, hi) -> tuple[float, float, float]:
    """Mass and first moments of N(0, 0.3 I) over {lo(y) <= x <= hi(y), -1 <= y <= 1} by quad."""
    kinks = [(1 - math.sqrt(2.2)) / 2, -0.9]

    def inner(y: float, what: int) -> float:
        a, b = lo(y), hi(y)
        if b <= a:
            return 0.0
        if what == 1:  # int x phi_x dx = sigma^2 (phi_x(a) - phi_x(b))
            return _gauss_1d(y) * SIGMA**2 * (_gauss_1d(a) - _gauss_1d(b))
        m = _gauss_1d(y) * (_cdf(b) - _cdf(a))
        return m * y if what == 2 else m

    opts = {"epsabs": 1e-15, "epsrel": 1e-13, "limit": 200, "points": kinks}
    m, mx, my = (quad(inner, -1.0, 1.0, args=(k,), **opts)[0] for k in range(3))
    return m, mx / m, my / m


@pytest.mark.parametrize("backend", BACKENDS)
def test_lone_rabbits_cover_their_ground_quad_reference(exp2_world, backend):
    """A lone rabbit on each ground region owns all of it: mass and centroid against quad."""
    left = _strip_moments(lambda y: -1.6, lambda y: -math.sqrt((1 + y * y) / 2))
    right = _strip_moments(lambda y: max(1 - y * y, 0.7 - y), lambda y: 1.6)
    p = np.array([[-1.4, 0.0], [1.4, 0.0]])
    part = partition(exp2_world, ["rabbit", "rabbit"], p, backend=backend)
    tol_c, tol_m = (1e-6, 1e-5) if backend == "exact" else (2e-3, 5e-3)
    for i, (m, cx, cy) in enumerate([left, right]):
        assert part.mass[i] == pytest.approx(m, rel=tol_m)
        assert np.hypot(*(part.centroid[i] - [cx, cy])) <= tol_c


@pytest.mark.parametrize(("backend", "definition"), COMBOS)
def test_single_turtle_owns_the_arena(exp2_world, backend, definition):
    """One robot alone (GEOS gives no diagram for one site): its cell is its whole domain."""
    part = partition(exp2_world, ["turtle"], [[0.3, -0.4]], backend=backend, definition=definition)
    s = SIGMA * math.sqrt(2)
    mass = erf(1.6 / s) * erf(1.0 / s)
    assert part.mass[0] == pytest.approx(mass, rel=1e-9 if backend == "exact" else 1e-5)
    np.testing.assert_allclose(part.centroid[0], [0.0, 0.0], atol=1e-9)
    assert part.unassigned_mass <= 1e-9 * mass
    if backend == "exact":
        assert part.cells[0].area == pytest.approx(6.4, rel=1e-9)


# ----------------------------------------------------------------------------- 7. degenerate


@pytest.mark.parametrize(("backend", "definition"), COMBOS)
def test_component_with_one_and_with_two_robots(exp2_world, backend, definition):
    """A rabbit alone on the left ground owns all of it; two on the right split it by bisector."""
    p = np.array([[-1.3, 0.2], [1.3, 0.4], [1.4, -0.3]])
    opts = {"shape": (400, 250)} if backend == "grid" else {}
    part = partition(exp2_world, ["rabbit"] * 3, p, backend=backend, definition=definition, **opts)
    atoms = polygon_moments([a.geometry for a in exp2_world.atoms], exp2_world.density)
    left, right = [a.index for a in exp2_world.atoms if a.terrain == "ground"]
    rel, atol = (1e-9, 1e-9) if backend == "exact" else (2e-3, 2e-3)
    assert part.mass[0] == pytest.approx(atoms.mass[left], rel=rel)
    assert part.mass[1] + part.mass[2] == pytest.approx(atoms.mass[right], rel=rel)
    np.testing.assert_allclose(part.centroid[0], atoms.first[left] / atoms.mass[left], atol=atol)
    if backend == "exact":
        # Cell of robot 1 = right ground on robot 1's side of the bisector.
        mid, normal = 0.5 * (p[1] + p[2]), p[1] - p[2]
        far = 10 * np.array([-normal[1], normal[0]]) / np.linalg.norm(normal)
        half = shapely.Polygon(
            [mid + far, mid + far + 10 * normal, mid - far + 10 * normal, mid - far]
        )
        want = shapely.intersection(exp2_world.atoms[right].geometry, half)
        assert shapely.symmetric_difference(part.cells[1], want, grid_size=SNAP).area < 1e-9


OFFSETS = [0.0, 1e-13, 1e-10, 1e-9, 3e-9, 1e-8, 1e-6]


@pytest.mark.parametrize("offset", OFFSETS)
@pytest.mark.parametrize("twin", [0, 6], ids=["rabbit", "turtle"])
@pytest.mark.parametrize(("backend", "definition"), COMBOS)
def test_coincident_robots(exp2, partitioners, backend, definition, twin, offset):
    """A robot and its twin (same species) at an offset: never an error; merged (offset below
    MERGE_DISTANCE) they share their cell equally; the pair owns what the robot alone did."""
    world = exp2.world
    species = [*exp2.species_of_team, exp2.species_of_team[twin]]
    p = np.vstack([exp2.positions, exp2.positions[twin] + offset * np.array([0.6, 0.8])])
    access = world.locate(species, p)
    P = partitioners[backend, definition]
    part = P(p, access)
    alone = P(p[:-1], access[:-1])
    pair = part.mass[twin] + part.mass[-1]
    assert np.isfinite(part.centroid).all() and np.isfinite(part.cost).all()
    if offset < MERGE_DISTANCE:
        assert part.mass[twin] == pytest.approx(part.mass[-1], rel=1e-12)
        np.testing.assert_allclose(part.centroid[twin], part.centroid[-1], atol=1e-12)
        assert pair == pytest.approx(alone.mass[twin], rel=1e-9)
        others = np.arange(len(p) - 1) != twin
        np.testing.assert_allclose(part.mass[:-1][others], alone.mass[others], rtol=1e-9)
        if backend == "exact":
            assert part.cells[twin].equals(part.cells[-1])
    elif backend == "exact":  # the pair's cell differs from the lone cell by O(offset)
        assert abs(pair - alone.mass[twin]) <= 2 * offset + 1e-12
    else:  # raster centres tied between the robot and a neighbour may now go to the twin
        assert abs(pair - alone.mass[twin]) <= 1e-2 * alone.mass[twin]
    if definition == "capable":
        assert part.mass.sum() == pytest.approx(part.accessible_mass, rel=1e-9)
    # Which of the two comes first does not matter either (nor does any other order).
    perm = np.random.default_rng(0).permutation(len(p))
    again = P(p[perm], access[perm])
    np.testing.assert_allclose(again.mass, part.mass[perm], rtol=0, atol=1e-12)
    np.testing.assert_allclose(again.centroid, part.centroid[perm], rtol=0, atol=1e-12)


@pytest.mark.parametrize(("backend", "definition"), COMBOS)
def test_rabbit_and_turtle_on_one_spot(exp2, partitioners, backend, definition):
    """A rabbit on top of a turtle: they share the ground they both reach; the water stays the
    turtle's; together they own what the turtle owned alone."""
    world = exp2.world
    spot = [1.3, 0.5]
    species = ["turtle", "rabbit", "turtle", "turtle"]
    p = np.array([spot, spot, [-1.0, 0.3], [0.6, 0.85]])
    P = partitioners[backend, definition]
    access = world.locate(species, p)
    part = P(p, access)
    alone = P(np.delete(p, 1, axis=0), np.delete(access, 1))
    assert part.mass[0] + part.mass[1] == pytest.approx(alone.mass[0], rel=1e-9)
    assert 0 < part.mass[1] < part.mass[0]
    if backend == "exact":
        turtle, rabbit = part.cells[0], part.cells[1]
        ground = world.domains[access[1]].geometry
        assert shapely.difference(rabbit, turtle, grid_size=SNAP).area < 1e-9  # shared part
        shared = shapely.intersection(turtle, ground, grid_size=SNAP)
        assert shapely.symmetric_difference(rabbit, shared, grid_size=SNAP).area < 1e-9


COLLINEAR = {
    # Bisectors off the raster centres of GRID_SHAPE (ties there go one way, breaking symmetry).
    "turtles-x": (["turtle"] * 5, np.column_stack([[-1.01, -0.51, 0.0, 0.51, 1.01], np.zeros(5)])),
    "rabbits-y": (["rabbit"] * 5, np.column_stack([np.full(5, 1.4), np.linspace(-0.5, 0.9, 5)])),
    "turtles-diag": (
        ["turtle"] * 5,
        np.column_stack([np.linspace(-1.2, 1.2, 5), np.linspace(-0.8, 0.8, 5)]),
    ),
}


@pytest.mark.parametrize("case", COLLINEAR)
@pytest.mark.parametrize(("backend", "definition"), COMBOS)
def test_collinear_robots(exp2_world, partitioners, backend, definition, case):
    species, p = COLLINEAR[case]
    access = exp2_world.locate(species, p)
    part = partitioners[backend, definition](p, access)
    assert part.mass.sum() == pytest.approx(part.accessible_mass, rel=1e-9)  # one species: no gap
    assert (part.mass > 0).all()
    if case == "turtles-x":
        # N(0, 0.3 I) on the symmetric arena: strips mirror about x = 0, centroids on y = 0.
        tol = 1e-12 if backend == "exact" else 1e-9
        np.testing.assert_allclose(part.mass, part.mass[::-1], rtol=1e-9, atol=tol)
        np.testing.assert_allclose(part.centroid[:, 1], 0.0, atol=1e-9)
        bisectors = 0.5 * (p[1:, 0] + p[:-1, 0])
        edges = np.concatenate([[-1.6], bisectors, [1.6]])
        assert ((part.centroid[:, 0] > edges[:-1]) & (part.centroid[:, 0] < edges[1:])).all()
    if case == "turtles-diag" and backend == "exact":
        # Symmetric under the point reflection q -> -q.
        np.testing.assert_allclose(part.mass, part.mass[::-1], rtol=1e-9)
        np.testing.assert_allclose(part.centroid, -part.centroid[::-1], atol=1e-9)


@pytest.mark.parametrize(("backend", "definition"), COMBOS)
def test_cells_without_density_mass_are_flagged_empty(exp2, backend, definition):
    """A tight Gaussian in the top-right corner: the left rabbits' cells carry no mass."""
    density = Gaussian([1.5, 0.9], [[1e-3, 0.0], [0.0, 1e-3]])
    world = build_world(exp2.terrains, exp2.species, density, exp2.arena)
    p = exp2.positions
    part = partition(world, exp2.species_of_team, p, backend=backend, definition=definition)
    empty = part.empty
    assert empty[:3].all() and not empty.all()
    assert (part.mass[empty] <= 1e-14 * part.accessible_mass).all()
    np.testing.assert_array_equal(part.centroid[empty], p[empty])
    np.testing.assert_array_equal(part.gradient()[empty], 0.0)
    assert np.isfinite(part.centroid).all() and np.isfinite(part.cost).all()
    assert (part.mass[~empty] > 1e-14 * part.accessible_mass).all()
    if definition == "capable":
        assert part.mass.sum() == pytest.approx(part.accessible_mass, rel=1e-9)


@pytest.mark.parametrize("backend", BACKENDS)
def test_callable_density_zero_on_the_left(exp2, backend):
    """A density that vanishes on the left ground (triangle quadrature path): exact zeros there,
    flagged empty; ``phi = max(x + 0.6, 0)^4`` is C^3, so the quadrature stays accurate."""
    density = CallableDensity(lambda q: np.maximum(q[:, 0] + 0.6, 0.0) ** 4, name="ramp")
    # A coarse world and long quadrature edges keep the triangle path quick.
    world = build_world(exp2.terrains, exp2.species, density, exp2.arena, tolerance=1e-3)
    opts = {"max_edge": 0.5} if backend == "exact" else {"shape": (320, 200)}
    p = exp2.positions
    part = partition(world, exp2.species_of_team, p, backend=backend, **opts)
    assert part.empty.tolist() == [True] * 3 + [False] * 7
    np.testing.assert_array_equal(part.mass[:3], 0.0)
    np.testing.assert_array_equal(part.centroid[:3], p[:3])
    # int_{-0.6}^{1.6} int_{-1}^{1} (x + 0.6)^4 dy dx = 2 * 2.2^5 / 5
    total = 2 * 2.2**5 / 5
    rel = 1e-9 if backend == "exact" else 1e-4
    assert part.mass.sum() == pytest.approx(total, rel=rel)
    assert part.accessible_mass == pytest.approx(total, rel=rel)


BOUNDARY_TEAMS = {
    "left-curve": (["rabbit"], [[-math.sqrt((1 + 0.3**2) / 2), 0.3]]),
    "right-line": (["rabbit"], [[1.2, -0.5]]),
    "right-corner": (["rabbit"], [[1.6, 1.0]]),
    "arena-edge": (["turtle"], [[0.0, -1.0]]),
}


@pytest.mark.parametrize("case", BOUNDARY_TEAMS)
@pytest.mark.parametrize(("backend", "definition"), COMBOS)
def test_robot_on_a_boundary_is_partitioned(exp2, partitioners, backend, definition, case):
    world = exp2.world
    species, extra = BOUNDARY_TEAMS[case]
    species = [*exp2.species_of_team, *species]
    p = np.vstack([exp2.positions, extra])
    access = world.locate(species, p)
    part = partitioners[backend, definition](p, access)
    assert np.isfinite(part.centroid).all()
    assert part.mass[-1] > 0
    if definition == "capable":
        assert part.mass.sum() == pytest.approx(part.accessible_mass, rel=1e-9)
    if backend == "exact":
        dom = world.domains[access[-1]].geometry
        assert shapely.difference(part.cells[-1], dom, grid_size=SNAP).area < 1e-9


# ----------------------------------------------------------------------------- API


def test_the_registry_names_every_backend_once(exp2_world):
    """``make_partitioner`` builds from the registry; its names are the settings' choices."""
    assert tuple(PARTITIONERS) == BACKENDS
    for name, cls in PARTITIONERS.items():
        made = make_partitioner(exp2_world, name, **({"shape": (8, 5)} if name == "grid" else {}))
        assert type(made) is cls and made.backend == name
        assert made([[0.0, 0.0]], exp2_world.locate(["turtle"], [[0.0, 0.0]])).backend == name


def test_unknown_backend_and_definition_are_refused(exp2_world):
    with pytest.raises(ArgumentError, match="exact"):
        make_partitioner(exp2_world, "raster")
    with pytest.raises(ArgumentError, match="capable"):
        make_partitioner(exp2_world, "exact", "voronoi")
    # Both backends keep cell polygons (tests/partition/test_partition_queries.py).
    cells = partition(exp2_world, ["turtle"], [[0.0, 0.0]], backend="grid", shape=(8, 5)).cells
    assert len(cells) == 1 and cells[0].area > 0
