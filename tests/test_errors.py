"""errors.py's promise: every error terracover raises is a :class:`TerracoverError`.

The public API is called with bad arguments -- wrong shapes and types, NaN, negative numbers,
unknown names, broken files -- and whatever it raises must be one of ours: a bare
``ValueError``, ``KeyError``, ``TypeError``, ``IndexError`` or ``AttributeError`` from deep
inside (numpy, shapely, a missing check) breaks the promise. A table of cases says what each
call must raise; hypothesis then feeds arbitrary values to the same entry points, where any
exception at all must be a ``TerracoverError`` (a call may also succeed).

Calls with the wrong number of arguments are left out: Python raises their ``TypeError``
before any of terracover's code runs.
"""

from __future__ import annotations

import contextlib
import math
import pickle
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import terracover
from terracover import (
    Arena,
    ArgumentError,
    CallableDensity,
    Controller,
    Cubic,
    ExpressionError,
    FilterConfig,
    Gaussian,
    GaussianMixture,
    Linear,
    OutputError,
    PlacementError,
    SafetyFilterError,
    ScenarioError,
    SimulationConfig,
    Species,
    TerracoverError,
    TerrainError,
    TerrainSpec,
    Uniform,
    build_world,
    load_scenario,
    make_partitioner,
    parse_expression,
    parse_inequality,
    partition,
    simulate,
    simulate_world,
)
from terracover.control.barriers.collision import CollisionBarrier
from terracover.control.barriers.distance import domain_barrier, synthesise_barrier
from terracover.control.barriers.terrain import MinBarrier, TerrainBarrier
from terracover.control.barriers.walls import WallBarrier, walls
from terracover.control.coverage import coverage_input, gains
from terracover.control.qp import (
    QP,
    BatchQP,
    build_batch_qp,
    build_qp,
    solve_batch,
    solve_batch_or_raise,
    solve_qp,
)
from terracover.errors import StudyError
from terracover.export import RobotariumOptions, export_robotarium, write_robotarium
from terracover.export.numpy_code import (
    constraint_derivatives,
    emit_constraint_function,
    emit_expression,
)
from terracover.expr import Add, Call, Const, Inequality, Pow, Var
from terracover.io.density_maps import read_density_raster
from terracover.io.maps import load_label_image, raster_terrains, read_vector_map, rgb_to_labels
from terracover.io.output import check_target, staged_folder, write_text_atomic
from terracover.io.results import ResultsWriter, summary_data, write_results
from terracover.io.team import read_team_csv, team_to_csv
from terracover.io.trajectory import TrajectoryWriter, read_trajectory
from terracover.metrics import RunSummary, summarize
from terracover.scenario import Scenario
from terracover.world.arena import as_points
from terracover.world.polygonize import inequality_set, intersection_set
from terracover.world.raster_density import RasterDensity
from terracover.world.terrain import build_terrains

G = Gaussian([0.0, 0.0], [[0.3, 0.0], [0.0, 0.3]])
X = Var("x")
INEQ = parse_inequality("x >= 0")
PTS = np.array([[0.1, 0.2], [0.5, -0.3]])
RABBIT = Species("rabbit", ("ground",))
GROUND = TerrainSpec("ground", regions=((INEQ,),))
WATER = TerrainSpec("water", rest=True)
BOWTIE = shapely.Polygon([(0, 0), (1, 1), (1, 0), (0, 1)])
WALL = WallBarrier(0, 1.0, -1.6, "wall x >= -1.6")
DT = 0.033


@cache
def world() -> terracover.World:
    return build_world([GROUND, WATER], [RABBIT, Species("turtle", ("ground", "water"))], G)


@cache
def collisions() -> CollisionBarrier:
    return CollisionBarrier(0.17, Cubic(), DT, 0.2)


def batch() -> BatchQP:
    return build_batch_qp(np.zeros((2, 2)), np.zeros((2, 1, 2)), np.zeros((2, 1)))


def summary(n: int = 2) -> RunSummary:
    zeros = np.zeros(n)
    return RunSummary(2, True, {}, {}, zeros, zeros, zeros, 0, 0, 0, 0.0)


def geojson(tmp: Path, text: str) -> Path:
    path = tmp / "map.geojson"
    path.write_text(text)
    return path


@dataclass(frozen=True)
class Ctx:
    """What some cases need: a temporary folder and a loaded scenario."""

    tmp: Path
    scenario: Scenario


