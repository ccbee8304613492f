"""Tests of the world layer: polygonised terrains, components, accessible domains, placement
(paper, Section II) and the errors a user gets for a broken world or team."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import shapely
from scipy.integrate import quad

from terracover.errors import ArgumentError, PlacementError, TerrainError
from terracover.expr import parse_inequality
from terracover.world.arena import Arena
from terracover.world.density import Gaussian
from terracover.world.polygonize import DEFAULT_TOLERANCE, inequality_set, intersection_set
from terracover.world.species import Species
from terracover.world.terrain import TerrainSpec
from terracover.world.world import World, build_world

ARENA = Arena()
GAUSS = Gaussian([0.0, 0.0], [[0.3, 0.0], [0.0, 0.3]])
RABBIT = Species("rabbit", ("ground",))
TURTLE = Species("turtle", ("ground", "water"))
SNAP = 1e-12  # snap-rounded overlay for measuring (GEOS's floating overlay is not robust)


def spec(name: str, *regions: list[str], rest: bool = False) -> TerrainSpec:
    return TerrainSpec(
        name, regions=tuple(tuple(parse_inequality(t) for t in r) for r in regions), rest=rest
    )


def world_of(*terrains: TerrainSpec, species=(RABBIT, TURTLE), **kw) -> World:
    return build_world(terrains, species, GAUSS, ARENA, **kw)


def point_in(message: str) -> tuple[float, float]:
    """The '(x, y)' point a message names."""
    m = re.search(r"\((-?[\d.e+-]+), (-?[\d.e+-]+)\)", message)
    assert m, message
    return float(m.group(1)), float(m.group(2))


# ----------------------------------------------------------------------------- the paper's worlds

LEFT = ["2*x**2 - y**2 - 1 >= 0", "x < 0"]
RIGHT = ["x + y**2 - 1 >= 0", "x + y - 0.7 >= 0"]


def test_exp2_world_components_and_domains(exp2_world: World):
    w = exp2_world
    assert [a.name for a in w.atoms] == ["ground.1", "ground.2", "water.1"]
    assert [a.region for a in w.atoms] == [0, 1, None]
    assert sum(a.area for a in w.atoms) == pytest.approx(ARENA.area, rel=1e-12)
    geoms = [a.geometry for a in w.atoms]
    for i in range(3):
        for j in range(i + 1, 3):
            assert shapely.intersection(geoms[i], geoms[j], grid_size=SNAP).area < 1e-9
    assert [(d.name, d.species, d.atoms) for d in w.domains] == [
        ("ground.1", "rabbit", (0,)),
        ("ground.2", "rabbit", (1,)),
        ("ground+water", "turtle", (0, 1, 2)),
    ]
    assert w.domains[2].area == pytest.approx(ARENA.area, rel=1e-12)
    assert w.domain_atoms.tolist() == [[True, False, False], [False, True, False], [True] * 3]


def test_exp2_team_is_located(exp2):
    access = exp2.world.locate(exp2.species_of_team, exp2.positions)
    assert access.tolist() == [0, 0, 0, 1, 1, 1, 2, 2, 2, 2]


def test_exp1_world(exp1):
    w = exp1.world
    assert [a.name for a in w.atoms] == ["ground.1", "water.1"]
    assert w.atoms[0].area == pytest.approx(3.2, rel=1e-12)
    assert w.locate(exp1.species_of_team, exp1.positions).tolist() == [0] * 5 + [1] * 5


@pytest.mark.parametrize(
    ("where", "species", "point", "domain"),
    [
        ("exp1", "rabbit", (0.0, 0.3), "ground"),  # on x = 0
        ("exp1", "rabbit", (0.0, -1.0), "ground"),  # and on the arena's edge
        ("exp2", "rabbit", (-math.sqrt((1 + 0.3**2) / 2), 0.3), "ground.1"),  # 2x^2 - y^2 = 1
        ("exp2", "rabbit", (-1.0, -1.0), "ground.1"),  # the curve meets the arena's edge
        ("exp2", "rabbit", (1.2, -0.5), "ground.2"),  # on x + y = 0.7
        ("exp2", "rabbit", (1 - 0.6**2, 0.6), "ground.2"),  # on x + y^2 = 1
        ("exp2", "rabbit", (1.6, 1.0), "ground.2"),  # the arena's corner
        ("exp2", "turtle", (-1.6, 1.0), "ground+water"),
    ],
)
def test_robot_on_a_boundary_is_located_in_its_domain(exp1, exp2, where, species, point, domain):
    w = (exp1 if where == "exp1" else exp2).world
    (k,) = w.locate([species], [point])
    assert w.domains[k].name == domain
    assert w.domains[k].species == species


@pytest.mark.parametrize(
    "point",
    [(-1e-4, 0.3), (-math.sqrt((1 + 0.3**2) / 2) + 1e-4, 0.3)],
    ids=["exp1-water", "exp2-water"],
)
def test_robot_just_off_its_ground_is_refused(exp1, exp2, point):
    w = (exp1 if point[0] > -0.5 else exp2).world
    with pytest.raises(PlacementError, match=r"robot 0 \(rabbit\).*terrain 'water'"):
        w.locate(["rabbit"], [point])


# ----------------------------------------------------------------------------- world errors


def test_overlapping_terrains_are_refused():
    with pytest.raises(TerrainError) as err:
        world_of(spec("ground", ["x >= 0"]), spec("mud", ["x >= 0.5"]), spec("water", rest=True))
    msg = str(err.value)
    assert "'ground'" in msg and "'mud'" in msg and "overlap" in msg
    x, _ = point_in(msg)
    assert x >= 0.5  # the point named is in the overlap


def test_a_hole_is_refused():
    with pytest.raises(TerrainError) as err:
        world_of(spec("ground", ["x >= 0.5"]), spec("water", ["x <= -0.5"]))
    msg = str(err.value)
    assert "uncovered" in msg and "rest" in msg and "'ground'" in msg and "'water'" in msg
    x, y = point_in(msg)
    assert -0.5 < x < 0.5 and -1 <= y <= 1


@pytest.mark.parametrize(
    ("regions", "k", "text"),
    [
        ([["x >= 5"]], 0, "x >= 5"),
        ([["x >= 0"], ["x**2 + y**2 + 1 <= 0"]], 1, "x**2 + y**2 + 1 <= 0"),
    ],
)
def test_a_region_without_area_is_refused(regions, k, text):
    with pytest.raises(TerrainError) as err:
        world_of(spec("ground", *regions), spec("water", rest=True))
    msg = str(err.value)
    assert "'ground'" in msg and f"region {k}" in msg and text in msg and "no area" in msg


def test_a_rest_terrain_without_area_is_refused():
    with pytest.raises(TerrainError, match=r"'water' \('the rest'\) has no area"):
        world_of(spec("ground", ["x >= -2"]), spec("water", rest=True))


def test_unknown_terrain_in_a_species_is_refused():
    with pytest.raises(TerrainError) as err:
        world_of(
            spec("ground", ["x >= 0"]),
            spec("water", rest=True),
            species=(Species("crab", ("ground", "lava")),),
        )
    msg = str(err.value)
    assert "'crab'" in msg and "'lava'" in msg and "ground" in msg and "water" in msg


@pytest.mark.parametrize(
    "build",
    [
        lambda: TerrainSpec("ground", regions=((parse_inequality("x >= 0"),),), rest=True),
        lambda: TerrainSpec("ground"),
        lambda: world_of(spec("a", ["x >= 0"]), spec("a", rest=True)),
        lambda: world_of(spec("a", rest=True), spec("b", rest=True)),
        lambda: world_of(spec("ground", rest=True), species=(RABBIT, RABBIT)),
        lambda: Species("rabbit", ()),
    ],
    ids=[
        "rest-and-regions",
        "no-regions",
        "dup-terrain",
        "two-rests",
        "dup-species",
        "no-terrain",
    ],
)
def test_malformed_worlds_are_refused(build):
    with pytest.raises(TerrainError):
        build()


@pytest.mark.parametrize("tolerance", [0.0, -1e-6, math.nan, math.inf, "2e-6", True])
def test_a_bad_geometry_tolerance_is_an_argument_error(tolerance):
    with pytest.raises(ArgumentError, match="geometry tolerance must be positive and finite"):
        world_of(spec("ground", rest=True), tolerance=tolerance)


def test_robot_outside_the_arena(exp2_world):
    with pytest.raises(PlacementError) as err:
        exp2_world.locate(["turtle", "turtle"], [[0.0, 0.0], [1.7, 0.2]])
    msg = str(err.value)
    assert err.value.robot == 1
    assert "robot 1" in msg and "outside the arena" in msg and "1.7" in msg


def test_robot_on_a_terrain_its_species_cannot_use(exp2_world):
    with pytest.raises(PlacementError) as err:
        exp2_world.locate(["turtle", "rabbit", "rabbit"], [[0.0, 0.0], [-1.3, 0.6], [0.0, 0.1]])
    msg = str(err.value)
    assert err.value.robot == 2
    assert "robot 2 (rabbit)" in msg and "'water'" in msg and "water.1" in msg
    assert "it can use: ground" in msg


def test_unknown_species_gets_a_hint(exp2_world):
    with pytest.raises(PlacementError) as err:
        exp2_world.locate(["rabbit", "rabit"], [[-1.3, 0.6], [-1.3, 0.5]])
    msg = str(err.value)
    assert err.value.robot == 1
    assert "robot 1" in msg and "'rabit'" in msg and "did you mean 'rabbit'" in msg
    with pytest.raises(PlacementError) as err:
        exp2_world.locate(["zebra"], [[-1.3, 0.6]])
    assert "species are: rabbit, turtle" in str(err.value) and "did you mean" not in str(err.value)


def test_species_and_positions_must_match(exp2_world):
    with pytest.raises(PlacementError, match="1 species for 2 positions"):
        exp2_world.locate(["rabbit"], [[-1.3, 0.6], [-1.3, 0.5]])


# ----------------------------------------------------------------------------- polygonize


def _quad(f, points=()) -> float:
    return quad(f, -1.0, 1.0, points=points or None, epsabs=1e-13, epsrel=1e-13, limit=200)[0]


KINK = (1 - math.sqrt(2.2)) / 2  # where x = 1 - y^2 meets x = 0.7 - y
REGIONS = {
    # x from -1.6 to -sqrt((1 + y^2) / 2)
    "left": (LEFT, _quad(lambda y: 1.6 - math.sqrt((1 + y * y) / 2))),
    # x from max(1 - y^2, 0.7 - y) to 1.6
    "right": (RIGHT, _quad(lambda y: max(0.0, 1.6 - max(1 - y * y, 0.7 - y)), (KINK, -0.9))),
}
# The true boundary curves inside the arena, as parametrised samples.
_Y = np.linspace(-1.0, 1.0, 2001)
CURVES = {
    "left": np.column_stack([-np.sqrt((1 + _Y**2) / 2), _Y]),
    "right": np.vstack(
        [
            np.column_stack([1 - _Y[_Y >= KINK] ** 2, _Y[_Y >= KINK]]),
            np.column_stack(
                [0.7 - _Y[(_Y <= KINK) & (_Y >= -0.9)], _Y[(_Y <= KINK) & (_Y >= -0.9)]]
            ),
        ]
    ),
}
SETTINGS = [(DEFAULT_TOLERANCE, 400), (1e-4, 40), (1e-3, 16)]


@pytest.mark.parametrize(("tolerance", "resolution"), SETTINGS)
@pytest.mark.parametrize("region", REGIONS)
def test_region_area_against_quad(region, tolerance, resolution):
    ineqs, area = REGIONS[region]
    g = intersection_set(
        [parse_inequality(t) for t in ineqs], ARENA, tolerance=tolerance, resolution=resolution
    )
    assert g.geom_type == "Polygon" and g.is_valid
    assert abs(g.area - area) <= tolerance * g.length


def _distance_to_boundary(points, ineqs) -> np.ndarray:
    """First-order distance to the nearest of the set's boundaries: each ``|g| / |grad g|``
    and the arena's edges."""
    out = [
        np.abs(points[:, 0] - ARENA.xmin),
        np.abs(points[:, 0] - ARENA.xmax),
        np.abs(points[:, 1] - ARENA.ymin),
        np.abs(points[:, 1] - ARENA.ymax),
    ]
    for q in ineqs:
        out.append(np.abs(q.value(points)) / np.linalg.norm(q.gradient(points), axis=1))
    return np.min(out, axis=0)


