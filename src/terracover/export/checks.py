"""What a Robotarium export checks: the testbed's limits, margin barriers and start poses.

Every limit says where it comes from (the simulator's code or the Robotarium's guide). A
scenario that breaks one is refused at export with one line naming it, before any script is
written (:func:`check_limits`, :func:`check_closed_form`); the margin barriers that keep each
whole robot on its terrain are built and bounded here (:func:`constraint_info`), and a start
heading is chosen for every robot whose look-ahead point satisfies them (:func:`start_headings`,
:func:`check_start`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import shapely
from numpy.typing import NDArray

from terracover.errors import ScenarioError
from terracover.partition import make_partitioner
from terracover.scenario import Scenario
from terracover.world.species import Constraint
from terracover.world.world import World

if TYPE_CHECKING:
    from terracover.export.robotarium import RobotariumOptions

__all__ = [
    "CHARGER_POSES",
    "COLLISION_DIAMETER",
    "COLLISION_OFFSET",
    "INITIALIZATION_RESERVE",
    "MAX_ROBOTS",
    "MAX_SECONDS",
    "MAX_SPEED",
    "ROBOT_DIAMETER",
    "SIMULATOR_ROBOTS",
    "TESTBED",
    "TESTBED_ROBOTS",
    "TIME_STEP",
    "ConstraintInfo",
    "check_closed_form",
    "check_limits",
    "check_start",
    "constraint_info",
    "identifier",
    "is_number",
    "start_headings",
]

#: Both simulators ``assert 0 <= number_of_robots <= 50`` (``rps/robotarium_abc.py``).
SIMULATOR_ROBOTS = 50
#: Simulator V2.1 (``rps/utilities/misc.py``, ``generate_initial_poses``) takes every robot's
#: first pose from 22 chargers (11 along each long side, ``random.sample(poses, N)``), in its
#: constructor, headless or not: more robots raise ``ValueError: Sample larger than population
#: or is negative``.
CHARGER_POSES = 22
#: The Robotarium Python guide (section 4.2.1): "Currently the Robotarium accepts up to 20 robots
#: for the experiments". The tightest of the three limits, and the one export enforces.
TESTBED_ROBOTS = 20
MAX_ROBOTS = min(SIMULATOR_ROBOTS, CHARGER_POSES, TESTBED_ROBOTS)
#: Simulator V2.1 (``rps/robotarium_abc.py``, ``_validate``) counts a collision whenever two
#: colliders, placed this far ahead of the robots' centres, are closer than
#: :data:`COLLISION_DIAMETER`; ``debug()`` then rejects the script.
COLLISION_OFFSET = 0.025
COLLISION_DIAMETER = 0.135
#: One iteration of the Robotarium (s); fixed by the testbed.
TIME_STEP = 0.033
#: The Robotarium Python guide (section 2.7.10): "each experiment may take up to 15 minutes
#: (900 seconds)".
MAX_SECONDS = 900.0
#: Time (s) left for the current Robotarium's initialization phase (driving the robots onto their
#: start poses, which also counts) before a warning; about 80 s for paper-exp2 in its simulator.
INITIALIZATION_RESERVE = 120.0
#: The testbed ``(xmin, xmax, ymin, ymax)`` in metres.
TESTBED = (-1.6, 1.6, -1.0, 1.0)
#: The robots' top speed (m/s).
MAX_SPEED = 0.2
#: The robots' diameter (m): centres closer than this are robots on top of each other.
ROBOT_DIAMETER = 0.11

_HEADINGS = 72


@dataclass(frozen=True)
class ConstraintInfo:
    name: str
    constraint: Constraint
    curvature: float  # M: bounds max(0, -lambda_min(Hess g)) (exact for degree <= 2)
    step_curvature: float  # the same for the margin barrier h, for the discrete-time term
    exact: bool


# ------------------------------------------------------------------------------ the checks


def is_number(value: object) -> bool:
    return not isinstance(value, bool) and isinstance(value, int | float)


def check_limits(scenario: Scenario, iterations: int, options: RobotariumOptions) -> list[str]:
    warnings = []
    n = len(scenario.team)
    if n > options.max_robots:
        raise ScenarioError(
            f"the team has {n} robots; the Robotarium runs at most {options.max_robots} "
            f"(the testbed takes up to {TESTBED_ROBOTS}, its Python guide 4.2.1; simulator "
            f"V2.1 starts at most {CHARGER_POSES} from its chargers): pass a smaller team "
            "with --team"
        )
    most = math.floor(options.max_seconds / TIME_STEP + 1e-9)
    if iterations < 1:
        raise ScenarioError(f"the experiment needs at least 1 iteration, got {iterations}")
    if iterations > most:
        raise ScenarioError(
            f"{iterations} iterations take {iterations * TIME_STEP:.0f} s on the Robotarium "
            f"({TIME_STEP} s each); an experiment may take at most {options.max_seconds:.0f} s "
            f"({most} iterations): pass fewer with --steps"
        )
    if iterations * TIME_STEP > options.max_seconds - INITIALIZATION_RESERVE:
        warnings.append(
            f"{iterations * TIME_STEP:.0f} s of iterations leave less than "
            f"{INITIALIZATION_RESERVE:.0f} s of the {options.max_seconds:.0f} s for the current "
            "Robotarium's initialization, which first drives the robots to their start poses "
            "(about 80 s for paper-exp2's team in its simulator)"
        )
    if n == 1:
        warnings.append(
            "one robot: the current simulator's certificate returns a single robot's velocity "
            "unchanged, so no boundary barrier keeps it inside the arena"
        )
    a = scenario.arena
    xmin, xmax, ymin, ymax = TESTBED
    if a.xmin < xmin - 1e-9 or a.xmax > xmax + 1e-9 or a.ymin < ymin - 1e-9 or a.ymax > ymax + 1e-9:
        raise ScenarioError(
            f"the arena [{a.xmin:g}, {a.xmax:g}] x [{a.ymin:g}, {a.ymax:g}] does not fit on the "
            f"Robotarium's testbed [{xmin:g}, {xmax:g}] x [{ymin:g}, {ymax:g}]"
        )
    if abs(scenario.simulation.dt - TIME_STEP) > 1e-12:
        warnings.append(
            f"the scenario's dt is {scenario.simulation.dt:g} s; the Robotarium steps every "
            f"{TIME_STEP} s, which the exported barriers use"
        )
    if scenario.filter.speed_limit > MAX_SPEED:
        warnings.append(
            f"speed_limit {scenario.filter.speed_limit:g} m/s is above the robots' "
            f"{MAX_SPEED} m/s; the script uses {MAX_SPEED} m/s"
        )
    if not scenario.filter.enabled:
        warnings.append("the scenario disables its filter; the Robotarium script keeps it on")
    if scenario.filter.combine == "min":
        warnings.append("combine 'min' is exported as one barrier row per constraint (same set)")
    return warnings


def check_closed_form(world: World, access: NDArray[np.intp], scenario: Scenario) -> None:
    for d in sorted({int(k) for k in access}):
        domain = world.domains[d]
        if domain.constraints is None:
            robot = int(np.flatnonzero(access == d)[0])
            raise ScenarioError(
                f"accessible domain {domain.name!r} of species {domain.species!r} (robot "
                f"{robot}) has no closed-form description (a map terrain, or several regions "
                "beside a 'rest' terrain); the Robotarium export supports only closed-form "
                "terrain: describe its terrains by inequalities",
                where=scenario.team[robot].where,
            )


# ------------------------------------------------------------------------------ barriers


def _margin_barrier(
    c: Constraint, points: NDArray[np.float64], r: float, curvature: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``h = g - r |grad g| - M r^2 / 2`` and its gradient at the points (as in the script)."""
    with np.errstate(all="ignore"):
        g = c.value(points)
        grad = c.gradient(points)
        hess = c.hessian(points)
        norm = np.maximum(np.hypot(grad[:, 0], grad[:, 1]), 1e-12)
        h = g - r * norm - 0.5 * curvature * r * r
        dh = grad - r * np.einsum("mij,mj->mi", hess, grad) / norm[:, None]
    return h, dh