#: ``(id, the call, the error it must raise)``; every one is a TerracoverError.
CASES: list[tuple[str, Callable[[Ctx], object], type[TerracoverError]]] = [
    # --- world/arena.py
    ("arena-string", lambda c: Arena("a", 1.0, -1.0, 1.0), ArgumentError),  # type: ignore[arg-type]
    ("arena-nan", lambda c: Arena(math.nan, 1.0, -1.0, 1.0), ArgumentError),
    ("arena-empty", lambda c: Arena(0.0, 0.0, -1.0, 1.0), ArgumentError),
    ("arena-contains-shape", lambda c: Arena().contains([[0.0, 0.0, 0.0]]), ArgumentError),
    ("arena-contains-tol", lambda c: Arena().contains(PTS, tol=-1.0), ArgumentError),
    ("as-points-text", lambda c: as_points("ab"), ArgumentError),
    ("as-points-ragged", lambda c: as_points([[1.0, 2.0], [3.0]]), ArgumentError),
    ("as-points-nan", lambda c: as_points([[math.nan, 0.0]]), ArgumentError),
    ("as-points-shape", lambda c: as_points(np.zeros((2, 3))), ArgumentError),
    ("as-points-none", lambda c: as_points(None), ArgumentError),  # type: ignore[arg-type]
    # --- world/density.py
    ("gaussian-mean-shape", lambda c: Gaussian([0.0], np.eye(2)), ArgumentError),
    ("gaussian-mean-text", lambda c: Gaussian("ab", np.eye(2)), ArgumentError),
    ("gaussian-ragged", lambda c: Gaussian([0.0, 0.0], [[1.0, 0.0], [0.0]]), ArgumentError),
    ("gaussian-asymmetric", lambda c: Gaussian([0, 0], [[1, 2], [3, 4]]), ArgumentError),
    ("gaussian-negative", lambda c: Gaussian([0.0, 0.0], -np.eye(2)), ArgumentError),
    ("gaussian-nan", lambda c: Gaussian([math.nan, 0.0], np.eye(2)), ArgumentError),
    ("mixture-counts", lambda c: GaussianMixture([1.0], (G, G)), ArgumentError),
    ("mixture-negative", lambda c: GaussianMixture([-1.0], (G,)), ArgumentError),
    ("mixture-not-a-sequence", lambda c: GaussianMixture([1.0], 5), ArgumentError),  # type: ignore[arg-type]
    ("mixture-not-gaussian", lambda c: GaussianMixture([1.0], ("g",)), ArgumentError),  # type: ignore[arg-type]
    ("uniform-negative", lambda c: Uniform(-1.0), ArgumentError),
    ("uniform-text", lambda c: Uniform("1"), ArgumentError),  # type: ignore[arg-type]
    ("uniform-nan", lambda c: Uniform(math.nan), ArgumentError),
    ("callable-not-callable", lambda c: CallableDensity(5), ArgumentError),  # type: ignore[arg-type]
    ("callable-no-name", lambda c: CallableDensity(np.sum, name=""), ArgumentError),
    ("callable-scale", lambda c: CallableDensity(np.sum, length_scale=-1.0), ArgumentError),
    ("callable-returns-text", lambda c: CallableDensity(lambda q: "ab")(PTS), ArgumentError),
    ("callable-negative", lambda c: CallableDensity(lambda q: -q[:, 0] - 9)(PTS), ArgumentError),
    ("density-points-shape", lambda c: G([[0.0, 0.0, 0.0]]), ArgumentError),
    ("density-points-text", lambda c: G("ab"), ArgumentError),
    ("density-points-nan", lambda c: G([[math.nan, 0.0]]), ArgumentError),
    ("primitives-text", lambda c: G.x_primitives("a", [0.0]), ArgumentError),
    ("primitives-broadcast", lambda c: G.x_primitives([0, 1], [0, 1, 2]), ArgumentError),
    ("primitives-anchor", lambda c: G.x_primitives([0.0], [0.0], anchor=5), ArgumentError),  # type: ignore[arg-type]
    (
        "primitives-anchor-shape",
        lambda c: Uniform().x_primitives([0.0], [0.0], anchor=([0.0, 1.0, 2.0], [0.0])),
        ArgumentError,
    ),
    # --- world/terrain.py, species.py, world.py, polygonize.py
    ("terrain-no-name", lambda c: TerrainSpec("", rest=True), TerrainError),
    ("terrain-nothing", lambda c: TerrainSpec("g"), TerrainError),
    ("terrain-regions-text", lambda c: TerrainSpec("g", regions="x >= 0"), ArgumentError),  # type: ignore[arg-type]
    ("terrain-region-text", lambda c: TerrainSpec("g", regions=(("x >= 0",),)), ArgumentError),  # type: ignore[arg-type]
    ("terrain-rest-text", lambda c: TerrainSpec("g", rest="yes"), ArgumentError),  # type: ignore[arg-type]
    ("terrain-geometry-text", lambda c: TerrainSpec("g", geometry="POLYGON"), ArgumentError),  # type: ignore[arg-type]
    ("terrain-invalid-map", lambda c: TerrainSpec("g", geometry=BOWTIE), TerrainError),
    ("terrains-none", lambda c: build_terrains([], Arena()), TerrainError),
    ("terrains-text", lambda c: build_terrains("ab", Arena()), ArgumentError),  # type: ignore[arg-type]
    ("terrains-items", lambda c: build_terrains([GROUND, 5], Arena()), ArgumentError),  # type: ignore[list-item]
    ("terrains-arena", lambda c: build_terrains([WATER], "arena"), ArgumentError),  # type: ignore[arg-type]
    ("terrains-tolerance", lambda c: build_terrains([WATER], Arena(), tolerance=0), ArgumentError),
    (
        "terrains-resolution",
        lambda c: build_terrains([WATER], Arena(), resolution=2.5),  # type: ignore[arg-type]
        ArgumentError,
    ),
    ("terrains-duplicate", lambda c: build_terrains([GROUND, GROUND], Arena()), TerrainError),
    ("species-no-name", lambda c: Species("", ("g",)), TerrainError),
    ("species-terrains-text", lambda c: Species("r", "ground"), ArgumentError),  # type: ignore[arg-type]
    ("species-no-terrain", lambda c: Species("r", ()), TerrainError),
    ("species-twice", lambda c: Species("r", ("g", "g")), TerrainError),
    ("species-terrain-number", lambda c: Species("r", (1,)), ArgumentError),  # type: ignore[arg-type]
    ("world-density", lambda c: build_world([WATER], [RABBIT], "phi"), ArgumentError),  # type: ignore[arg-type]
    ("world-species-text", lambda c: build_world([WATER], "rabbit", G), ArgumentError),  # type: ignore[arg-type]
    ("world-no-species", lambda c: build_world([WATER], [], G), TerrainError),
    ("world-arena", lambda c: build_world([WATER], [RABBIT], G, "a"), ArgumentError),  # type: ignore[arg-type]
    (
        "world-tolerance",
        lambda c: build_world([WATER], [RABBIT], G, tolerance=math.nan),
        ArgumentError,
    ),
    ("world-unknown-terrain", lambda c: build_world([WATER], [RABBIT], G), TerrainError),
    ("locate-shape", lambda c: world().locate(["rabbit"], [[0.5, 0.0, 0.0]]), ArgumentError),
    ("locate-species-text", lambda c: world().locate("rabbit", [[0.5, 0.0]]), ArgumentError),
    ("locate-unknown", lambda c: world().locate(["nobody"], [[0.5, 0.0]]), PlacementError),
    ("locate-unhashable", lambda c: world().locate([["r"]], [[0.5, 0.0]]), PlacementError),  # type: ignore[list-item]
    ("locate-outside", lambda c: world().locate(["rabbit"], [[5.0, 0.0]]), PlacementError),
    ("locate-counts", lambda c: world().locate(["rabbit"] * 2, [[0.5, 0.0]]), PlacementError),
    ("locate-wrong-terrain", lambda c: world().locate(["rabbit"], [[-0.5, 0]]), PlacementError),
    ("atom-at-text", lambda c: world().atom_at("ab"), ArgumentError),
    ("species-index-number", lambda c: world().species_index(5), ArgumentError),  # type: ignore[arg-type]
    ("inequality-set-text", lambda c: inequality_set("x >= 0", Arena()), ArgumentError),  # type: ignore[arg-type]
    ("inequality-set-arena", lambda c: inequality_set(INEQ, "arena"), ArgumentError),  # type: ignore[arg-type]
    (
        "inequality-set-tolerance",
        lambda c: inequality_set(INEQ, Arena(), tolerance=-1.0),
        ArgumentError,
    ),
    ("intersection-set-one", lambda c: intersection_set(INEQ, Arena()), ArgumentError),  # type: ignore[arg-type]
    (
        "inequality-set-crossing",
        lambda c: inequality_set(parse_inequality("x*y/(x**2 + y**2 - 0.25) >= 0"), Arena()),
        TerrainError,
    ),
    # --- expr.py
    ("parse-number", lambda c: parse_expression(5), ExpressionError),  # type: ignore[arg-type]
    ("parse-empty", lambda c: parse_expression(""), ExpressionError),
    ("parse-caret", lambda c: parse_expression("x ^ 2"), ExpressionError),
    ("parse-no-comparison", lambda c: parse_inequality("x"), ExpressionError),
    ("diff-z", lambda c: X.diff("z"), ArgumentError),
    ("var-z", lambda c: Var("z"), ArgumentError),  # type: ignore[arg-type]
    ("call-eval", lambda c: Call("eval", X), ArgumentError),
    ("add-number", lambda c: Add(X, 1.0), ArgumentError),  # type: ignore[arg-type]
    ("pow-text", lambda c: Pow(X, "2"), ArgumentError),  # type: ignore[arg-type]
    ("const-text", lambda c: Const("a"), ArgumentError),  # type: ignore[arg-type]
    ("value-text", lambda c: INEQ.value("ab"), ArgumentError),
    ("value-shape", lambda c: INEQ.gradient([[0.0, 0.0, 0.0]]), ArgumentError),
    ("contains-tol-text", lambda c: INEQ.contains(PTS, tol="a"), ArgumentError),  # type: ignore[arg-type]
    ("contains-tol-nan", lambda c: INEQ.contains(PTS, tol=math.nan), ArgumentError),
    ("inequality-of-text", lambda c: Inequality("x", "x"), ArgumentError),  # type: ignore[arg-type]
    ("evaluate-text", lambda c: X.evaluate("a", 0.0), ArgumentError),
    ("evaluate-broadcast", lambda c: X.evaluate([1.0, 2.0], [1.0, 2.0, 3.0]), ArgumentError),
    # --- control/qp.py
    ("batch-text", lambda c: build_batch_qp("a", np.zeros((1, 0, 2)), []), ArgumentError),
    ("batch-shape", lambda c: build_batch_qp(np.zeros((2, 3)), [], []), ArgumentError),
    (
        "batch-speed",
        lambda c: build_batch_qp(
            np.zeros((1, 2)), np.zeros((1, 0, 2)), np.zeros((1, 0)), speed_limit=-1.0
        ),
        ArgumentError,
    ),
    (
        "batch-speed-text",
        lambda c: build_batch_qp(
            np.zeros((1, 2)), np.zeros((1, 0, 2)), np.zeros((1, 0)), speed_limit="fast"
        ),
        ArgumentError,
    ),  # type: ignore[arg-type]
    (
        "batch-ragged-b",
        lambda c: build_batch_qp(np.zeros((2, 2)), np.zeros((2, 1, 2)), [[0.0], [0.0, 1.0]]),
        ArgumentError,
    ),
    (
        "batch-ragged-mask",
        lambda c: build_batch_qp(
            np.zeros((2, 2)), np.zeros((2, 1, 2)), np.zeros((2, 1)), mask=[[True], []]
        ),
        ArgumentError,
    ),
    (
        "batch-mask-dtype",
        lambda c: BatchQP(
            np.zeros((1, 2)), np.zeros((1, 1, 2)), np.zeros((1, 1)), np.ones((1, 1)), np.ones(1)
        ),
        ArgumentError,
    ),
    ("solve-batch-none", lambda c: solve_batch(None), ArgumentError),  # type: ignore[arg-type]
    ("solve-batch-tol", lambda c: solve_batch(batch(), tol="a"), ArgumentError),  # type: ignore[arg-type]
    ("subset-out-of-range", lambda c: batch().subset(10), ArgumentError),
    ("subset-text", lambda c: batch().subset("a"), ArgumentError),  # type: ignore[arg-type]
    (
        "batch-infeasible",
        lambda c: solve_batch_or_raise(
            build_batch_qp([[0.0, 0.0]], [[[1.0, 0.0], [-1.0, 0.0]]], [[1.0, 0.0]])
        ),
        SafetyFilterError,
    ),
    ("qp-q-text", lambda c: build_qp(np.eye(2), "q"), ArgumentError),
    ("qp-p-shape", lambda c: build_qp([[1.0, 0.0]], [0.0, 0.0]), ArgumentError),
    ("qp-bound", lambda c: QP(np.eye(1), [0.0], [[1.0]], [np.inf], [np.inf]), ArgumentError),
    ("solve-qp-text", lambda c: solve_qp("qp"), ArgumentError),  # type: ignore[arg-type]
    ("solve-qp-iter", lambda c: solve_qp(build_qp(np.eye(1), [0.0]), iter_limit=0), ArgumentError),
    (
        "qp-infeasible",
        lambda c: solve_qp(build_qp(np.eye(1), [0.0], G=[[1.0], [-1.0]], lower=1.0)),
        SafetyFilterError,
    ),
    # --- control/barriers/*, control/coverage.py
    ("min-of-nothing", lambda c: MinBarrier([]), ArgumentError),
    ("min-of-numbers", lambda c: MinBarrier([1]), ArgumentError),  # type: ignore[list-item]
    ("terrain-barrier-text", lambda c: TerrainBarrier("x >= 0"), ArgumentError),  # type: ignore[arg-type]
    ("wall-axis", lambda c: WallBarrier(2, 1.0, 0.0, "w"), ArgumentError),
    ("wall-sign", lambda c: WallBarrier(0, 2.0, 0.0, "w"), ArgumentError),
    ("wall-bound", lambda c: WallBarrier(0, 1.0, math.nan, "w"), ArgumentError),
    ("walls-arena", lambda c: walls("arena"), ArgumentError),  # type: ignore[arg-type]
    ("walls-margin", lambda c: walls(Arena(), -1.0), ArgumentError),
    ("wall-value-shape", lambda c: WALL.value(np.zeros((2, 3))), ArgumentError),
    ("wall-value-text", lambda c: WALL.gradient("ab"), ArgumentError),  # type: ignore[arg-type]
    ("rows-dt", lambda c: WALL.rows(PTS, Cubic(), 0.0, np.full(2, 0.2)), ArgumentError),
    ("rows-alpha", lambda c: WALL.rows(PTS, "cubic", DT, np.full(2, 0.2)), ArgumentError),  # type: ignore[arg-type]
    ("rows-speed", lambda c: WALL.rows(PTS, Cubic(), DT, np.full(3, 0.2)), ArgumentError),
    ("collision-distance", lambda c: CollisionBarrier(-1.0, Cubic(), DT, 0.2), ArgumentError),
    ("collision-alpha", lambda c: CollisionBarrier(0.17, "cubic", DT, 0.2), ArgumentError),  # type: ignore[arg-type]
    ("collision-dt", lambda c: CollisionBarrier(0.17, Cubic(), 0.0, 0.2), ArgumentError),
    ("collision-speed", lambda c: CollisionBarrier(0.17, Cubic(), DT, math.inf), ArgumentError),
    ("pairs-nan", lambda c: collisions().pairs(np.array([[math.nan, 0], [0, 0]])), ArgumentError),
    ("pairs-text", lambda c: collisions().pairs("ab"), ArgumentError),  # type: ignore[arg-type]
    ("pair-values-range", lambda c: collisions().values(PTS, np.array([[0, 5]])), ArgumentError),
    ("pair-rows-float", lambda c: collisions().rows(PTS, np.array([[0.5, 1.0]])), ArgumentError),  # type: ignore[arg-type]
    (
        "synthesise-smoothing",
        lambda c: synthesise_barrier(shapely.box(0, 0, 1, 1), Arena(), smoothing=-1.0),
        ArgumentError,
    ),
    (
        "synthesise-geometry",
        lambda c: synthesise_barrier("box", Arena(), smoothing=0.01),  # type: ignore[arg-type]
        ArgumentError,
    ),
    (
        "synthesise-arena",
        lambda c: synthesise_barrier(shapely.box(0, 0, 1, 1), "a", smoothing=0.01),  # type: ignore[arg-type]
        ArgumentError,
    ),
    ("domain-barrier-world", lambda c: domain_barrier("w", 0, 0.01), ArgumentError),  # type: ignore[arg-type]
    ("domain-barrier-index", lambda c: domain_barrier(world(), 99, 0.01), ArgumentError),
    ("domain-barrier-list", lambda c: domain_barrier(world(), [0], 0.01), ArgumentError),  # type: ignore[arg-type]
    ("domain-barrier-smoothing", lambda c: domain_barrier(world(), 0, [0.01]), ArgumentError),  # type: ignore[arg-type]
    ("domain-barrier-erode", lambda c: domain_barrier(world(), 0, 0.01, erode=-1), ArgumentError),
    ("gains-text", lambda c: gains("a", 3), ArgumentError),
    ("gains-count", lambda c: gains([1.0, 2.0], 3), ArgumentError),
    ("gains-negative", lambda c: gains(-1.0, 2), ArgumentError),
    ("gains-nan", lambda c: gains(math.nan, 2), ArgumentError),
    ("gains-robots", lambda c: gains(1.0, -1), ArgumentError),
    ("gains-robots-text", lambda c: gains(1.0, "3"), ArgumentError),  # type: ignore[arg-type]
    ("coverage-input-text", lambda c: coverage_input("partition", 1.0), ArgumentError),  # type: ignore[arg-type]
    # --- metrics.py, io/*
    ("summarize-text", lambda c: summarize("result"), ArgumentError),  # type: ignore[arg-type]
    ("stayed-tol", lambda c: summary().stayed("a"), ArgumentError),  # type: ignore[arg-type]
    ("to-json-counts", lambda c: summary(3).to_json(("r",), ["d"], 0.0), ArgumentError),
    ("team-path-number", lambda c: read_team_csv(3), ArgumentError),  # type: ignore[arg-type]
    ("team-missing", lambda c: read_team_csv(c.tmp / "missing.csv"), ScenarioError),
    ("team-folder", lambda c: read_team_csv(c.tmp), ScenarioError),
    ("team-to-csv-text", lambda c: team_to_csv("abc"), ArgumentError),  # type: ignore[arg-type]
    ("team-to-csv-items", lambda c: team_to_csv([1]), ArgumentError),  # type: ignore[list-item]
    ("map-path-number", lambda c: read_vector_map(3), ArgumentError),  # type: ignore[arg-type]
    ("map-missing", lambda c: read_vector_map(c.tmp / "none.geojson"), ScenarioError),
    ("map-folder", lambda c: read_vector_map(c.tmp), ScenarioError),
    (
        "map-features-number",
        lambda c: read_vector_map(geojson(c.tmp, '{"type": "FeatureCollection", "features": 5}')),
        ScenarioError,
    ),
    (
        "map-bogus-geometry",
        lambda c: read_vector_map(
            geojson(
                c.tmp,
                '{"type": "FeatureCollection", "features": [{"properties": {"terrain": "a"}, '
                '"geometry": {"type": "Bogus", "coordinates": []}}]}',
            )
        ),
        ScenarioError,
    ),
    (
        "map-deep",
        lambda c: read_vector_map(geojson(c.tmp, "[" * 100_000 + "]" * 100_000)),
        ScenarioError,
    ),
    ("label-colors", lambda c: load_label_image(c.tmp / "m.png", colors=5), ArgumentError),  # type: ignore[arg-type]
    ("label-missing", lambda c: load_label_image(c.tmp / "m.png", colors={}), ScenarioError),
    ("density-file-missing", lambda c: read_density_raster(c.tmp / "h.npy"), ScenarioError),
    ("density-file-path", lambda c: read_density_raster(3), ArgumentError),  # type: ignore[arg-type]
    ("raster-density-negative", lambda c: RasterDensity([[-1.0]], Arena()), ArgumentError),
    (
        "raster-density-edges",
        lambda c: RasterDensity([[1.0]], Arena()).edge_integrals(
            [[0.0, 0.0]], [[1.0, 1.0], [0.0, 1.0]], [[0.0, 0.0]]
        ),
        ArgumentError,
    ),
    ("callable-tolerance", lambda c: CallableDensity(np.sum, tolerance=1.0), ArgumentError),
    (
        "raster-connectivity",
        lambda c: raster_terrains(np.zeros((2, 2), int), ["g"], Arena(), connectivity=6),
        ArgumentError,
    ),
    ("raster-labels", lambda c: raster_terrains("ab", ["g"], Arena()), ArgumentError),  # type: ignore[arg-type]
    (
        "raster-names",
        lambda c: raster_terrains(np.ones((2, 2), int), ["g"], Arena()),
        ArgumentError,
    ),
    ("raster-extent", lambda c: raster_terrains(np.zeros((2, 2), int), ["g"], "a"), ArgumentError),  # type: ignore[arg-type]
    (
        "raster-no-pixel",
        lambda c: raster_terrains(np.zeros((2, 2), int), ["g", "w"], Arena()),
        ScenarioError,
    ),
    ("rgb-shape", lambda c: rgb_to_labels(np.zeros((2, 2)), {"g": "#000000"}, "s"), ArgumentError),  # type: ignore[arg-type]
    (
        "rgb-colour",
        lambda c: rgb_to_labels(np.zeros((2, 2, 3), np.uint8), {"g": "#zz0000"}, "s"),
        ScenarioError,
    ),
    ("write-missing-folder", lambda c: write_text_atomic(c.tmp / "no" / "a", "x"), OutputError),
    ("check-target-file", lambda c: check_target(Path(__file__), False), OutputError),
    ("check-target-number", lambda c: check_target(3, False), ArgumentError),  # type: ignore[arg-type]
    ("staged-folder-number", lambda c: staged_folder(3).__enter__(), ArgumentError),  # type: ignore[arg-type]
    ("write-results-text", lambda c: write_results("r", c.tmp, "s"), ArgumentError),  # type: ignore[arg-type]
    ("summary-data-text", lambda c: summary_data("r", "s"), ArgumentError),  # type: ignore[arg-type]
    ("trajectory-format", lambda c: TrajectoryWriter(c.tmp / "t.xlsx"), ArgumentError),
    ("trajectory-chunk", lambda c: TrajectoryWriter(c.tmp / "t.csv", chunk_rows=0), ArgumentError),
    ("trajectory-read", lambda c: read_trajectory(c.tmp / "missing.parquet"), OutputError),
    ("results-writer-format", lambda c: ResultsWriter(c.tmp, "s", trajectory="x"), ArgumentError),
    (
        "simulate-to-recorder",
        lambda c: terracover.simulate_to(c.scenario, ["t.csv"], steps=1),  # type: ignore[list-item]
        ArgumentError,
    ),
    ("simulate-to-keep", lambda c: terracover.simulate_to(c.scenario, [], keep=0), ArgumentError),
    ("simulation-other-every", lambda c: SimulationConfig(other_every=0), TerracoverError),
    # --- export/*
    ("emit-text", lambda c: emit_expression("x"), ArgumentError),  # type: ignore[arg-type]
    ("emit-infinite", lambda c: emit_expression(Const(math.inf)), ArgumentError),
    ("emit-keyword", lambda c: emit_constraint_function("def", INEQ), ArgumentError),
    ("emit-inequality-text", lambda c: emit_constraint_function("f", "x >= 0"), ArgumentError),  # type: ignore[arg-type]
    ("derivatives-text", lambda c: constraint_derivatives("x"), ArgumentError),  # type: ignore[arg-type]
    ("robotarium-buffer", lambda c: RobotariumOptions(buffer=-1.0), ArgumentError),
    ("robotarium-gain-text", lambda c: RobotariumOptions(barrier_gain="1"), ArgumentError),  # type: ignore[arg-type]
    ("robotarium-scenario", lambda c: export_robotarium("paper-exp1"), ArgumentError),  # type: ignore[arg-type]
    ("robotarium-steps", lambda c: export_robotarium(c.scenario, steps=0), ArgumentError),
    ("robotarium-too-long", lambda c: export_robotarium(c.scenario, steps=10**6), ScenarioError),
    ("robotarium-folder", lambda c: write_robotarium(c.scenario, c.tmp, steps=10), OutputError),
    # --- the rest of terracover.__all__ (their modules belong to others; see OWNED_ELSEWHERE)
    ("filter-speed", lambda c: FilterConfig(speed_limit=-1.0), TerracoverError),
    ("filter-alpha", lambda c: FilterConfig(alpha=5), TerracoverError),  # type: ignore[arg-type]
    ("cubic-negative", lambda c: Cubic(-1.0), TerracoverError),
    ("linear-text", lambda c: Linear("a"), TerracoverError),  # type: ignore[arg-type]
    ("simulation-dt", lambda c: SimulationConfig(dt=0.0), TerracoverError),
    ("simulation-tolerance", lambda c: SimulationConfig(tolerance="a"), TerracoverError),  # type: ignore[arg-type]
    ("partitioner-backend", lambda c: make_partitioner(world(), "nope"), TerracoverError),
    ("partitioner-world", lambda c: make_partitioner("world"), TerracoverError),  # type: ignore[arg-type]
    ("partition-shape", lambda c: partition(world(), ["rabbit"], [[0.5, 0, 0]]), TerracoverError),
    (
        "simulate-shape",
        lambda c: simulate_world(world(), ["rabbit"], [[0.5, 0, 0]]),
        TerracoverError,
    ),
    ("simulate-world", lambda c: simulate(world()), ArgumentError),  # type: ignore[arg-type]
    ("simulate-unknown-setting", lambda c: simulate(c.scenario, stepz=3), ArgumentError),
    ("simulate-bad-setting", lambda c: simulate(c.scenario, steps=-3), ArgumentError),
    ("with-settings-kind", lambda c: c.scenario.with_settings(dynamics="bicycle"), ArgumentError),
    ("controller-scenario-extra", lambda c: Controller(c.scenario, dt=0.1), ArgumentError),
    ("controller-poses", lambda c: Controller(c.scenario).step([[0.0, 0.0]]), ArgumentError),
    (
        "simulate-gain",
        lambda c: simulate_world(world(), ["rabbit"], [[0.5, 0]], gain=-1),
        TerracoverError,
    ),
    ("load-unknown", lambda c: load_scenario("no-such-scenario"), TerracoverError),
    ("load-number", lambda c: load_scenario(5), TerracoverError),  # type: ignore[arg-type]
]

