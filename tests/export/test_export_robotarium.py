"""``terracover export robotarium``: the script's content, its numerics, and what is refused."""

from __future__ import annotations

import argparse
import ast
import dataclasses
import math
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import shapely

from terracover import __version__
from terracover.control.qp import build_batch_qp, solve_batch
from terracover.errors import ArgumentError, OutputError, ScenarioError
from terracover.export import RobotariumOptions, export_robotarium, write_robotarium
from terracover.export import _runtime as runtime
from terracover.export.checks import MAX_SECONDS, TIME_STEP
from terracover.export.cli import add_commands
from terracover.partition import make_partitioner
from terracover.scenario import RobotSpec, Scenario
from terracover.world.arena import Arena
from terracover.world.density import Gaussian, GaussianMixture, Uniform
from terracover.world.species import Species
from terracover.world.terrain import TerrainSpec

#: What the Robotarium accepts (its rps package, numpy, scipy, shapely, cvxopt, matplotlib) and
#: the few standard-library modules the script uses.
ALLOWED_IMPORTS = {
    "__future__",
    "numpy",
    "scipy",
    "shapely",
    "cvxopt",
    "matplotlib",
    "rps",
    "os",
    "time",
}


@pytest.fixture(scope="module")
def exported(exp2: Scenario):  # type: ignore[no-untyped-def]
    return export_robotarium(exp2, steps=300, command="terracover export robotarium paper-exp2")


def imported_modules(source: str) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, "relative import"
            names.add((node.module or "").split(".")[0])
    return names


def turtles(n: int) -> list[RobotSpec]:
    xs, ys = np.meshgrid(np.linspace(-1.4, 1.4, 9), np.linspace(-0.8, 0.8, 6))
    points = np.column_stack([xs.ravel(), ys.ravel()])[:n]
    return [RobotSpec("turtle", (float(x), float(y))) for x, y in points]


# ------------------------------------------------------------------ the file


def test_script_imports_only_what_the_robotarium_has(exported) -> None:  # type: ignore[no-untyped-def]
    compile(exported.source, "main.py", "exec")
    names = imported_modules(exported.source)
    assert names <= ALLOWED_IMPORTS, names - ALLOWED_IMPORTS
    assert {"numpy", "shapely", "scipy", "rps"} <= names
    assert "terracover" not in names
    # no dynamic imports or evaluation either
    calls = {
        n.func.id
        for n in ast.walk(ast.parse(exported.source))
        if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)
    }
    assert not calls & {"eval", "exec", "compile", "__import__"}


def test_header_says_what_the_script_is(exported) -> None:  # type: ignore[no-untyped-def]
    doc = ast.get_docstring(ast.parse(exported.source))
    assert doc is not None
    assert "'paper-exp2'" in doc and f"terracover {__version__}" in doc
    assert "terracover export robotarium paper-exp2" in doc
    assert "300 iterations" in doc and "9.9 s" in doc
    assert "6 rabbit (terrains: ground), 4 turtle (terrains: ground, water)" in doc
    assert "TERRACOVER_HEADLESS" in doc and "TERRACOVER_POSES" in doc
    assert exported.iterations == 300 and exported.robots == 10
    assert exported.seconds == pytest.approx(300 * TIME_STEP)
    assert exported.warnings == ()


