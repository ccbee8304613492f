"""The exported script in the Robotarium's current simulator (V2.1), with its pinned libraries.

A session fixture builds one venv (``<repo>/.robotarium-venv``, reused while the pins and the
sdist are unchanged) with the versions the Robotarium runs submissions with and V2.1 from
``<repo>/../shared/vendor``; skipped, with the reason, where that file is absent or the
installation fails. The scripts run headless and with the figure (Agg), through
``terracover export robotarium ... --check``'s :func:`check_script`.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import venv
from pathlib import Path

import pytest

from terracover.export import write_robotarium
from terracover.export.simcheck import check_script
from terracover.scenario.load import load_scenario

REPO = Path(__file__).resolve().parents[2]
SDIST = REPO.parent / "shared" / "vendor" / "robotarium_python_simulator-2.1.0.tar.gz"
#: The Robotarium's ``libraries.txt``.
PINS = ("numpy==2.2.6", "scipy==1.15.3", "shapely==2.1.2", "matplotlib==3.10.8", "cvxopt==1.3.2")
VENV = REPO / ".robotarium-venv"


@pytest.fixture(scope="session")
def v21() -> str:
    """The python of a venv with simulator V2.1 and the Robotarium's pinned libraries."""
    if not SDIST.exists():
        pytest.skip(f"simulator V2.1 not found at {SDIST} (../shared is absent)")
    stamp = hashlib.sha256(SDIST.read_bytes() + " ".join(PINS).encode()).hexdigest()
    python = VENV / "bin" / "python"
    done = VENV / "terracover-stamp"
    if not (done.exists() and done.read_text() == stamp and python.exists()):
        venv.create(VENV, with_pip=True, clear=True)
        install = subprocess.run(
            [str(python), "-m", "pip", "install", "-q", *PINS, str(SDIST)],
            capture_output=True,
            text=True,
            timeout=1200,
        )
        if install.returncode != 0:
            pytest.skip(f"could not install V2.1 and its pins: {install.stderr[-300:]}")
        done.write_text(stamp)
    return str(python)


def test_the_venv_has_the_robotariums_versions(v21: str) -> None:
    code = "import numpy, scipy, shapely, matplotlib, cvxopt, rps.robotarium as r; print("
    code += "numpy.__version__, scipy.__version__, shapely.__version__, matplotlib.__version__, "
    code += "cvxopt.__version__, hasattr(r.Robotarium, 'debug'))"
    out = subprocess.run([v21, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == [p.split("==")[1] for p in PINS] + ["True"]


def test_paper_exp2_headless_in_v21(tmp_path: Path, v21: str) -> None:
    scenario = load_scenario("paper-exp2-robotarium")
    script = tmp_path / "main.py"
    write_robotarium(scenario, script, steps=300)
    checked = check_script(scenario, script, python=v21, timeout=600)
    assert checked.accepted, checked.output
    assert checked.verdict.startswith("No errors or warnings"), checked.verdict
    assert checked.iterations == 300
    assert checked.smallest_barrier >= 0.0
    assert checked.terrain_edge >= 0.055  # the whole body on its terrain
    assert checked.robot_gap >= 0.15
    assert checked.slowest > 0.0  # measured; not compared with the budget here (load)


def test_paper_exp2_with_the_figure_in_v21(tmp_path: Path, v21: str) -> None:
    scenario = load_scenario("paper-exp2-robotarium")
    script = tmp_path / "main.py"
    write_robotarium(scenario, script, steps=60)
    env = dict(os.environ, MPLBACKEND="Agg", TERRACOVER_FAST="1")
    done = subprocess.run(
        [v21, str(script)], capture_output=True, text=True, timeout=600, env=env, cwd=tmp_path
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert "No errors or warnings" in done.stdout, done.stdout


def test_twenty_robots_run_in_v21(tmp_path: Path, v21: str) -> None:
    """The largest team export lets through starts in V2.1 (22 chargers) and passes debug()."""
    scenario = load_scenario("paper-exp2")
    from terracover.scenario.model import RobotSpec

    xs = [-1.35, -0.9, -0.45, 0.0, 0.45, 0.9, 1.35]
    team = [RobotSpec("turtle", (x, y)) for y in (-0.75, 0.0, 0.75) for x in xs][:20]
    scenario = scenario.with_team(team)
    script = tmp_path / "main.py"
    write_robotarium(scenario, script, steps=30)
    checked = check_script(scenario, script, python=v21, timeout=600)
    assert checked.accepted, checked.output


def test_check_from_the_command_line(tmp_path: Path, v21: str) -> None:
    script = tmp_path / "main.py"
    cmd = [sys.executable, "-m", "terracover.cli", "export", "robotarium", "paper-exp1-robotarium"]
    cmd += ["-o", str(script), "--steps", "30", "--python", v21]
    env = dict(os.environ, PYTHONPATH=str(REPO / "src"))
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
    assert done.returncode == 0, done.stdout + done.stderr
    lines = done.stdout.splitlines()
    assert lines[0].startswith("simulator: No errors"), lines
    assert lines[1] == "iterations: 30"
    assert "the 33 ms budget" in lines[2]
    assert lines[3].startswith("closest to a terrain edge: ")
    assert lines[4].startswith("closest two robots: ")