@pytest.mark.parametrize(("tolerance", "resolution"), SETTINGS)
@pytest.mark.parametrize("region", REGIONS)
def test_polygon_is_within_tolerance_of_the_curves(region, tolerance, resolution):
    """Hausdorff distance polygon <-> true boundary <= tolerance, both ways: vertices and chord
    midpoints lie within it of the curves, and every curve point within it of the polygon."""
    ineqs = [parse_inequality(t) for t in REGIONS[region][0]]
    g = intersection_set(ineqs, ARENA, tolerance=tolerance, resolution=resolution)
    ring = shapely.get_coordinates(g.exterior)
    mids = 0.5 * (ring[1:] + ring[:-1])
    bound = tolerance * (1 + 1e-6) + 1e-12
    assert _distance_to_boundary(ring, ineqs).max() <= 1e-9 * tolerance + 1e-13
    assert _distance_to_boundary(mids, ineqs).max() <= bound
    back = shapely.distance(g.exterior, shapely.points(CURVES[region]))
    assert back.max() <= bound


def test_set_that_is_everywhere_or_nowhere():
    full = inequality_set(parse_inequality("x**2 + y**2 + 1 >= 0"), ARENA)
    assert full.equals(ARENA.polygon)
    assert full.area == pytest.approx(ARENA.area, rel=1e-15)
    assert inequality_set(parse_inequality("-x**2 - y**2 - 1 >= 0"), ARENA).is_empty
    none = intersection_set([parse_inequality("x >= 0"), parse_inequality("x <= -0.5")], ARENA)
    assert none.is_empty
    assert intersection_set([], ARENA).equals(ARENA.polygon)


