"""``terracover export robotarium ... --check``: run the written script in a Robotarium simulator.

:func:`check_script` runs the script headless in a subprocess (the current interpreter, or a
given one, with its installed ``rps``), records the poses it saw and reads what it printed: the
simulator's own ``debug()`` verdict, the iterations, the control computation per iteration
against the Robotarium's 33 ms. From the poses it measures the closest approach of a robot's
centre to the edge of its terrain (the arena's edge for a robot allowed everywhere) and of two
robots' centres.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely
from numpy.typing import NDArray

from terracover.errors import ArgumentError
from terracover.scenario import Scenario

__all__ = ["BUDGET", "SimulatorCheck", "check_script"]

#: One Robotarium iteration (s): the control computation must fit in it.
BUDGET = 0.033

_VERDICTS = (
    "Errors detected",  # V2.1 debug(): rejected
    "No hard errors",  # V2.1: accepted, with actuator warnings
    "No errors",  # V2.1 and 0.0.0 (call_at_scripts_end): accepted
    "Simulation had",  # 0.0.0: an error (collision, boundary, actuator) counted
)


@dataclass(frozen=True)
class SimulatorCheck:
    """What a run of the exported script in a simulator showed.

    Attributes
    ----------
    verdict : str
        The simulator's own verdict line (``debug()``), or what went wrong.
    accepted : bool
        The script ran to its end and the simulator found no hard error.
    iterations : int
        Iterations the script ran.
    slowest : float
        The slowest iteration's control computation (s), everything but the simulator's step.
    slowest_iteration : int
    mean : float
        Mean control computation per iteration (s).
    terrain_edge : float
        Closest approach of a robot's centre to the edge of its accessible terrain (m);
        negative: outside it.
    terrain_robot : int
    robot_gap : float
        Closest approach of two robots' centres (m); ``inf`` for one robot.
    robot_pair : tuple of int
    smallest_barrier : float
        The script's smallest terrain barrier value (``inf`` when no robot has one).
    output : str
        Everything the script printed.
    """

    verdict: str
    accepted: bool
    iterations: int
    slowest: float
    slowest_iteration: int
    mean: float
    terrain_edge: float
    terrain_robot: int
    robot_gap: float
    robot_pair: tuple[int, int]
    smallest_barrier: float
    output: str

    def lines(self) -> list[str]:
        """The report, one line per finding."""
        over = "over" if self.slowest > BUDGET else "within"
        return [
            f"simulator: {self.verdict}",
            f"iterations: {self.iterations}",
            f"slowest iteration: {1e3 * self.slowest:.1f} ms (iteration "
            f"{self.slowest_iteration}; mean {1e3 * self.mean:.1f} ms), {over} the "
            f"{1e3 * BUDGET:.0f} ms budget",
            f"closest to a terrain edge: {self.terrain_edge:.3f} m (robot {self.terrain_robot}'s "
            "centre)",
            f"closest two robots: {self.robot_gap:.3f} m (robots {self.robot_pair[0]} and "
            f"{self.robot_pair[1]}, centres)",
            f"smallest terrain barrier value: {self.smallest_barrier:.4g}",
        ]


def _number(pattern: str, text: str) -> float | None:
    match = re.search(pattern, text)
    return float(match.group(1)) if match else None


def _verdict(text: str) -> str:
    for line in text.splitlines():
        if line.strip().startswith(_VERDICTS):
            return line.strip()
    return ""


def _edges(scenario: Scenario, poses: NDArray[np.float64]) -> tuple[float, int]:
    world = scenario.world
    access = scenario.locate_team()
    worst, robot = np.inf, -1
    for i in range(poses.shape[1]):
        domain = world.domains[int(access[i])].geometry
        centres = shapely.points(poses[0, i], poses[1, i])
        d = shapely.distance(domain.boundary, centres)
        d = np.where(shapely.covers(domain, centres), d, -d)
        if float(d.min()) < worst:
            worst, robot = float(d.min()), i
    return worst, robot


def _gap(poses: NDArray[np.float64]) -> tuple[float, tuple[int, int]]:
    n = poses.shape[1]
    if n < 2:
        return np.inf, (-1, -1)
    xy = poses[:2]
    gap = np.hypot(xy[0, :, None] - xy[0, None], xy[1, :, None] - xy[1, None])
    gap[np.arange(n), np.arange(n)] = np.inf
    t = np.argmin(gap.min(axis=(0, 1)))
    i, j = np.unravel_index(int(np.argmin(gap[:, :, t])), (n, n))
    return float(gap[i, j, t]), (int(min(i, j)), int(max(i, j)))


def check_script(
    scenario: Scenario,
    script: str | os.PathLike[str],
    *,
    python: str | None = None,
    timeout: float | None = None,
) -> SimulatorCheck:
    """Run an exported script headless in a simulator and measure what it did.

    Parameters
    ----------
    scenario : Scenario
        The scenario (with the team) the script was exported from.
    script : path
    python : str, optional
        The interpreter to run it with (default: this one); it must import ``rps``.
    timeout : float, optional
        Seconds before the run is abandoned.

    Returns
    -------
    SimulatorCheck
        ``accepted`` is false when the script failed or the simulator found errors.

    Raises
    ------
    ArgumentError
        The interpreter cannot be started or has no ``rps``.
    """
    exe = python or sys.executable
    path = Path(script).resolve()
    try:
        probe = subprocess.run(
            [exe, "-c", "import rps.robotarium"], capture_output=True, text=True, timeout=120
        )
    except (OSError, subprocess.SubprocessError) as exc:
        raise ArgumentError(f"cannot run the interpreter {exe}: {exc}") from None
    if probe.returncode != 0:
        last = (probe.stderr.strip().splitlines() or ["?"])[-1]
        raise ArgumentError(
            f"{exe} cannot import the Robotarium simulator ({last}): install it there, e.g. "
            "pip install robotarium_python_simulator-2.1.0.tar.gz, or pass --python"
        )
    with tempfile.TemporaryDirectory(prefix="terracover-check-") as tmp:
        recorded = Path(tmp) / "poses.npy"
        env = dict(
            os.environ, TERRACOVER_HEADLESS="1", MPLBACKEND="Agg", TERRACOVER_POSES=str(recorded)
        )
        try:
            done = subprocess.run(
                [exe, str(path)],
                capture_output=True,
                text=True,
                timeout=timeout,
                env=env,
                cwd=path.parent,
            )
        except subprocess.TimeoutExpired:
            raise ArgumentError(f"{path.name} did not finish within {timeout:g} s") from None
        output = done.stdout + done.stderr
        poses = np.load(recorded) if recorded.exists() else None
    verdict = _verdict(done.stdout)
    if done.returncode != 0 or poses is None:
        last = (done.stderr.strip().splitlines() or ["no output"])[-1]
        verdict = f"the script failed (exit {done.returncode}): {last}"
    elif not verdict:
        verdict = "the simulator printed no verdict"
    accepted = (
        done.returncode == 0
        and poses is not None
        and verdict.startswith(("No errors", "No hard errors"))
    )
    iterations = int(_number(r"robots, (\d+) iterations", done.stdout) or 0)
    mean = _number(r"control step (\S+) ms mean", done.stdout)
    slowest = _number(r"ms mean, (\S+) ms max", done.stdout)
    at = _number(r"ms max at iteration (\d+)", done.stdout)
    barrier = _number(r"smallest terrain barrier value (\S+) ", done.stdout)
    if poses is not None:
        edge, robot = _edges(scenario, poses)
        gap, pair = _gap(poses)
    else:
        edge, robot, gap, pair = np.nan, -1, np.nan, (-1, -1)
    return SimulatorCheck(
        verdict=verdict,
        accepted=accepted,
        iterations=iterations,
        slowest=np.nan if slowest is None else slowest / 1e3,
        slowest_iteration=-1 if at is None else int(at),
        mean=np.nan if mean is None else mean / 1e3,
        terrain_edge=edge,
        terrain_robot=robot,
        robot_gap=gap,
        robot_pair=pair,
        smallest_barrier=np.inf if barrier is None else barrier,
        output=output,
    )
