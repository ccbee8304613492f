"""``terracover export robotarium``: one self-contained Python file to submit to the Robotarium.

The generated script embeds the scenario (terrain components as WKT, accessible domains, the
team's start poses, species, gains, the density, alpha, the number of iterations) and the
terrain barriers as emitted numpy code (:mod:`terracover.export.numpy_code`), and carries its own
partition, centroid quadrature and per-robot QP (the code of :mod:`terracover.export._runtime`).
It imports only numpy, scipy, shapely, the Robotarium's ``rps`` and the standard library's
``os`` and ``time``. See ``docs/robotarium.md``.

Checked at export time, each with a :class:`~terracover.errors.ScenarioError` saying what to
change: the Robotarium's limits (at most :data:`MAX_ROBOTS` robots, at most
:data:`MAX_SECONDS` s of iterations, the arena inside the testbed), terrain without a
closed-form description (a map), and start poses that leave a robot's body off its terrain or on
another robot.
"""

from __future__ import annotations

import json
import math
import re
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
import shapely
from numpy.typing import NDArray

from terracover.control.alpha import Alpha, Cubic, Linear
from terracover.errors import ArgumentError, OutputError, ScenarioError
from terracover.export.checks import (
    MAX_ROBOTS,
    MAX_SECONDS,
    MAX_SPEED,
    TIME_STEP,
    ConstraintInfo,
    check_closed_form,
    check_limits,
    check_start,
    constraint_info,
    identifier,
    is_number,
    start_headings,
)
from terracover.export.numpy_code import emit_constraint_function
from terracover.scenario import Scenario
from terracover.world.density import Density, Gaussian, GaussianMixture, Uniform
from terracover.world.world import World

__all__ = [
    "RobotariumExport",
    "RobotariumOptions",
    "export_robotarium",
    "write_robotarium",
]

_MARKERS = ("# >>> script\n", "# <<< script\n")


@dataclass(frozen=True)
class RobotariumOptions:
    """Settings of the exported experiment (all lengths in metres).

    Attributes
    ----------
    projection_distance : float
        How far ahead of a robot's centre its look-ahead (single-integrator) point is.
    body_radius : float
        The robot's radius (the GRITSBot X: 0.055).
    buffer : float
        Extra clearance of the terrain barrier, for what the single-integrator model of the
        look-ahead point does not see (unicycle integration, tracking noise).
    safety_radius : float
        Distance the Robotarium's certificate keeps between look-ahead points, and twice the
        distance it keeps them from the arena's edges. 0.25 keeps centres at least
        ``0.25 - 2 * 0.05 = 0.15`` apart (the guide's recommended minimum) and bodies inside the
        arena (``0.125 - 0.05 >= 0.055``).
    barrier_gain : float
        Gain of the Robotarium's certificate.
    max_robots : int
        Largest team, from 1 to :data:`~terracover.export.checks.MAX_ROBOTS` (20: the testbed's
        limit, below simulator V2.1's 22 chargers and both simulators' 50).
    max_seconds : float
        Longest experiment, ``iterations * 0.033`` s.
    geometry_tolerance : float
        Largest distance between the exported (simplified) terrain polygons and terracover's.
    """

    projection_distance: float = 0.05
    body_radius: float = 0.055
    buffer: float = 0.01
    safety_radius: float = 0.25
    barrier_gain: float = 100.0
    max_robots: int = MAX_ROBOTS
    max_seconds: float = MAX_SECONDS
    geometry_tolerance: float = 1e-4

    def __post_init__(self) -> None:
        for name in (
            "projection_distance",
            "body_radius",
            "safety_radius",
            "barrier_gain",
            "max_seconds",
            "geometry_tolerance",
        ):
            value = getattr(self, name)
            if not (is_number(value) and math.isfinite(value) and value > 0):
                raise ArgumentError(f"Robotarium option {name} must be positive, got {value!r}")
        if not (is_number(self.buffer) and math.isfinite(self.buffer) and self.buffer >= 0):
            raise ArgumentError(f"Robotarium option buffer must be >= 0, got {self.buffer!r}")
        if self.safety_radius < 0.12:  # the simulator on PyPI asserts this
            raise ArgumentError(f"safety_radius must be at least 0.12 m, got {self.safety_radius}")
        m = self.max_robots
        if isinstance(m, bool) or not isinstance(m, int) or not 1 <= m <= MAX_ROBOTS:
            raise ArgumentError(
                f"Robotarium option max_robots must be an integer from 1 to {MAX_ROBOTS}, got {m!r}"
            )

    @property
    def margin(self) -> float:
        """Clearance of the look-ahead point from the terrain's edge that holds the whole body."""
        return round(self.projection_distance + self.body_radius + self.buffer, 9)