@pytest.mark.skipif(
    shutil.which("ruff") is None and not Path(sys.executable).with_name("ruff").exists(),
    reason="ruff not installed",
)
def test_script_is_clean_python(exported, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    script = tmp_path / "main.py"
    script.write_text(exported.source)
    ruff = shutil.which("ruff") or str(Path(sys.executable).with_name("ruff"))
    common = ["--isolated", "--line-length", "100", "--target-version", "py38"]
    lint = subprocess.run(
        [ruff, "check", *common, "--select", "E,F,W,I,B,UP,SIM,NPY", str(script)],
        capture_output=True,
        text=True,
    )
    assert lint.returncode == 0, lint.stdout
    fmt = subprocess.run(
        [ruff, "format", *common, "--check", str(script)], capture_output=True, text=True
    )
    assert fmt.returncode == 0, fmt.stdout + fmt.stderr


def test_script_embeds_the_scenario(exported, load_script, exp2: Scenario) -> None:  # type: ignore[no-untyped-def]
    script = load_script(exported.source)
    e = script.EXPERIMENT
    assert e["iterations"] == 300 and e["time_step"] == TIME_STEP
    assert e["arena"] == (-1.6, 1.6, -1.0, 1.0)
    assert e["alpha"] == ("cubic", 100.0) and e["speed_limit"] == 0.2
    assert e["terrain_margin"] == pytest.approx(0.05 + 0.055 + 0.01)
    assert [c["text"] for c in e["constraints"]] == [
        "2*x**2 - y**2 - 1 >= 0",
        "-x >= 0",
        "x + y**2 - 1 >= 0",
        "x + y - 0.7 >= 0",
    ]
    assert [d["name"] for d in e["domains"]] == ["ground.1", "ground.2", "ground+water"]
    assert [c[0] for c in e["components"]] == ["ground.1", "ground.2", "water.1"]
    robots = np.array([r[2:4] for r in e["robots"]])
    np.testing.assert_array_equal(robots, exp2.positions)
    assert [r[0] for r in e["robots"]] == list(exp2.species_of_team)
    assert [r[5] for r in e["robots"]] == [3.0] * 10
    # the exported polygons stay within the tolerance of terracover's
    for (_, _, wkt), atom in zip(e["components"], exp2.world.atoms, strict=True):
        assert shapely.hausdorff_distance(shapely.from_wkt(wkt), atom.geometry) <= 1e-4 + 1e-9


def test_start_headings_keep_the_body_on_the_terrain(exported, exp2: Scenario) -> None:  # type: ignore[no-untyped-def]
    poses = exported.start_poses
    assert poses.shape == (3, 10)
    ahead = poses[:2].T + 0.05 * np.column_stack([np.cos(poses[2]), np.sin(poses[2])])
    ground = next(t for t in exp2.world.terrains if t.name == "ground").geometry
    water = next(t for t in exp2.world.terrains if t.name == "water").geometry
    for i, robot in enumerate(exp2.team):
        if robot.species == "rabbit":
            assert ground.contains(shapely.Point(ahead[i]))
            assert water.distance(shapely.Point(ahead[i])) >= exported.margin


# ------------------------------------------------------------------ the numerics


def test_script_partition_matches_terracover(exported, load_script, exp2: Scenario) -> None:  # type: ignore[no-untyped-def]
    """Centroids within 1e-4 m of terracover's exact ones (the exported polygons are simplified)."""
    script = load_script(exported.source)
    coverage = script.Coverage(script.EXPERIMENT)
    access = exp2.locate_team()
    partitioner = make_partitioner(exp2.world, "exact", "capable")
    rng = np.random.default_rng(7)
    worst = 0.0
    for trial in range(10):
        p = exp2.positions + (0.05 * rng.standard_normal((10, 2)) if trial else 0.0)
        mass, centroid, cost = coverage(p)
        ref = partitioner(p, access)
        worst = max(worst, float(np.abs(centroid - ref.centroid).max()))
        np.testing.assert_allclose(mass, ref.mass, atol=1e-5)
        np.testing.assert_allclose(cost, ref.cost, atol=1e-5)
    assert worst < 1e-4


def _full_experiment(scenario: Scenario, definition: str) -> dict[str, object]:
    """The runtime's experiment data with terracover's own (unsimplified) polygons."""
    world = scenario.world
    access = scenario.locate_team()
    d = world.density
    if isinstance(d, Uniform):
        density: dict[str, object] = {"kind": "uniform", "value": d.value}
    else:
        parts = (
            [(1.0, d)]
            if isinstance(d, Gaussian)
            else list(zip(d.weights, d.components, strict=True))
        )
        density = {
            "kind": "mixture",
            "components": [(float(w), g.mean.tolist(), g.covariance.tolist()) for w, g in parts],
        }
    return {
        "density": density,
        "quadrature": {"max_edge": min(0.1, 0.2 * d.length_scale), "order": 4},
        "partition": definition,
        "components": [
            (a.name, a.terrain, shapely.to_wkt(a.geometry, rounding_precision=-1))
            for a in world.atoms
        ],
        "domains": [
            {"name": x.name, "components": x.atoms, "constraints": ()} for x in world.domains
        ],
        "robots": [
            (r.species, int(access[i]), *r.position, 0.0, 1.0) for i, r in enumerate(scenario.team)
        ],
        "arena": (-1.6, 1.6, -1.0, 1.0),
    }


@pytest.mark.parametrize("definition", ["capable", "paper"])
@pytest.mark.parametrize(
    "density",
    [
        None,
        GaussianMixture(
            [1.0, 0.5],
            (
                Gaussian([0.5, 0.2], [[0.1, 0.03], [0.03, 0.05]]),
                Gaussian([-1.2, -0.4], [[0.2, 0.0], [0.0, 0.4]]),
            ),
        ),
        Uniform(2.0),
    ],
    ids=["gaussian", "mixture", "uniform"],
)
def test_runtime_partition_equals_terracover(exp2: Scenario, definition: str, density) -> None:  # type: ignore[no-untyped-def]
    scenario = exp2 if density is None else dataclasses.replace(exp2, density=density, located=None)
    coverage = runtime.Coverage(_full_experiment(scenario, definition))
    ref = make_partitioner(scenario.world, "exact", definition)
    access = scenario.locate_team()
    rng = np.random.default_rng(3)
    for trial in range(4):
        p = scenario.positions + (0.03 * rng.standard_normal((10, 2)) if trial else 0.0)
        mass, centroid, cost = coverage(p)
        want = ref(p, access)
        np.testing.assert_allclose(mass, want.mass, rtol=1e-11, atol=1e-13)
        np.testing.assert_allclose(centroid, want.centroid, atol=1e-11)
        np.testing.assert_allclose(cost, want.cost, rtol=1e-10, atol=1e-12)


def test_voronoi_fallback_for_cocircular_sites() -> None:
    # Mirror-symmetric (cocircular) sites: GEOS may get them wrong; the cells must tile anyway.
    sites = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5], [0.0, 0.0]])
    extent = shapely.box(-4, -3, 4, 3)
    cells = runtime.voronoi_cells(sites, extent)
    assert shapely.area(cells).sum() == pytest.approx(extent.area)
    for i, cell in enumerate(cells):
        assert cell.contains(shapely.Point(sites[i]))
    half = np.array([runtime._halfplane_cell(sites, i, extent.bounds) for i in range(len(sites))])
    for a, b in zip(cells, half, strict=True):
        assert shapely.symmetric_difference(a, b).area < 1e-9