def _grid(world: World, pad: float, n: int = 161) -> NDArray[np.float64]:
    a = world.arena
    xs = np.linspace(a.xmin - pad, a.xmax + pad, n)
    ys = np.linspace(a.ymin - pad, a.ymax + pad, max(int(n * a.height / a.width), 2))
    gx, gy = np.meshgrid(xs, ys)
    return np.column_stack([gx.ravel(), gy.ravel()])


def _lowest_eigenvalue(hess: NDArray[np.float64]) -> NDArray[np.float64]:
    finite = np.isfinite(hess).all(axis=(1, 2))
    if not finite.any():
        return np.zeros(1)
    sym = 0.5 * (hess[finite] + np.swapaxes(hess[finite], 1, 2))
    return np.asarray(np.linalg.eigvalsh(sym)[:, 0], dtype=np.float64)


def constraint_info(
    name: str, c: Constraint, world: World, r: float, warnings: list[str]
) -> ConstraintInfo:
    """The curvature bounds the script needs for one constraint.

    ``M`` is exact (a constant Hessian) for polynomials of degree <= 2; otherwise it is the
    largest downward curvature on a grid over the arena (plus the margin), times 1.25.
    The discrete-time term's curvature of ``h`` comes from finite differences of ``grad h`` on
    the same grid, where ``h >= 0``.
    """
    degree = c.polynomial_degree
    exact = degree is not None and degree <= 2
    grid = _grid(world, r)
    with np.errstate(all="ignore"):
        if exact:
            lam = _lowest_eigenvalue(c.hessian(np.zeros((1, 2))))
            curvature = max(0.0, -float(lam.min()))
        else:
            lam = _lowest_eigenvalue(c.hessian(grid))
            curvature = 1.25 * max(0.0, -float(lam.min()))
            warnings.append(
                f"terrain constraint {c.text!r} is not a polynomial of degree <= 2: its body "
                f"margin uses a curvature bound sampled on a grid ({curvature:.4g}), not an "
                "exact one"
            )
        h, _ = _margin_barrier(c, grid, r, curvature)
        inside = np.isfinite(h) & (h >= 0.0)
        eps = 1e-5
        step = np.zeros(1)
        if inside.any():
            p = grid[inside]
            cols = []
            for e in (np.array([eps, 0.0]), np.array([0.0, eps])):
                _, plus = _margin_barrier(c, p + e, r, curvature)
                _, minus = _margin_barrier(c, p - e, r, curvature)
                cols.append((plus - minus) / (2.0 * eps))
            step = _lowest_eigenvalue(np.stack(cols, axis=-1))
    step_curvature = max(curvature, 1.1 * max(0.0, -float(step.min())))
    return ConstraintInfo(
        name=name,
        constraint=c,
        curvature=_round_up(curvature),
        step_curvature=_round_up(step_curvature),
        exact=exact,
    )