@dataclass(frozen=True, eq=False)
class RobotariumExport:
    """An exported script and what was decided on the way.

    Attributes
    ----------
    source : str
        The Python file's text.
    scenario : str
    iterations : int
    start_poses : (3, n) array
        ``x, y, theta`` of every robot; ``theta`` chosen so that the look-ahead point starts
        inside the terrain margin, facing the robot's first centroid where possible.
    margin : float
        The terrain barrier's clearance (m).
    warnings : tuple of str
        What the user should know (more robots than the testbed takes, a clamped speed, ...).
    """

    source: str
    scenario: str
    iterations: int
    start_poses: NDArray[np.float64]
    margin: float
    warnings: tuple[str, ...] = field(default=())

    @property
    def robots(self) -> int:
        return int(self.start_poses.shape[1])

    @property
    def seconds(self) -> float:
        """How long the experiment runs on the Robotarium (s)."""
        return self.iterations * TIME_STEP


def _density_data(density: Density) -> dict[str, object]:
    if isinstance(density, Uniform):
        return {"kind": "uniform", "value": float(density.value)}
    if isinstance(density, Gaussian):
        weights, comps = [1.0], [density]
    elif isinstance(density, GaussianMixture):
        weights, comps = [float(w) for w in density.weights], list(density.components)
    else:
        raise ScenarioError(
            f"the Robotarium export supports Gaussian, mixture and uniform densities, not "
            f"{type(density).__name__}"
        )
    return {
        "kind": "gaussian" if isinstance(density, Gaussian) else "mixture",
        "components": [
            (
                w,
                tuple(float(v) for v in g.mean),
                tuple(tuple(float(v) for v in row) for row in g.covariance),
            )
            for w, g in zip(weights, comps, strict=True)
        ],
    }


def _alpha_data(alpha: Alpha) -> tuple[str, float]:
    if isinstance(alpha, Cubic):
        return ("cubic", float(alpha.coefficient))
    if isinstance(alpha, Linear):
        return ("linear", float(alpha.gamma))
    raise ScenarioError(f"the Robotarium export supports cubic and linear alpha, not {alpha!r}")


# ------------------------------------------------------------------------------ geometry


def _simplified(world: World, tolerance: float) -> list[shapely.Geometry]:
    """The terrain components, simplified together (shared edges stay shared) within tolerance."""
    geoms = np.array([a.geometry for a in world.atoms], dtype=object)

    def error(simplified: NDArray[np.object_]) -> float:
        return float(max(shapely.hausdorff_distance(geoms, simplified)))

    lo, hi = 0.0, 1.0
    best = geoms
    if hasattr(shapely, "coverage_simplify"):
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            trial = shapely.coverage_simplify(geoms, mid)
            if shapely.is_valid(trial).all() and error(trial) <= tolerance:
                best, lo = trial, mid
            else:
                hi = mid
    return list(best)