def test_closest_admissible_matches_terracover_qp() -> None:
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(400):
        k = int(rng.integers(0, 4))
        u_hat = rng.normal(0.0, 0.3, 2)
        a = rng.normal(size=(k, 2))
        b = rng.normal(0.0, 0.1, k)
        got = runtime.closest_admissible(u_hat, a, b, 0.2)
        sol = solve_batch(build_batch_qp(u_hat[None], a[None], b[None], speed_limit=0.2))
        if not sol.feasible[0]:
            assert got is None
            continue
        assert got is not None
        np.testing.assert_allclose(got, sol.u[0], atol=1e-9)
        checked += 1
    assert checked > 200


def test_margin_barrier_keeps_the_whole_body_on_the_terrain(
    exported, load_script, exp2: Scenario
) -> None:  # type: ignore[no-untyped-def]
    """Wherever every terrain barrier of a robot is >= 0 at its look-ahead point, the disc of
    radius projection distance + body radius around that point lies on its ground."""
    script = load_script(exported.source)
    experiment = script.EXPERIMENT
    r = experiment["terrain_margin"]
    water = next(t for t in exp2.world.terrains if t.name == "water").geometry
    rng = np.random.default_rng(5)
    for k, domain in enumerate(exp2.world.domains[:2]):  # the two ground regions (rabbits)
        assert experiment["domains"][k]["name"] == domain.name
        xmin, ymin, xmax, ymax = domain.geometry.bounds
        q = rng.uniform([xmin, ymin], [xmax, ymax], size=(20000, 2))
        h = np.full(len(q), np.inf)
        for j in experiment["domains"][k]["constraints"]:
            c = experiment["constraints"][j]
            g, gx, gy, *_ = c["function"](q[:, 0], q[:, 1])
            h = np.minimum(h, g - r * np.hypot(gx, gy) - 0.5 * c["curvature"] * r * r)
        safe = h >= 0.0
        assert safe.sum() > 1000
        pts = shapely.points(q[safe])
        assert shapely.contains(domain.geometry, pts).all()
        clearance = shapely.distance(water, pts)  # the arena walls are the certificate's
        assert clearance.min() >= r - 1e-5  # polyline tolerance of the polygons
        # and not absurdly conservative: the barrier lets the point within 2 cm of the margin
        assert clearance.min() <= r + 0.02
        # the body (radius 0.055, centre within 0.05 of the point) is on the ground
        assert clearance.min() - 0.05 - 0.055 >= 0.0