@pytest.mark.parametrize("tolerance", [DEFAULT_TOLERANCE, 1e-4])
def test_ring_shaped_region_has_a_hole(tolerance):
    ineqs = [parse_inequality("x**2 + y**2 - 0.1 >= 0"), parse_inequality("0.5 - x**2 - y**2 >= 0")]
    g = intersection_set(ineqs, ARENA, tolerance=tolerance)
    assert g.geom_type == "Polygon" and g.is_valid
    assert len(g.interiors) == 1
    assert g.area == pytest.approx(math.pi * 0.4, abs=tolerance * g.length)
    assert not g.contains(shapely.Point(0.0, 0.0)) and g.contains(shapely.Point(0.5, 0.0))
    hole = shapely.Polygon(g.interiors[0])
    assert hole.area == pytest.approx(math.pi * 0.1, abs=tolerance * hole.length)


def test_region_with_two_components():
    """``x**2 - 0.25 >= 0`` holds for |x| >= 0.5: two ground components, named left to right."""
    single = inequality_set(parse_inequality("x**2 - 0.25 >= 0"), ARENA)
    assert single.geom_type == "MultiPolygon" and len(single.geoms) == 2
    assert single.area == pytest.approx(2 * 1.1 * 2.0, rel=1e-12)

    w = world_of(spec("ground", ["x**2 - 0.25 >= 0"]), spec("water", rest=True))
    assert [a.name for a in w.atoms] == ["ground.1", "ground.2", "water.1"]
    left, right = w.atoms[0].geometry, w.atoms[1].geometry
    assert left.bounds[2] == pytest.approx(-0.5, abs=1e-12)
    assert right.bounds[0] == pytest.approx(0.5, abs=1e-12)
    assert [a.region for a in w.atoms] == [0, 0, None]
    names = [(d.species, d.name) for d in w.domains]
    assert names == [("rabbit", "ground.1"), ("rabbit", "ground.2"), ("turtle", "ground+water")]
    assert w.locate(["rabbit", "rabbit", "turtle"], [[-1, 0], [1, 0], [0, 0]]).tolist() == [0, 1, 2]
    with pytest.raises(PlacementError, match="water"):
        w.locate(["rabbit"], [[0.0, 0.0]])