def _wkt_literal(name: str, geom: shapely.Geometry, width: int = 88) -> str:
    wkt = shapely.to_wkt(geom, rounding_precision=9, trim=True)
    pieces, line = [], ""
    for token in re.split(r"(?<=,) ", wkt):
        add = token if not line else " " + token
        if line and len(line) + len(add) > width:
            pieces.append(line + " ")
            line = token
        else:
            line += add
    pieces.append(line)
    body = "\n".join(f'    "{p}"' for p in pieces)
    return f"{name} = (\n{body}\n)\n"


# ------------------------------------------------------------------------------ the source


def _runtime_source() -> str:
    text = resources.files("terracover.export").joinpath("_runtime.py").read_text("utf-8")
    start, end = (text.index(m) + len(m) for m in _MARKERS)
    return text[start : end - len(_MARKERS[1])].strip("\n") + "\n"


def _literal(value: object) -> str:
    """Python literal text of plain data (floats round-trip)."""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, tuple):
        inner = ", ".join(_literal(v) for v in value)
        return f"({inner},)" if len(value) == 1 else f"({inner})"
    return repr(value)


def _docstring(text: str) -> str:
    return text.replace("\\", "/").replace('"""', "'''")


def _header(
    scenario: Scenario,
    iterations: int,
    options: RobotariumOptions,
    command: str | None,
    version: str,
) -> str:
    """The generated file's docstring: what it is, what it needs, what it does."""
    counts: dict[str, int] = {}
    for robot in scenario.team:
        counts[robot.species] = counts.get(robot.species, 0) + 1
    species = {s.name: s for s in scenario.species}
    team = ", ".join(
        f"{k} {name} (terrains: {', '.join(species[name].terrains)})" for name, k in counts.items()
    )
    alpha = _alpha_data(scenario.filter.alpha)
    alpha_text = f"{alpha[1]:g} h^3" if alpha[0] == "cubic" else f"{alpha[1]:g} h"
    made_by = f"`{command}`" if command else "terracover.export.export_robotarium"
    description = " ".join(scenario.description.split()) or "(no description)"
    speed = min(scenario.filter.speed_limit, MAX_SPEED)
    paragraphs = [
        f"Generated by terracover {version} ({made_by}). The file is self-contained: it needs "
        "numpy, scipy, shapely (2.0 or newer) and the Robotarium's rps package, not terracover. "
        "To try it: pip install robotarium-python-simulator shapely; python <this file>.",
        f"Scenario: {description}",
        f"Team: {len(scenario.team)} robots: {team}.",
        f"Run: {iterations} iterations of {TIME_STEP} s ({iterations * TIME_STEP:.1f} s on the "
        "Robotarium).",
    ]
    steps = [
        f"reads the poses and takes each robot's look-ahead point ({options.projection_distance} "
        "m ahead of its centre, the single-integrator point of the si-to-uni mapping) as its "
        "position;",
        f"computes the {scenario.simulation.definition!r} mobility-constrained Voronoi cells "
        "with shapely and their density-weighted centroids (Green's theorem, closed form for "
        "Gaussians);",
        "sets u_i = -k_i (q_i - c_i), the paper's coverage controller (eq. 3);",
        f"solves each robot's terrain-barrier QP (the paper's eq. 4, alpha(h) = {alpha_text}, "
        f"speed limit {speed:g} m/s); the barriers keep the look-ahead point {options.margin} m "
        f"inside the terrain (projection distance + body radius {options.body_radius} m + "
        f"buffer {options.buffer} m), so that the whole robot stays on it;",
        "applies the Robotarium's collision and boundary barrier certificate (safety radius "
        f"{options.safety_radius} m between look-ahead points) and re-imposes the terrain rows;",
        "maps to unicycle commands and scales them uniformly to the actuator limits.",
    ]
    wrap = textwrap.TextWrapper(width=96, break_long_words=False, break_on_hyphens=False)
    lines = [f'"""Heterogeneous coverage of {scenario.name!r} on the Robotarium.', ""]
    for text in paragraphs:
        lines += [*wrap.wrap(_docstring(text)), ""]
    lines.append("Every iteration (0.033 s) the script")
    for k, text in enumerate(steps, start=1):
        item = textwrap.TextWrapper(
            width=96, initial_indent=f"{k}. ", subsequent_indent="   ", break_on_hyphens=False
        )
        lines += item.wrap(_docstring(text))
    lines += [
        "",
        "Environment variables: TERRACOVER_HEADLESS=1 runs without a figure and not in real",
        "time; TERRACOVER_FAST=1 draws the figure but skips the real-time wait and the",
        "initialization phase; TERRACOVER_POSES=poses.npy saves the poses seen, an array",
        "(3, N, iterations + 1).",
        "See docs/robotarium.md in terracover for the design and its limits.",
        '"""',
    ]
    return "\n".join(lines) + "\n"


