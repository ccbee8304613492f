"""The exported script in the Robotarium simulator: rabbits stay on the ground, nobody collides.

Needs ``robotarium-python-simulator`` (the package ``rps``); skipped without it. The script runs
in a subprocess, headless, and records the poses it saw; the checks are on those poses.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
import shapely

from terracover.export import write_robotarium
from terracover.scenario import Scenario
from terracover.scenario.load import load_scenario, scenario_from_text

pytest.importorskip("rps")
pytest.importorskip("rps.utilities.barrier_certificates")  # and its cvxopt

BODY_RADIUS = 0.055
#: The Robotarium Python guide (section 2.7.5) recommends keeping robots' centres at least
#: 0.15 m apart; the simulators flag collisions below 0.11 m (PyPI) or 0.135 m between colliders
#: placed 0.025 m ahead of the centres (current).
MIN_CENTRE_DISTANCE = 0.15


def run_script(script: Path, iterations: int, n: int) -> tuple[np.ndarray, str]:
    poses = script.with_suffix(".npy")
    env = dict(os.environ, TERRACOVER_HEADLESS="1", MPLBACKEND="Agg", TERRACOVER_POSES=str(poses))
    done = subprocess.run(
        [sys.executable, str(script)],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
        cwd=script.parent,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert "No errors" in done.stdout, done.stdout  # the simulator's own verdict
    recorded = np.load(poses)
    assert recorded.shape == (3, n, iterations + 1)
    return recorded, done.stdout


def check_safety(scenario: Scenario, poses: np.ndarray) -> dict[str, float]:
    """Assert the safety properties on recorded poses and return the measured margins."""
    world = scenario.world
    water = next(t for t in world.terrains if t.name == "water").geometry
    ground = next(t for t in world.terrains if t.name == "ground").geometry
    closest = np.inf
    for i, robot in enumerate(scenario.team):
        if robot.species != "rabbit":
            continue
        centres = shapely.points(poses[0, i], poses[1, i])
        assert shapely.contains(ground, centres).all(), f"rabbit {i} left the ground"
        distance = shapely.distance(water, centres)
        # the whole body: the centre at least one body radius from the water
        assert distance.min() >= BODY_RADIUS, f"rabbit {i} is {distance.min():.4f} m from water"
        closest = min(closest, float(distance.min()))
    xy = poses[:2]
    gap = np.hypot(xy[0, :, None] - xy[0, None], xy[1, :, None] - xy[1, None])
    n = poses.shape[1]
    gap[np.arange(n), np.arange(n)] = np.inf
    nearest = float(gap.min())
    assert nearest >= MIN_CENTRE_DISTANCE, nearest
    a = scenario.arena
    wall = np.min([xy[0] - a.xmin, a.xmax - xy[0], xy[1] - a.ymin, a.ymax - xy[1]])
    assert wall >= BODY_RADIUS
    return {"rabbit_to_water": closest, "robot_to_robot": nearest, "to_wall": float(wall)}


def smallest_barrier(stdout: str) -> float:
    match = re.search(r"smallest terrain barrier value (\S+) ", stdout)
    assert match is not None, stdout
    return float(match.group(1))


@pytest.mark.parametrize("name", ["paper-exp2-robotarium", "paper-exp2"])
def test_paper_exp2_in_the_simulator(tmp_path: Path, name: str) -> None:
    scenario = load_scenario(name)
    script = tmp_path / "main.py"
    write_robotarium(scenario, script, steps=300)
    poses, stdout = run_script(script, 300, 10)
    measured = check_safety(scenario, poses)
    assert smallest_barrier(stdout) >= 0.0
    print(f"{name}, 300 iterations: {measured}")  # shown with pytest -s
    # the robots did move towards their cells' centroids
    cost = re.search(r"locational cost (\S+) -> (\S+)", stdout)
    assert cost is not None and float(cost.group(2)) < 0.5 * float(cost.group(1))


def test_rabbits_pressed_against_the_water(tmp_path: Path) -> None:
    """A sharper density (Sigma = 0.05 I) pulls the rabbits to their terrains' edges."""
    text = (resources.files("terracover.scenario") / "builtin" / "paper-exp2.yaml").read_text()
    text = text.replace("name: paper-exp2", "name: paper-exp2-pressed").replace(
        "covariance: [[0.3, 0.0], [0.0, 0.3]]", "covariance: [[0.05, 0.0], [0.0, 0.05]]"
    )
    scenario = scenario_from_text(text, "pressed.yaml")
    script = tmp_path / "pressed.py"
    write_robotarium(scenario, script, steps=600)
    poses, stdout = run_script(script, 600, 10)
    measured = check_safety(scenario, poses)
    print(f"paper-exp2 with Sigma = 0.05 I, 600 iterations: {measured}")
    # the barrier was what held them: their look-ahead points reached the margin
    assert 0.0 <= smallest_barrier(stdout) < 0.05
    assert measured["rabbit_to_water"] < 0.2
