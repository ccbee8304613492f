"""Time the full control step on ``paper-exp2`` and its parts, and check its accuracy.

One control step is what :func:`terracover.simulate` does per sample for the driving partition:
the partition (cells, masses, centroids, cost), the coverage input ``u_hat = -k (p - c)``, the
safety filter (one QP per robot) and one Euler step of the single integrators. Teams are half
rabbits (split over the two ground regions) and half turtles (anywhere), drawn uniformly at least
``--margin`` inside their accessible domains with a fixed seed; the step runs in closed loop from
there. For every backend and team size it prints the median time per step and per part over
``--repeats`` steps (after ``--warmup`` untimed ones, which fill the partitioner's caches), the
90th percentile of the step, the peak memory, the log-log slope of the step time against ``n``,
and the accuracy at the timed settings: the largest distance between a robot's centroid and the
one of a converged reference (the ``exact`` backend on the world traced 200x more finely,
8-point Gauss-Legendre on 5 cm sub-edges), at the team's start.

Each (backend, n) runs in a fresh process by default, so that its peak resident memory is its
own (``--no-isolate`` runs everything here; the peak is then the process's so far).

Every row is run ``--rounds`` times (default 3), the rounds going over all rows in turn; the
table gives the median of the rounds' medians and the range of the step medians over them (the
machine is shared, and a slow spell moves a median by half).

Run: ``python -m benchmarks.step [--sizes 10 100 1000 10000] [--backends exact grid]
[--repeats 30] [--rounds 3] [--seed 0] [--json out.json]``
"""

from __future__ import annotations

import argparse
import cProfile
import json
import math
import os
import platform
import pstats
import resource
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray

from terracover.control.coverage import coverage_input
from terracover.control.filter import SafetyFilter
from terracover.dynamics import SingleIntegrator
from terracover.partition import Partition, Partitioner, make_partitioner
from terracover.scenario import RobotSpec, Scenario
from terracover.scenario.load import load_scenario
from terracover.world.world import World, build_world

SCENARIO = "paper-exp2"
SIZES = (10, 100, 1000, 10000)
BACKENDS = ("exact", "grid")
GRID_SHAPE = (800, 500)
#: The converged reference: world traced to 1e-8 m (default 2e-6), boundary quadrature of
#: 8 Gauss-Legendre points on sub-edges of at most 5 cm (default 4 on 10 cm).
REFERENCE_TOLERANCE = 1e-8
REFERENCE_RESOLUTION = 800
REFERENCE_OPTIONS: dict[str, Any] = {"order": 8, "max_edge": 0.05}

#: The table's columns, in order (``tests/test_benchmarks.py`` checks them).
COLUMNS = (
    "backend",
    "n",
    "step_ms",
    "step_cpu_ms",
    "partition_ms",
    "partition_cpu_ms",
    "filter_ms",
    "filter_cpu_ms",
    "other_ms",
    "p90_ms",
    "peak_rss_mb",
    "centroid_err_m",
    "rounds",
    "step_min_ms",
    "step_max_ms",
)


# ------------------------------------------------------------------------------- teams


def random_team(
    world: World, n: int, rng: np.random.Generator, margin: float = 1e-3
) -> tuple[list[str], NDArray[np.float64]]:
    """``n`` robots: the first half rabbits (alternating between the rabbit domains), the rest
    turtles, each uniform in its accessible domain shrunk by ``margin`` (so that every start is
    valid for the world, its finely traced reference and the safety filter)."""
    rabbit = [d for d in world.domains if d.species == "rabbit"]
    turtle = [d for d in world.domains if d.species == "turtle"]
    n_rabbit = n // 2
    wanted = [rabbit[k % len(rabbit)] for k in range(n_rabbit)]
    wanted += [turtle[k % len(turtle)] for k in range(n - n_rabbit)]
    positions = np.empty((n, 2))
    for dom in {d.index: d for d in wanted}.values():
        rows = [i for i, d in enumerate(wanted) if d.index == dom.index]
        region = shapely.buffer(dom.geometry, -margin)
        shapely.prepare(region)
        xmin, ymin, xmax, ymax = region.bounds
        got = np.empty((0, 2))
        while len(got) < len(rows):
            q = rng.uniform([xmin, ymin], [xmax, ymax], size=(2 * len(rows) + 16, 2))
            got = np.vstack([got, q[shapely.contains_xy(region, q[:, 0], q[:, 1])]])
        positions[rows] = got[: len(rows)]
    return [d.species for d in wanted], positions