def _round_up(value: float) -> float:
    """``value`` rounded up to 6 decimals (a readable bound that is still a bound)."""
    return math.ceil(value * 1e6 - 1e-9) / 1e6 if value > 0 else 0.0


def identifier(*parts: str) -> str:
    text = "_".join(re.sub(r"\W+", "_", p).strip("_") for p in parts).lower()
    return text if text[:1].isalpha() else f"c_{text}"


# ------------------------------------------------------------------------------ start poses


def start_headings(
    scenario: Scenario,
    world: World,
    access: NDArray[np.intp],
    infos: dict[int, list[ConstraintInfo]],
    options: RobotariumOptions,
) -> NDArray[np.float64]:
    """A start heading per robot whose look-ahead point satisfies every margin barrier.

    Among those, the one nearest the direction of the robot's first centroid.

    Raises
    ------
    ScenarioError
        A robot too close to its terrain's edge for any heading.
    """
    positions = scenario.positions
    part = make_partitioner(world, "exact", scenario.simulation.definition)(positions, access)
    angles = np.linspace(-np.pi, np.pi, _HEADINGS, endpoint=False)
    ahead = options.projection_distance * np.column_stack([np.cos(angles), np.sin(angles)])
    out = np.zeros(len(positions))
    r = options.margin
    for i, p in enumerate(positions):
        q = p + ahead
        ok = np.ones(len(angles), dtype=bool)
        worst = np.full(len(angles), np.inf)
        for info in infos[int(access[i])]:
            h, _ = _margin_barrier(info.constraint, q, r, info.curvature)
            ok &= np.isfinite(h) & (h >= 0.0)
            worst = np.minimum(worst, np.where(np.isfinite(h), h, -np.inf))
        if not ok.any():
            domain = world.domains[int(access[i])]
            edge = float(shapely.distance(domain.geometry.boundary, shapely.Point(p)))
            raise ScenarioError(
                f"robot {i} ({scenario.team[i].species}) at ({p[0]:.6g}, {p[1]:.6g}) is "
                f"{edge:.3f} m from the edge of its terrain ({domain.name}); on the Robotarium "
                f"its look-ahead point ({options.projection_distance} m ahead) must stay "
                f"{r} m inside so that its body stays on the terrain: move it at least "
                f"{r + options.projection_distance:.3f} m inside",
                where=scenario.team[i].where,
            )
        goal = part.centroid[i] - p
        want = math.atan2(goal[1], goal[0]) if np.hypot(*goal) > 1e-9 else 0.0
        miss = np.abs(np.angle(np.exp(1j * (angles - want))))
        out[i] = angles[int(np.argmin(np.where(ok, miss, np.inf)))]
    return out