def test_uniform_scaling_keeps_the_direction() -> None:
    limits = (0.2, 3.63, 12.5, 0.016, 0.105)
    dxu = np.array([[0.2, 0.01, 0.15, -0.1, 0.01], [4.0, -4.0, 2.0, 0.5, 0.1]])
    out = runtime.scale_uniformly(dxu, limits)
    ratio = out / dxu
    np.testing.assert_allclose(ratio[0], ratio[1])  # one factor per robot
    assert (ratio <= 1.0).all() and ratio[:, -1] == pytest.approx(1.0)
    wheels = (np.abs(out[0]) + 0.5 * 0.105 * np.abs(out[1])) / 0.016
    assert (np.abs(out[0]) <= 0.2).all() and (np.abs(out[1]) <= 3.63).all()
    assert (wheels <= 12.5).all()


def test_terrain_guard_restores_the_rows(exported, load_script, exp2: Scenario) -> None:  # type: ignore[no-untyped-def]
    script = load_script(exported.source)
    terrain = script.TerrainFilter(script.EXPERIMENT)
    # a rabbit at the margin of the left ground, pushed into the water by "the certificate"
    points = exp2.positions.copy()
    points[1] = [-0.84, 0.0]
    u_hat = np.zeros((10, 2))
    u_hat[1] = [0.2, 0.0]
    u, rows, held = terrain(points, u_hat)
    assert not held.any()
    a, b, _, mask = rows
    assert (
        np.einsum("ij,ij->i", a[1][mask[1]], np.broadcast_to(u[1], (mask[1].sum(), 2)))
        >= b[1][mask[1]] - 1e-9
    ).all()
    pushed = u.copy()
    pushed[1] = [0.2, 0.05]
    fixed_u, fixed = terrain.guard(rows, u, pushed)
    assert fixed[1] and fixed.sum() == 1
    assert (a[1][mask[1]] @ fixed_u[1] >= b[1][mask[1]] - 1e-9).all()


# ------------------------------------------------------------------ what is refused


@pytest.mark.parametrize("n", [21, 23, 25, 51])
def test_refuses_more_robots_than_the_testbed_takes(exp2: Scenario, n: int) -> None:
    # 21-22: the testbed (guide 4.2.1); 23-50: also V2.1's 22 chargers (its constructor raises
    # "Sample larger than population"); 51: also both simulators' assert
    with pytest.raises(ScenarioError, match=f"{n} robots; the Robotarium runs at most 20 ") as e:
        export_robotarium(exp2.with_team(turtles(n)), steps=10)
    assert "\n" not in str(e.value) and "22 from its chargers" in str(e.value)


def test_twenty_robots_are_exported(exp2: Scenario) -> None:
    assert export_robotarium(exp2.with_team(turtles(20)), steps=10).robots == 20


def test_refuses_starts_that_v21_counts_as_collisions(exp2: Scenario) -> None:
    # centres 0.13 m apart (more than a body width) in a row of three: the middle robot faces
    # a neighbour, whose collider (0.025 m ahead) then comes within V2.1's 0.135 m
    team = [RobotSpec("turtle", (x, 0.0)) for x in (-0.73, -0.6, -0.47)]
    with pytest.raises(ScenarioError, match=r"colliders 0\.\d+ m apart; simulator V2\.1"):
        export_robotarium(exp2.with_team(team), steps=10)