def team_scenario(n: int, seed: int = 0, name: str = "paper-exp2") -> Scenario:
    """The built-in scenario ``name`` with a :func:`random_team` of ``n`` robots."""
    base = load_scenario(name)
    species, start = random_team(base.world, n, np.random.default_rng(seed))
    return base.with_team(
        [RobotSpec(s, (x, y)) for s, (x, y) in zip(species, start.tolist(), strict=True)]
    )


# ------------------------------------------------------------------------------- one run


@dataclass
class _Step:
    """Wall-clock and CPU seconds of one step's parts."""

    partition: float
    coverage: float
    filter: float
    integrate: float
    partition_cpu: float
    filter_cpu: float
    total_cpu: float

    @property
    def total(self) -> float:
        return self.partition + self.coverage + self.filter + self.integrate


def _median_ms(values: Sequence[float]) -> float:
    return float(np.median(values)) * 1e3


def reference_partition(
    scenario: Scenario, species: Sequence[str], positions: NDArray[np.float64]
) -> Partition:
    """The converged reference partition of a team (see the module docstring)."""
    world = build_world(
        scenario.terrains,
        scenario.species,
        scenario.density,
        scenario.arena,
        tolerance=REFERENCE_TOLERANCE,
        resolution=REFERENCE_RESOLUTION,
    )
    access = world.locate(species, positions)
    return make_partitioner(world, "exact", "capable", **REFERENCE_OPTIONS)(positions, access)


def run_one(
    backend: str,
    n: int,
    *,
    repeats: int,
    warmup: int,
    seed: int,
    grid_shape: tuple[int, int] = GRID_SHAPE,
    reference: bool = True,
    profile: int = 0,
) -> dict[str, Any]:
    """Time ``repeats`` closed-loop steps of a random team of ``n``; one row of the table.

    ``profile > 0``: also print the ``profile`` functions with the most own time in the timed
    steps (cProfile; the timings of such a run are inflated by the profiler)."""
    scenario = load_scenario(SCENARIO)
    world = scenario.world
    rng = np.random.default_rng(seed)
    species, start = random_team(world, n, rng)
    access = world.locate(species, start)
    dt = scenario.simulation.dt
    options: dict[str, Any] = {"shape": grid_shape} if backend == "grid" else {}
    partitioner: Partitioner = make_partitioner(world, backend, "capable", **options)
    safety = SafetyFilter(world, access, scenario.filter, dt)
    safety.check_start(start, species)
    gain = np.full(n, float(scenario.gains[0]) if len(scenario.gains) else 1.0)
    dynamics = SingleIntegrator()

    first = partitioner(start, access)
    p = start.copy()
    steps: list[_Step] = []
    wall, cpu = time.perf_counter, time.process_time
    profiler = cProfile.Profile() if profile else None
    for i in range(warmup + repeats):
        if profiler is not None and i == warmup:
            profiler.enable()
        c0, t0 = cpu(), wall()
        part = partitioner(p, access)
        c1, t1 = cpu(), wall()
        u_hat = coverage_input(part, gain)
        t2, c2 = wall(), cpu()
        out = safety(p, u_hat)
        c3, t3 = cpu(), wall()
        p = dynamics.step(p, out.u, dt)
        t4, c4 = wall(), cpu()
        if i >= warmup:
            steps.append(_Step(t1 - t0, t2 - t1, t3 - t2, t4 - t3, c1 - c0, c3 - c2, c4 - c0))
    if profiler is not None:
        profiler.disable()
        print(f"profile of {repeats} steps, {backend} n={n} (own time first):")
        pstats.Stats(profiler, stream=sys.stdout).sort_stats("tottime").print_stats(profile)
    peak_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # kB on Linux

    row: dict[str, Any] = {
        "backend": backend,
        "n": n,
        "step_ms": _median_ms([s.total for s in steps]),
        "step_cpu_ms": _median_ms([s.total_cpu for s in steps]),
        "partition_ms": _median_ms([s.partition for s in steps]),
        "partition_cpu_ms": _median_ms([s.partition_cpu for s in steps]),
        "filter_ms": _median_ms([s.filter for s in steps]),
        "filter_cpu_ms": _median_ms([s.filter_cpu for s in steps]),
        "other_ms": _median_ms([s.coverage + s.integrate for s in steps]),
        "p90_ms": float(np.percentile([s.total for s in steps], 90)) * 1e3,
        "peak_rss_mb": peak_rss,
        "centroid_err_m": math.nan,
        "rounds": 1,
        "step_min_ms": math.nan,
        "step_max_ms": math.nan,
    }
    row["step_min_ms"] = row["step_max_ms"] = row["step_ms"]
    if reference:
        ref = reference_partition(scenario, species, start)
        row["centroid_err_m"] = float(np.linalg.norm(first.centroid - ref.centroid, axis=1).max())
    return row