_IMPORTS = """
from __future__ import annotations

import os
import time

import numpy as np
import rps.robotarium as robotarium
import rps.utilities.barrier_certificates as barrier_certificates
import rps.utilities.transformations as transformations
import shapely
from scipy.special import ndtr
"""


def _rule(title: str) -> str:
    return f"\n\n# {'-' * 78} {title}\n"


def _q(text: str) -> str:
    """A double-quoted Python string literal (ASCII, escapes included)."""
    return json.dumps(text)


def _entry(fields: Sequence[tuple[str, str]], indent: str) -> list[str]:
    """A dict literal as Black writes it: on one line if it fits, else one key per line."""
    one = indent + "{" + ", ".join(f"{_q(k)}: {v}" for k, v in fields) + "},"
    if len(one) <= 100:
        return [one]
    return [indent + "{", *(f"{indent}    {_q(k)}: {v}," for k, v in fields), indent + "},"]


def _source(
    scenario: Scenario,
    world: World,
    access: NDArray[np.intp],
    used: list[int],
    infos: dict[int, list[ConstraintInfo]],
    poses: NDArray[np.float64],
    iterations: int,
    options: RobotariumOptions,
    command: str | None,
    version: str,
) -> str:
    blocks = [_header(scenario, iterations, options, command, version), _IMPORTS]

    # Terrain barrier functions, one per constraint of every accessible domain in use.
    functions = [
        _rule("terrain barriers")[1:],  # one blank line after the imports
        "# Each function returns g and its derivatives for one constraint g(x, y) >= 0 of an",
        "# accessible domain (numpy code emitted from terracover's expression trees).",
    ]
    rows: list[str] = []
    index: dict[str, int] = {}
    for d in used:
        for info in infos[d]:
            code = emit_constraint_function(
                info.name, info.constraint.inequality, negate=info.constraint.negate
            )
            functions += ["", "", code.source.rstrip("\n")]
            index[info.name] = len(index)
            rows += [
                "        {",
                f'            "text": {_q(code.text)},',
                f'            "function": {info.name},',
                f'            "curvature": {info.curvature!r},',
                f'            "step_curvature": {info.step_curvature!r},',
                "        },",
            ]
    if not rows:
        functions += ["", "# (none: every robot may go anywhere in the arena)"]
    blocks.append("\n".join(functions) + "\n")

    atoms = sorted({a for d in used for a in world.domains[d].atoms})
    atom_index = {a: k for k, a in enumerate(atoms)}
    domain_index = {d: k for k, d in enumerate(used)}
    density = _density_data(world.density)
    length = float(world.density.length_scale)
    max_edge = min(0.1, 0.2 * length) if math.isfinite(length) else 0.1
    speed = float(min(scenario.filter.speed_limit, MAX_SPEED))
    alpha = _alpha_data(scenario.filter.alpha)
    a = scenario.arena
    lines = [
        _rule("the experiment"),
        "EXPERIMENT = {",
        f'    "scenario": {_q(scenario.name)},',
        f'    "iterations": {iterations},  # {iterations * TIME_STEP:.1f} s',
        f'    "time_step": {TIME_STEP!r},  # s, fixed by the Robotarium',
        f'    "arena": {_literal((a.xmin, a.xmax, a.ymin, a.ymax))},  # xmin, xmax, ymin, ymax (m)',
        f'    "partition": {_q(scenario.simulation.definition)},  # "capable" or "paper" cells',
    ]
    if density["kind"] == "uniform":
        lines.append(f'    "density": {{"kind": "uniform", "value": {density["value"]!r}}},')
    else:
        components = density["components"]
        lines += [
            '    "density": {',
            f'        "kind": {_q(str(density["kind"]))},',
            '        "components": [  # (weight, mean, covariance)',
            *(f"            {_literal(c)}," for c in components),  # type: ignore[attr-defined]
            "        ],",
            "    },",
        ]
    lines += [
        f'    "quadrature": {{"max_edge": {max_edge!r}, "order": 4}},  # Gauss-Legendre, edges',
        f'    "speed_limit": {speed!r},  # m/s',
        f'    "alpha": ({_q(alpha[0])}, {alpha[1]!r}),  # "cubic": c h^3; "linear": gamma h',
        f'    "projection_distance": {options.projection_distance!r},  # m',
        f'    "terrain_margin": {options.margin!r},  # m: projection + body radius + buffer',
        f'    "safety_radius": {options.safety_radius!r},  # m, between look-ahead points',
        f'    "barrier_gain": {float(options.barrier_gain)!r},  # the Robotarium certificate\'s',
        "    # One entry per terrain constraint g >= 0; curvature bounds g's downward curvature.",
        '    "constraints": [',
        *rows,
        "    ],",
        '    # Accessible domains: terrain components (indices into "components") and',
        '    # constraints (indices into "constraints"; none: the whole arena).',
        '    "domains": [',
    ]
    for d in used:
        dom = world.domains[d]
        comps = tuple(atom_index[k] for k in dom.atoms)
        cons = tuple(index[info.name] for info in infos[d])
        fields = [
            ("name", _q(dom.name)),
            ("species", _q(dom.species)),
            ("components", _literal(comps)),
            ("constraints", _literal(cons)),
        ]
        lines += _entry(fields, "        ")
    lines += ["    ],", '    "robots": [  # (species, domain, x (m), y (m), theta (rad), gain)']
    gains = scenario.gains
    for i, robot in enumerate(scenario.team):
        x, y, theta = (round(float(v), 9) for v in poses[:, i])
        lines.append(
            f"        ({_q(robot.species)}, {domain_index[int(access[i])]}, {x!r}, {y!r}, "
            f"{theta!r}, {float(gains[i])!r}),"
        )
    lines += [
        "    ],",
        '    # "components" (the terrain polygons) are added at the end of this file.',
        "}",
    ]
    blocks.append("\n".join(lines) + "\n")
    blocks.append(_rule("the controller") + "\n" + _runtime_source())

    simplified = _simplified(world, options.geometry_tolerance)
    polygons = [
        _rule("terrain"),
        f"# Terrain components (WKT), within {options.geometry_tolerance:g} m of terracover's "
        "polygons.",
    ]
    entries = []
    for k in atoms:
        atom = world.atoms[k]
        name = identifier("terrain", atom.name).upper()
        polygons.append(_wkt_literal(name, simplified[k]).rstrip("\n"))
        entries.append(f"    ({_q(atom.name)}, {_q(atom.terrain)}, {name}),")
    polygons += [
        "",
        'EXPERIMENT["components"] = [  # (name, terrain, WKT)',
        *entries,
        "]",
    ]
    blocks.append("\n".join(polygons) + "\n")
    blocks.append('\n\nif __name__ == "__main__":\n    main(EXPERIMENT)\n')
    return "".join(blocks)