def test_refuses_more_iterations_than_an_experiment_may_take(exp2: Scenario) -> None:
    most = int(MAX_SECONDS / TIME_STEP)
    with pytest.raises(ScenarioError, match=r"at most 900 s \(27272 iterations\)"):
        export_robotarium(exp2, steps=most + 1)
    with pytest.raises(ArgumentError, match="at least 1 iteration"):
        export_robotarium(exp2, steps=0)
    longest = export_robotarium(exp2.with_team(turtles(2)), steps=most)
    assert longest.iterations == most
    assert any("initialization" in w for w in longest.warnings)  # it needs time too
    shorter = RobotariumOptions(max_seconds=60.0)
    with pytest.raises(ScenarioError, match="at most 60 s"):
        export_robotarium(exp2, steps=2000, options=shorter)


@pytest.mark.parametrize(
    "options",
    [
        {"projection_distance": 0.0},
        {"body_radius": math.nan},
        {"barrier_gain": "100"},
        {"buffer": -0.01},
        {"buffer": None},
        {"safety_radius": 0.1},
        {"max_seconds": 0.0},
        {"max_robots": 21},
        {"max_robots": 2.5},
    ],
)
def test_bad_options_are_argument_errors(options: dict[str, Any]) -> None:
    with pytest.raises(ArgumentError, match=r"Robotarium option|safety_radius"):
        RobotariumOptions(**options)


def test_arguments_of_the_wrong_kind_are_argument_errors(exp1: Scenario, tmp_path: Path) -> None:
    with pytest.raises(ArgumentError, match="must be a Scenario"):
        export_robotarium("paper-exp1", steps=10)  # type: ignore[arg-type]
    with pytest.raises(ArgumentError, match="at least 1 iteration"):
        export_robotarium(exp1, steps=2.5)  # type: ignore[arg-type]
    with pytest.raises(ArgumentError, match="RobotariumOptions"):
        export_robotarium(exp1, steps=10, options={"buffer": 0.0})  # type: ignore[arg-type]
    with pytest.raises(ArgumentError, match="path"):
        write_robotarium(exp1, None, steps=10)  # type: ignore[arg-type]


def map_scenario(exp2: Scenario) -> Scenario:
    lake = TerrainSpec("lake", geometry=shapely.Point(0.0, 0.0).buffer(0.5))
    ground = TerrainSpec("ground", rest=True)
    species = (Species("rabbit", ("ground",)), Species("turtle", ("ground", "lake")))
    return dataclasses.replace(exp2, terrains=(lake, ground), species=species, located=None)


def test_refuses_map_terrain_without_closed_form(exp2: Scenario) -> None:
    scenario = map_scenario(exp2)
    with pytest.raises(ScenarioError, match="supports only closed-form terrain") as info:
        export_robotarium(scenario, steps=10)
    assert "'ground'" in str(info.value) and "'rabbit'" in str(info.value)
    # a map is fine where no robot needs a barrier from it: turtles go everywhere
    only_turtles = scenario.with_team([r for r in scenario.team if r.species == "turtle"])
    assert export_robotarium(only_turtles, steps=10).robots == 4


def test_refuses_an_arena_larger_than_the_testbed(exp1: Scenario) -> None:
    wide = dataclasses.replace(exp1, arena=Arena(-2.0, 2.0, -1.0, 1.0), located=None)
    with pytest.raises(ScenarioError, match="does not fit on the Robotarium's testbed"):
        export_robotarium(wide, steps=10)


def test_refuses_a_body_off_its_terrain(exp1: Scenario) -> None:
    team = [RobotSpec("rabbit", (0.05, 0.0)), RobotSpec("turtle", (0.8, 0.5))]
    with pytest.raises(ScenarioError, match=r"robot 0 \(rabbit\) at \(0.05, 0\) is 0.050 m"):
        export_robotarium(exp1.with_team(team), steps=10)
    team = [RobotSpec("turtle", (1.57, 0.0))]
    with pytest.raises(ScenarioError, match="from the arena's edge"):
        export_robotarium(exp1.with_team(team), steps=10)


def test_refuses_robots_on_top_of_each_other(exp1: Scenario) -> None:
    team = [RobotSpec("turtle", (0.5, 0.5)), RobotSpec("turtle", (0.55, 0.5))]
    with pytest.raises(ScenarioError, match=r"robots 0 and 1 start 0\.050 m apart"):
        export_robotarium(exp1.with_team(team), steps=10)