# ------------------------------------------------------------------------------- report


def combine(runs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """One row from several runs of the same (backend, n): medians of their medians, the
    range of their step medians, the largest peak memory, the first run's accuracy."""
    first = runs[0]
    row = dict(first)
    for key in COLUMNS:
        if key.endswith("_ms") and key not in ("step_min_ms", "step_max_ms"):
            row[key] = float(np.median([r[key] for r in runs]))
    row["peak_rss_mb"] = max(r["peak_rss_mb"] for r in runs)
    row["rounds"] = len(runs)
    row["step_min_ms"] = min(r["step_ms"] for r in runs)
    row["step_max_ms"] = max(r["step_ms"] for r in runs)
    return row


def slopes(rows: Sequence[dict[str, Any]]) -> dict[str, float]:
    """Least-squares slope of ``log(step time)`` against ``log(n)`` per backend."""
    out = {}
    for backend in dict.fromkeys(r["backend"] for r in rows):
        mine = [r for r in rows if r["backend"] == backend]
        if len(mine) >= 2:
            x = np.log([r["n"] for r in mine])
            y = np.log([r["step_ms"] for r in mine])
            out[backend] = float(np.polyfit(x, y, 1)[0])
    return out


def table(rows: Sequence[dict[str, Any]]) -> str:
    head = [
        "backend",
        "n",
        "step (ms) wall (CPU)",
        "partition",
        "filter",
        "other",
        "p90 step",
        "peak RSS (MB)",
        "centroid error (m)",
        "step over rounds",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        lines.append(
            f"| {r['backend']} | {r['n']:,} | {r['step_ms']:.1f} ({r['step_cpu_ms']:.1f}) | "
            f"{r['partition_ms']:.1f} ({r['partition_cpu_ms']:.1f}) | "
            f"{r['filter_ms']:.2f} ({r['filter_cpu_ms']:.2f}) | {r['other_ms']:.2f} | "
            f"{r['p90_ms']:.1f} | {r['peak_rss_mb']:.0f} | {r['centroid_err_m']:.1e} | "
            f"{r['step_min_ms']:.1f}-{r['step_max_ms']:.1f} ({r['rounds']}) |"
        )
    return "\n".join(lines)


def machine() -> str:
    import scipy

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (
        f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"numpy {np.__version__}, scipy {scipy.__version__}, shapely {shapely.__version__} "
        f"(GEOS {shapely.geos_version_string}); load average at start {load:.2f}"
    )


def _child(args: argparse.Namespace, backend: str, n: int, reference: bool) -> dict[str, Any]:
    cmd = [
        sys.executable,
        "-m",
        "benchmarks.step",
        "--child",
        "--backends",
        backend,
        "--sizes",
        str(n),
        "--repeats",
        str(args.repeats),
        "--warmup",
        str(args.warmup),
        "--seed",
        str(args.seed),
        "--grid",
        f"{args.grid[0]}x{args.grid[1]}",
    ]
    if not reference:
        cmd.append("--no-reference")
    done = subprocess.run(cmd, check=True, capture_output=True, text=True, env=os.environ.copy())
    return dict(json.loads(done.stdout.strip().splitlines()[-1]))


def _shape(text: str) -> tuple[int, int]:
    nx, ny = text.lower().split("x")
    return int(nx), int(ny)


def main(argv: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """Run the benchmark, print its table, return its rows (one dict per backend and size)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    ap.add_argument("--backends", nargs="+", default=list(BACKENDS), choices=BACKENDS)
    ap.add_argument("--repeats", type=int, default=30, help="timed steps per run (default 30)")
    ap.add_argument("--warmup", type=int, default=3, help="untimed steps first (default 3)")
    ap.add_argument(
        "--rounds",
        type=int,
        default=3,
        help="runs of every row, taken in turn; the table gives their median (default 3)",
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--grid", type=_shape, default=GRID_SHAPE, help="grid raster, e.g. 800x500")
    ap.add_argument("--no-isolate", action="store_true", help="run every size in this process")
    ap.add_argument("--no-reference", action="store_true", help="skip the accuracy check")
    ap.add_argument("--json", help="also write the rows to this file")
    ap.add_argument(
        "--profile",
        type=int,
        default=0,
        metavar="K",
        help="print the K functions with the most own time per row (cProfile; implies "
        "--no-isolate and one round; timings then include the profiler's overhead)",
    )
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.rounds < 1 or args.repeats < 1:
        ap.error("--rounds and --repeats must be at least 1")
    if args.profile < 0:
        ap.error("--profile must be a non-negative number of functions")
    if args.profile:
        args.no_isolate, args.rounds = True, 1

    if args.child:
        row = run_one(
            args.backends[0],
            args.sizes[0],
            repeats=args.repeats,
            warmup=args.warmup,
            seed=args.seed,
            grid_shape=args.grid,
            reference=not args.no_reference,
        )
        print(json.dumps(row))
        return [row]

    print(f"terracover control step on {SCENARIO}: {machine()}")
    print(
        f"median over {args.repeats} closed-loop steps (after {args.warmup} untimed), seed "
        f"{args.seed}; grid {args.grid[0]}x{args.grid[1]}; "
        f"{'one process per run' if not args.no_isolate else 'one process'}; median of "
        f"{args.rounds} round(s), each over all rows in turn"
    )
    # Rounds go over all rows in turn, so that a slow spell of the (shared) machine spreads
    # over the rows instead of spoiling one; accuracy is checked in the first round only.
    keys = list(dict.fromkeys((backend, n) for backend in args.backends for n in args.sizes))
    runs: dict[tuple[str, int], list[dict[str, Any]]] = {k: [] for k in keys}
    for r in range(args.rounds):
        for backend, n in keys:
            reference = r == 0 and not args.no_reference
            if args.no_isolate:
                row = run_one(
                    backend,
                    n,
                    repeats=args.repeats,
                    warmup=args.warmup,
                    seed=args.seed,
                    grid_shape=args.grid,
                    reference=reference,
                    profile=args.profile,
                )
            else:
                row = _child(args, backend, n, reference)
            runs[(backend, n)].append(row)
            print(
                f"  round {r + 1}: {backend} n={n}: {row['step_ms']:.1f} ms",
                file=sys.stderr,
                flush=True,
            )
    rows = [combine(runs[k]) for k in keys]
    print(table(rows))
    for backend, s in slopes(rows).items():
        cpu_slope = slopes([{**r, "step_ms": r["step_cpu_ms"]} for r in rows])[backend]
        print(
            f"log-log slope of step time against n ({backend}): {s:.2f} (CPU time {cpu_slope:.2f})"
        )
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(rows, fh, indent=1)
    return rows


if __name__ == "__main__":
    main()