def check_start(
    scenario: Scenario, poses: NDArray[np.float64], options: RobotariumOptions
) -> list[str]:
    warnings = []
    p = poses[:2].T
    a = scenario.arena
    wall = np.minimum.reduce(
        [p[:, 0] - a.xmin, a.xmax - p[:, 0], p[:, 1] - a.ymin, a.ymax - p[:, 1]]
    )
    bad = np.flatnonzero(wall < options.body_radius)
    if len(bad):
        i = int(bad[0])
        raise ScenarioError(
            f"robot {i} at ({p[i, 0]:.6g}, {p[i, 1]:.6g}) is {wall[i]:.3f} m from the arena's "
            f"edge: its body (radius {options.body_radius} m) would stick out",
            where=scenario.team[i].where,
        )
    q = p + options.projection_distance * np.column_stack([np.cos(poses[2]), np.sin(poses[2])])
    if len(p) > 1:
        d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
        np.fill_diagonal(d, np.inf)
        lo, hi = sorted(int(k) for k in np.unravel_index(int(np.argmin(d)), d.shape))
        if d[lo, hi] <= ROBOT_DIAMETER:
            raise ScenarioError(
                f"robots {lo} and {hi} start {d[lo, hi]:.3f} m apart; Robotarium robots are "
                f"{ROBOT_DIAMETER} m wide",
                where=scenario.team[hi].where,
            )
        c = p + COLLISION_OFFSET * np.column_stack([np.cos(poses[2]), np.sin(poses[2])])
        dc = np.hypot(*(c[:, None, :] - c[None, :, :]).transpose(2, 0, 1))
        np.fill_diagonal(dc, np.inf)
        if dc.min() <= COLLISION_DIAMETER:
            i, j = sorted(int(k) for k in np.unravel_index(int(np.argmin(dc)), dc.shape))
            raise ScenarioError(
                f"robots {i} and {j} start with colliders {dc.min():.3f} m apart; simulator "
                f"V2.1 counts a collision at {COLLISION_DIAMETER} m or less between points "
                f"{COLLISION_OFFSET} m ahead of the centres, and debug() rejects the script: "
                "move them apart",
                where=scenario.team[j].where,
            )
        dq = np.hypot(*(q[:, None, :] - q[None, :, :]).transpose(2, 0, 1))
        np.fill_diagonal(dq, np.inf)
        if dq.min() < options.safety_radius:
            i, j = sorted(int(k) for k in np.unravel_index(int(np.argmin(dq)), dq.shape))
            warnings.append(
                f"robots {i} and {j} start with look-ahead points {dq.min():.3f} m apart, less "
                f"than the certificate's {options.safety_radius} m: it will push them apart first"
            )
    inner = np.minimum.reduce(
        [q[:, 0] - a.xmin, a.xmax - q[:, 0], q[:, 1] - a.ymin, a.ymax - q[:, 1]]
    )
    close = np.flatnonzero(inner < 0.5 * options.safety_radius)
    if len(close):
        warnings.append(
            f"robot(s) {close.tolist()[:10]} start within {0.5 * options.safety_radius} m of the "
            "arena's edge: the certificate will pull them inwards first"
        )
    return warnings