# ------------------------------------------------------------------------------ the API


def export_robotarium(
    scenario: Scenario,
    *,
    steps: int | None = None,
    options: RobotariumOptions | None = None,
    command: str | None = None,
) -> RobotariumExport:
    """Build the Robotarium script of a scenario.

    Parameters
    ----------
    scenario : Scenario
        With its team (replace it first with :meth:`Scenario.with_team` for a team file).
    steps : int, optional
        Iterations to run; the scenario's ``simulation.steps`` by default.
    options : RobotariumOptions, optional
    command : str, optional
        The command line, named in the script's header.

    Raises
    ------
    ScenarioError
        Too many robots or iterations for the Robotarium, an arena larger than the testbed, a
        robot's accessible domain without closed form, an unsupported density or alpha, or a
        start pose that puts a body off its terrain, outside the arena or on another robot.
    ArgumentError
        ``scenario`` not a :class:`Scenario`, ``steps`` not an integer >= 1, ``options`` not
        :class:`RobotariumOptions`, or ``command`` not a string.
    """
    from terracover import __version__

    _check_arguments(scenario, steps, options, command)
    options = options or RobotariumOptions()
    iterations = int(scenario.simulation.steps if steps is None else steps)
    warnings = check_limits(scenario, iterations, options)
    world = scenario.world
    access = scenario.locate_team()
    used = sorted({int(d) for d in access})
    check_closed_form(world, access, scenario)
    _density_data(world.density)
    _alpha_data(scenario.filter.alpha)
    infos: dict[int, list[ConstraintInfo]] = {}
    for d in used:
        domain = world.domains[d]
        infos[d] = [
            constraint_info(
                identifier(domain.species, domain.name, str(k)), c, world, options.margin, warnings
            )
            for k, c in enumerate(domain.constraints or ())
        ]
    theta = start_headings(scenario, world, access, infos, options)
    poses = np.vstack([scenario.positions.T, theta[None, :]])
    warnings += check_start(scenario, poses, options)
    source = _source(
        scenario, world, access, used, infos, poses, iterations, options, command, __version__
    )
    return RobotariumExport(
        source=source,
        scenario=scenario.name,
        iterations=iterations,
        start_poses=poses,
        margin=options.margin,
        warnings=tuple(dict.fromkeys(warnings)),
    )