#: Cases that fail in modules this branch does not own, with whose they are.
OWNED_ELSEWHERE: dict[str, str] = {}


def _marks(name: str) -> list[pytest.MarkDecorator]:
    if name in OWNED_ELSEWHERE:
        return [pytest.mark.xfail(reason=OWNED_ELSEWHERE[name], strict=False)]
    return []


@pytest.fixture(scope="module")
def ctx(tmp_path_factory: pytest.TempPathFactory, exp1: Scenario) -> Ctx:
    return Ctx(tmp_path_factory.mktemp("errors"), exp1)


@pytest.mark.parametrize(
    ("call", "error"),
    [pytest.param(call, error, id=name, marks=_marks(name)) for name, call, error in CASES],
)
def test_bad_arguments_raise_our_errors(
    ctx: Ctx, call: Callable[[Ctx], object], error: type[TerracoverError]
) -> None:
    with np.errstate(all="ignore"), pytest.raises(TerracoverError) as info:
        call(ctx)
    assert isinstance(info.value, error), f"{type(info.value).__name__}: {info.value}"
    assert str(info.value)  # a message, one that says something


def test_the_table_names_each_case_once() -> None:
    names = [name for name, _, _ in CASES]
    assert len(names) == len(set(names))
    assert set(OWNED_ELSEWHERE) <= set(names)