def test_write_refuses_to_overwrite(exp1: Scenario, tmp_path: Path) -> None:
    target = tmp_path / "sub" / "main.py"
    result = write_robotarium(exp1, target, steps=20)
    assert target.read_text() == result.source
    with pytest.raises(OutputError, match="exists; choose another -o or add --force"):
        write_robotarium(exp1, target, steps=20)
    write_robotarium(exp1, target, steps=30, force=True)
    assert '"iterations": 30,' in target.read_text()
    with pytest.raises(OutputError, match="is a folder"):
        write_robotarium(exp1, tmp_path, steps=20)


def test_failed_export_writes_nothing(exp2: Scenario, tmp_path: Path) -> None:
    target = tmp_path / "main.py"
    with pytest.raises(ScenarioError):
        write_robotarium(exp2, target, steps=10**6)
    assert not target.exists()


# ------------------------------------------------------------------ the command


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="terracover")
    add_commands(p.add_subparsers(dest="command", required=True))
    return p


def test_command_writes_the_script(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    team = tmp_path / "team.csv"
    team.write_text("species,x,y\nrabbit,1.3,0.5\nturtle,0.0,0.0\nrabbit,-1.3,0.0\n")
    out = tmp_path / "main.py"
    argv = ["export", "robotarium", "paper-exp2", "-o", str(out), "--team", str(team)]
    args = parser().parse_args([*argv, "--steps", "50"])
    assert args.func(args) == 0
    err = capsys.readouterr().err
    assert "paper-exp2: 3 robots, 50 iterations (1.7 s on the Robotarium)" in err
    text = out.read_text()
    assert f"--team {team} --steps 50`" in " ".join(text.split())  # named in the header
    assert '"iterations": 50,' in text
    args = parser().parse_args(argv)
    with pytest.raises(OutputError):
        args.func(args)
    args = parser().parse_args([*argv, "--steps", "0", "--force"])
    with pytest.raises(ArgumentError, match="--steps must be at least 1"):
        args.func(args)
    with pytest.raises(SystemExit):
        parser().parse_args(["export", "robotarium", "paper-exp2"])  # -o is required


def test_check_without_a_usable_interpreter_is_a_usage_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from terracover.cli import main

    argv = ["export", "robotarium", "paper-exp1-robotarium", "-o", str(tmp_path / "m.py")]
    assert main([*argv, "--steps", "5", "--python", str(tmp_path / "no-python")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("terracover: error: cannot run the interpreter "), err


def test_check_reads_a_rejection_and_measures_the_poses(tmp_path: Path, exp2: Scenario) -> None:
    """A stand-in script that prints V2.1's rejection and records two robots 0.1 m apart."""
    pytest.importorskip("rps.robotarium")
    from terracover.export.simcheck import check_script

    team = exp2.with_team([RobotSpec("rabbit", (1.2, 0.3)), RobotSpec("turtle", (0.0, 0.0))])
    script = tmp_path / "fake.py"
    script.write_text(
        "import os\nimport numpy as np\n"
        "poses = np.zeros((3, 2, 3))\n"
        "poses[0, 0], poses[1, 0] = 1.2, 0.3\n"
        "poses[0, 1, 1] = 1.1\n"
        "poses[1, 1, 1] = 0.3\n"
        "np.save(os.environ['TERRACOVER_POSES'], poses)\n"
        "print('terracover: x, 2 robots, 2 iterations')\n"
        "print('terracover: control step 3.0 ms mean, 40.0 ms max at iteration 1 (the ...)')\n"
        "print('terracover: smallest terrain barrier value 0.01 (>= 0 ...)')\n"
        "print('Errors detected, your script will NOT run on the Robotarium!')\n",
        encoding="utf-8",
    )
    checked = check_script(team, script)
    assert not checked.accepted
    assert checked.verdict.startswith("Errors detected")
    assert checked.iterations == 2 and checked.slowest_iteration == 1
    assert checked.slowest == pytest.approx(0.040)
    assert checked.robot_gap == pytest.approx(0.1) and checked.robot_pair == (0, 1)
    assert checked.smallest_barrier == pytest.approx(0.01)
    # the rabbit's centre (1.2, 0.3) is on the ground: its edge is the parabola x = 1 - y^2
    assert 0.0 < checked.terrain_edge < 0.3
    assert "over the 33 ms budget" in checked.lines()[2]
