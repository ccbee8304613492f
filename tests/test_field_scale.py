"""Field-scale worlds (issue 18): a 500 m site runs, scales exactly, refuses what it cannot hold."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import shapely
from benchmarks.peak import run_peak

from terracover import SafetyFilter, simulate
from terracover.cli import main
from terracover.io.maps import read_vector_map
from terracover.scenario.load import load_scenario, scenario_from_text

MAPS = Path(__file__).resolve().parents[1] / "src/terracover/scenario/builtin/maps"
SRC = Path(__file__).resolve().parents[1] / "src"
#: Trajectories of a world and of the same world scaled by 100 agree to this fraction of the
#: arena's longer side (measured: 7e-16; floating-point rounding only).
SCALE_TOLERANCE = 1e-9


def test_field_lake_rabbits_pushed_into_the_lake_stay_on_the_true_ground() -> None:
    """Rabbits driven at full speed at targets in the lake, as the run's filter sees them."""
    scenario = load_scenario("field-lake")
    world, dt = scenario.world, scenario.simulation.dt
    water = read_vector_map(MAPS / "field-lake.geojson")["water"]
    ground = next(d for d in world.domains if d.species == "rabbit")
    rng = np.random.default_rng(0)
    # Start on the ground within 20 m of the shore, inside the synthesised safe set.
    ring = shapely.difference(shapely.buffer(water, 20.0), shapely.buffer(water, 2.0))
    lo, hi = np.array(ring.bounds[:2]), np.array(ring.bounds[2:])
    cand = rng.uniform(lo, hi, size=(4000, 2))
    p = cand[shapely.contains_xy(ring, cand[:, 0], cand[:, 1])][:200]
    flt = SafetyFilter(world, np.full(len(p), ground.index), scenario.filter, dt)
    p = p[flt.barrier_values(p) >= 0]
    flt = SafetyFilter(world, np.full(len(p), ground.index), scenario.filter, dt)
    targets = np.array([250.0, 150.0]) + rng.uniform(-60, 60, size=p.shape)
    closest = np.inf
    for _ in range(150):
        p = p + dt * flt(p, 50.0 * (targets - p)).u
        assert not shapely.intersects_xy(water, p[:, 0], p[:, 1]).any()
        assert shapely.contains_xy(ground.geometry, p[:, 0], p[:, 1]).all()
        closest = min(closest, float(shapely.distance(water, shapely.points(p)).min()))
    # They were held at the shore, not kept away: within the band the smoothing (1.6 m) gives up.
    assert len(p) >= 100 and closest < 2.0


def test_field_lake_check_and_run_succeed_within_a_gigabyte(tmp_path: Path) -> None:
    code = (
        "from terracover.cli import main\n"
        f"assert main(['check', 'field-lake']) == 0\n"
        f"assert main(['run', 'field-lake', '--out', {str(tmp_path / 'out')!r}, '--steps', '20',"
        " '--no-figures', '--no-viewer', '--quiet']) == 0\n"
    )
    # The child's own peak: its ru_maxrss would start at this test process's (benchmarks.peak).
    env = {"PYTHONPATH": str(SRC), "PATH": "/usr/bin:/bin", "MPLBACKEND": "Agg"}
    _, peak_mb, status, err = run_peak([sys.executable, "-c", code], env)
    assert status == 0, err
    assert peak_mb < 1000.0  # within 1 GB
    assert (tmp_path / "out" / "summary.json").exists()


def test_a_world_too_fine_for_the_budget_is_refused_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = (Path(SRC) / "terracover/scenario/builtin/field-lake.yaml").read_text("utf-8")
    fine = tmp_path / "fine.yaml"
    (tmp_path / "maps").mkdir()
    (tmp_path / "maps" / "field-lake.geojson").write_bytes(
        (MAPS / "field-lake.geojson").read_bytes()
    )
    fine.write_text(text.replace("speed_limit: 2.0", "speed_limit: 2.0\n  barrier_spacing: 0.001"))
    out = tmp_path / "out"
    for argv in (["check", str(fine)], ["run", str(fine), "--out", str(out)]):
        assert main(argv) == 2
        captured = capsys.readouterr()
        assert captured.out == "" and captured.err.count("\n") == 1
        assert "memory budget of 512 MB" in captured.err
        assert "filter.barrier_spacing" in captured.err and "Traceback" not in captured.err
    assert not out.exists()


def _lake(k: float) -> dict:
    ring = []
    for j in range(41):
        t = 2 * math.pi * j / 40
        r = 1 + 0.1 * math.sin(3 * t)
        ring.append([k * (0.1 + 0.7 * r * math.cos(t)), k * (0.05 + 0.45 * r * math.sin(t))])
    feature = {"type": "Feature", "properties": {"terrain": "water"}}
    feature["geometry"] = {"type": "Polygon", "coordinates": [ring]}
    return {"type": "FeatureCollection", "features": [feature]}


def _scaled(k: float) -> str:
    """The Robotarium-sized lake world with every length times ``k`` (speeds too, same dt)."""
    team = [
        ("rabbit", -0.2, -0.75),
        ("rabbit", 0.4, 0.75),
        ("turtle", 0.1, 0.0),
    ]
    robots = "\n".join(
        f"  - {{species: {s}, position: [{k * x!r}, {k * y!r}]}}" for s, x, y in team
    )
    var = 0.04 * k * k
    cov = f"[[{var!r}, 0.0], [0.0, {var!r}]]"
    return f"""name: scaled
arena: {{xmin: {-1.6 * k!r}, xmax: {1.6 * k!r}, ymin: {-1.0 * k!r}, ymax: {1.0 * k!r}}}
terrains:
  - {{name: water, map: {{file: lake.geojson}}}}
  - {{name: ground, rest: true}}
species:
  rabbit: {{terrains: [ground]}}
  turtle: {{terrains: [ground, water]}}
density:
  kind: mixture
  components:
    - {{weight: 1.0, mean: [{-1.0 * k!r}, {0.3 * k!r}], covariance: {cov}}}
    - {{weight: 1.0, mean: [{0.9 * k!r}, {-0.2 * k!r}], covariance: {cov}}}
team:
{robots}
controller: {{gain: 3.0}}
filter: {{speed_limit: {0.2 * k!r}, alpha: {{kind: cubic, coefficient: {100.0 / (k * k)!r}}}}}
simulation: {{dt: 0.033, steps: 80, tolerance: {1e-3 * k!r}}}
"""


def test_a_world_scaled_by_100_gives_the_same_trajectories(tmp_path: Path) -> None:
    runs = {}
    for k in (1.0, 100.0):
        folder = tmp_path / str(int(k))
        folder.mkdir()
        (folder / "lake.geojson").write_text(json.dumps(_lake(k)))
        scenario = scenario_from_text(_scaled(k), base=folder)
        runs[k] = simulate(scenario)
    small, large = runs[1.0], runs[100.0]
    assert small.positions.shape == large.positions.shape
    assert np.abs(large.positions / 100.0 - small.positions).max() <= SCALE_TOLERANCE * 3.2
    # The synthesised barrier took part: it is the same barrier in scaled units.
    assert small.barrier_active.any()
    assert np.array_equal(small.barrier_active, large.barrier_active)