def test_every_public_error_is_a_terracover_error() -> None:
    errors = [getattr(terracover, n) for n in terracover.__all__ if n.endswith("Error")]
    assert StudyError in errors and ArgumentError in errors
    for cls in errors:
        assert issubclass(cls, TerracoverError), cls


@pytest.mark.parametrize(
    "exc",
    [
        ArgumentError("bad"),
        ScenarioError("bad", "a.yaml:1:2"),
        TerrainError("bad", terrain="ground", region=1, key="regions"),
        PlacementError("bad", robot=3),
        SafetyFilterError("bad", problem={"A": [1.0]}),
    ],
    ids=lambda e: type(e).__name__,
)
def test_errors_keep_their_fields_through_pickle(exc: TerracoverError) -> None:
    # Study workers send errors between processes; where they are must survive the trip.
    copy = pickle.loads(pickle.dumps(exc))
    assert type(copy) is type(exc) and str(copy) == str(exc)
    assert vars(copy) == vars(exc)


# ------------------------------------------------------------------ arbitrary values

FLOATS = st.floats(allow_nan=True, allow_infinity=True)
JUNK = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    FLOATS,
    st.complex_numbers(max_magnitude=10),
    st.text(max_size=12),
    st.binary(max_size=6),
    st.lists(FLOATS, max_size=5),
    st.lists(st.lists(FLOATS, max_size=3), max_size=3),  # ragged, or (m, 2), or (m, 3)
    st.tuples(FLOATS, st.text(max_size=3)),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
    hnp.arrays(
        st.sampled_from([np.float64, np.int64, np.bool_, np.object_]),
        hnp.array_shapes(min_dims=0, max_dims=3, max_side=3),
    ),
    st.just(object()),
    st.just(np.array(["a", "b"])),
)