# ----------------------------------------------------------------------------- where errors are


def _located(message: str) -> tuple[str | None, int | None, str | None]:
    """What a reader of messages alone could locate: the regexes a scenario once used."""
    m = re.match(r"terrain '([^']+)', region (\d+) ", message)
    if m:
        return m[1], int(m[2]), "regions"
    m = re.match(r"terrains '([^']+)' and '([^']+)' overlap", message)
    if m:
        return m[2], None, None
    m = re.match(r"terrain '([^']+)' \('the rest'\)", message)
    if m:
        return m[1], None, "rest"
    return None, None, None


BOWTIE = shapely.Polygon([(0, 0), (1, 1), (1, 0), (0, 1)])


@pytest.mark.parametrize(
    ("build", "where", "message"),
    [
        (
            lambda: world_of(spec("ground", ["x >= 0"], ["x >= 5"]), spec("water", rest=True)),
            ("ground", 1, "regions"),
            "terrain 'ground', region 1 (x >= 5) has no area in the arena",
        ),
        (
            lambda: world_of(
                spec("ground", ["x >= 0"]), spec("mud", ["x >= 0.5"]), spec("water", rest=True)
            ),
            ("mud", None, None),
            "terrains 'ground' and 'mud' overlap",
        ),
        (
            lambda: world_of(spec("ground", ["x >= -2"]), spec("water", rest=True)),
            ("water", None, "rest"),
            "terrain 'water' ('the rest') has no area in the arena",
        ),
        (
            lambda: world_of(spec("ground", rest=True), spec("water", rest=True)),
            ("water", None, "rest"),
            "only one terrain can be 'the rest of the arena'",
        ),
        (
            lambda: world_of(spec("ground", ["x >= 0"]), spec("ground", rest=True)),
            ("ground", None, None),
            "terrain names must be unique; repeated: ground",
        ),
        (
            lambda: world_of(
                TerrainSpec("ground", geometry=shapely.box(5.0, 5.0, 6.0, 6.0)),
                spec("water", rest=True),
            ),
            ("ground", None, "map"),
            "terrain 'ground': its map has no area in the arena",
        ),
        (
            lambda: TerrainSpec("lake", geometry=BOWTIE),
            ("lake", None, "map"),
            "terrain 'lake': invalid polygon (Self-intersection",
        ),
        (
            lambda: TerrainSpec("lake", rest=True, geometry=shapely.box(0.0, 0.0, 1.0, 1.0)),
            ("lake", None, None),
            "terrain 'lake' needs exactly one of",
        ),
        (
            lambda: world_of(
                spec("ground", ["x >= 1"], ["x*y/(x**2 + y**2 - 0.25) >= 0", "x <= 0"]),
                spec("water", rest=True),
            ),
            ("ground", 1, "regions"),
            "the boundary of 'x*y/(x**2 + y**2 - 0.25) >= 0' crosses itself",
        ),
    ],
    ids=[
        "region-no-area",
        "overlap",
        "rest-no-area",
        "two-rests",
        "duplicate",
        "map-no-area",
        "invalid-map",
        "two-kinds",
        "boundary-crosses",
    ],
)
def test_terrain_errors_say_where_in_their_fields(build, where, message):
    with np.errstate(all="ignore"), pytest.raises(TerrainError) as err:
        build()
    exc = err.value
    assert (exc.terrain, exc.region, exc.key) == where
    assert exc.message == str(exc) and str(exc).startswith(message)
    # The fields carry at least what the message's text told a reader before they existed.
    for field, parsed in zip(where, _located(str(exc)), strict=True):
        assert parsed is None or field == parsed