def _check_arguments(scenario: object, steps: object, options: object, command: object) -> None:
    if not isinstance(scenario, Scenario):
        raise ArgumentError(f"scenario must be a Scenario, got {type(scenario).__name__}")
    if steps is not None and (isinstance(steps, bool) or not isinstance(steps, int) or steps < 1):
        raise ArgumentError(f"the experiment needs at least 1 iteration, got {steps!r}")
    if options is not None and not isinstance(options, RobotariumOptions):
        raise ArgumentError(f"options must be RobotariumOptions, got {type(options).__name__}")
    if command is not None and not isinstance(command, str):
        raise ArgumentError(f"command must be a string, got {command!r}")


def write_robotarium(
    scenario: Scenario,
    path: str | Path,
    *,
    steps: int | None = None,
    force: bool = False,
    options: RobotariumOptions | None = None,
    command: str | None = None,
) -> RobotariumExport:
    """Export (see :func:`export_robotarium`) and write the script to ``path``.

    Raises
    ------
    OutputError
        ``path`` exists and ``force`` is false, is a folder, or cannot be written.
    ScenarioError, ArgumentError
        As :func:`export_robotarium`; nothing is written then.
    """
    from terracover.io.output import write_text_atomic

    if not isinstance(path, str | Path):
        raise ArgumentError(f"path must be a str or Path, got {path!r}")
    target = Path(path)
    if target.is_dir():
        raise OutputError(f"{target}: is a folder; name the script file, e.g. {target / 'main.py'}")
    if target.exists() and not force:
        raise OutputError(f"{target}: exists; choose another -o or add --force")
    result = export_robotarium(scenario, steps=steps, options=options, command=command)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(target, result.source)
    except OutputError:
        raise
    except OSError as exc:
        raise OutputError(f"{target}: cannot write: {exc.strerror or exc}") from None
    return result