#: Entry points fed one arbitrary value each; they may succeed, or raise one of ours.
FUZZED: list[tuple[str, Callable[[Any], object]]] = [
    ("Arena", lambda v: Arena(v, 1.0, -1.0, 1.0)),
    ("Arena.contains", lambda v: Arena().contains(v)),
    ("as_points", as_points),
    ("Gaussian.mean", lambda v: Gaussian(v, np.eye(2))),
    ("Gaussian.covariance", lambda v: Gaussian([0.0, 0.0], v)),
    ("GaussianMixture.weights", lambda v: GaussianMixture(v, (G,))),
    ("GaussianMixture.components", lambda v: GaussianMixture([1.0], v)),
    ("Uniform", Uniform),
    ("CallableDensity", lambda v: CallableDensity(lambda q: v)(PTS)),
    ("Density.__call__", lambda v: G(v)),
    ("x_primitives", lambda v: G.x_primitives(v, 0.0)),
    ("x_primitives.anchor", lambda v: Uniform().x_primitives(0.0, 0.0, anchor=v)),
    ("Species.terrains", lambda v: Species("r", v)),
    ("Species.name", lambda v: Species(v, ("g",))),
    ("TerrainSpec.regions", lambda v: TerrainSpec("g", regions=v)),
    ("TerrainSpec.name", lambda v: TerrainSpec(v, rest=True)),
    ("TerrainSpec.geometry", lambda v: TerrainSpec("g", geometry=v)),
    ("build_world.tolerance", lambda v: build_world([WATER], [RABBIT], G, tolerance=v)),
    ("World.locate.positions", lambda v: world().locate(["turtle"], v)),
    ("World.locate.species", lambda v: world().locate(v, [[0.5, 0.0]])),
    ("parse_expression", parse_expression),
    ("parse_inequality", parse_inequality),
    ("Inequality.value", lambda v: INEQ.value(v)),
    ("Inequality.contains.tol", lambda v: INEQ.contains(PTS, tol=v)),
    ("Expr.evaluate", lambda v: X.evaluate(v, 0.0)),
    ("Expr.diff", lambda v: X.diff(v)),
    ("Pow.exponent", lambda v: Pow(X, v)),
    ("build_batch_qp.target", lambda v: build_batch_qp(v, np.zeros((1, 0, 2)), np.zeros((1, 0)))),
    ("build_batch_qp.A", lambda v: build_batch_qp(np.zeros((1, 2)), v, np.zeros((1, 1)))),
    (
        "build_batch_qp.mask",
        lambda v: build_batch_qp(np.zeros((1, 2)), np.zeros((1, 1, 2)), np.zeros((1, 1)), mask=v),
    ),
    (
        "build_batch_qp.speed_limit",
        lambda v: build_batch_qp(
            np.zeros((1, 2)), np.zeros((1, 0, 2)), np.zeros((1, 0)), speed_limit=v
        ),
    ),
    ("build_qp.P", lambda v: build_qp(v, [0.0])),
    ("build_qp.G", lambda v: build_qp(np.eye(1), [0.0], G=v)),
    ("build_qp.lower", lambda v: build_qp(np.eye(1), [0.0], G=[[1.0]], lower=v)),
    ("solve_batch.tol", lambda v: solve_batch(batch(), tol=v)),
    ("solve_qp.primal_tol", lambda v: solve_qp(build_qp(np.eye(1), [0.0]), primal_tol=v)),
    ("BatchQP.subset", lambda v: batch().subset(v)),
    ("gains.k", lambda v: gains(v, 2)),
    ("gains.n", lambda v: gains(1.0, v)),
    ("WallBarrier.axis", lambda v: WallBarrier(v, 1.0, 0.0, "w")),
    ("WallBarrier.value", lambda v: WALL.value(v)),
    ("walls.margin", lambda v: walls(Arena(), v)),
    ("Barrier.rows.dt", lambda v: WALL.rows(PTS, Cubic(), v, np.full(2, 0.2))),
    ("Barrier.rows.speed_limit", lambda v: WALL.rows(PTS, Cubic(), DT, v)),
    ("CollisionBarrier.distance", lambda v: CollisionBarrier(v, Cubic(), DT, 0.2)),
    ("CollisionBarrier.pairs", lambda v: collisions().pairs(v)),
    ("CollisionBarrier.values", lambda v: collisions().values(PTS, v)),
    ("MinBarrier", MinBarrier),
    ("emit_expression", emit_expression),
    ("emit_constraint_function.name", lambda v: emit_constraint_function(v, INEQ)),
    ("RobotariumOptions.buffer", lambda v: RobotariumOptions(buffer=v)),
    ("RobotariumOptions.max_robots", lambda v: RobotariumOptions(max_robots=v)),
    ("team_to_csv", team_to_csv),
    ("raster_terrains.labels", lambda v: raster_terrains(v, ["g"], Arena())),
    ("rgb_to_labels.rgb", lambda v: rgb_to_labels(v, {"g": "#000000"}, "s")),
    ("RunSummary.stayed", lambda v: summary().stayed(v)),
]


@pytest.mark.parametrize("call", [pytest.param(f, id=name) for name, f in FUZZED])
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(value=JUNK)
def test_arbitrary_values_raise_only_our_errors(call: Callable[[Any], object], value: Any) -> None:
    # Overflow and invalid-value warnings on extreme numbers are not errors here: the promise
    # is about the exceptions raised.
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        with contextlib.suppress(TerracoverError):
            call(value)
