"""terracover side by side with coverage-control 1.3.1 on the same Lloyd step.

coverage-control (PyPI ``coverage-control``; C++ core, Python bindings; GPL-3.0) computes Lloyd
steps -- the Voronoi cells of a homogeneous team on a raster of the density, and their centroids
-- in a world ``[0, L]^2`` (its default map: 1024 x 1024 cells of 1 unit). Both run the same
work here: one terrain (the whole arena), one species, the density of ``paper-exp2``
(``N(0, 0.3 I)``), the same robot positions (uniform, fixed seed), one Lloyd step per timing.
terracover's world is the square ``[-1.6, 1.6]^2`` m, mapped onto coverage-control's by
``x_cc = (x + 1.6) * L / 3.2`` (so its Gaussian has mean ``L / 2`` and sigma
``sqrt(0.3) * L / 3.2``, not truncated); centroids are mapped back to metres.

It prints each one's median time per step, the ratio, and each one's largest centroid error
against a converged reference (terracover's ``exact`` backend with 8-point Gauss-Legendre on
2 cm sub-edges; the arena is a box, so that is exact to rounding). terracover runs here,
coverage-control in its own virtual environment (``--venv``, made and filled on first use:
``pip install --no-deps coverage-control==1.3.1 numpy``; its GPL code is never a dependency of
terracover nor imported by it) as a subprocess, in the same invocation, one after the other.

Run: ``python -m benchmarks.peer [--sizes 32 128 512] [--repeats 20] [--threads 1]``
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
import venv
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from terracover.partition import make_partitioner
from terracover.scenario.load import scenario_from_text
from terracover.world.world import World

PEER = "coverage-control==1.3.1"
HERE = Path(__file__).resolve().parent
DEFAULT_VENV = HERE / ".peer-venv"
SIZES = (32, 128, 512)
HALF = 1.6  # terracover's arena is [-HALF, HALF]^2 m
COVARIANCE = 0.3  # paper-exp2's density, N(0, 0.3 I)

WORLD = f"""\
name: peer-square
description: One terrain, one species, paper-exp2's density, on a square arena.
arena: {{xmin: {-HALF}, xmax: {HALF}, ymin: {-HALF}, ymax: {HALF}}}
terrains:
  - name: ground
    rest: true
species:
  robot: {{terrains: [ground]}}
density:
  kind: gaussian
  mean: [0.0, 0.0]
  covariance: [[{COVARIANCE}, 0.0], [0.0, {COVARIANCE}]]
team:
  - {{species: robot, position: [0.0, 0.0]}}
"""

COLUMNS = (
    "n",
    "terracover_ms",
    "peer_ms",
    "ratio",
    "terracover_err_m",
    "peer_err_m",
)


def square_world() -> World:
    return scenario_from_text(WORLD, "benchmarks/peer.py").world


def team(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-HALF, HALF, size=(n, 2))


def terracover_side(
    world: World, positions: np.ndarray, repeats: int, warmup: int, backend: str = "exact"
) -> tuple[float, np.ndarray]:
    """Median time (s) of one partition of ``positions`` and its centroids."""
    access = world.locate(["robot"] * len(positions), positions)
    options: dict[str, Any] = {"shape": (1024, 1024)} if backend == "grid" else {}
    part_fn = make_partitioner(world, backend, "capable", **options)
    times = []
    part = None
    for i in range(warmup + repeats):
        t0 = time.perf_counter()
        part = part_fn(positions, access)
        if i >= warmup:
            times.append(time.perf_counter() - t0)
    assert part is not None
    return float(np.median(times)), part.centroid


def reference(world: World, positions: np.ndarray) -> np.ndarray:
    access = world.locate(["robot"] * len(positions), positions)
    return make_partitioner(world, "exact", "capable", order=8, max_edge=0.02)(
        positions, access
    ).centroid


def ensure_peer(path: Path) -> Path:
    """The peer venv's python, creating and filling the venv if needed."""
    python = path / "bin" / "python"
    probe = [
        str(python),
        "-c",
        "import importlib.util as u; assert u.find_spec('coverage_control')",
    ]
    if python.exists() and subprocess.run(probe, capture_output=True).returncode == 0:
        return python
    print(
        f"creating the peer's own venv at {path} ({PEER}, --no-deps, plus numpy)", file=sys.stderr
    )
    venv.create(path, with_pip=True, clear=python.exists())
    pip = [str(python), "-m", "pip", "install", "-q", "--disable-pip-version-check"]
    subprocess.run([*pip, "--no-deps", PEER], check=True)
    subprocess.run([*pip, "numpy"], check=True)
    subprocess.run(probe, check=True)
    return python


def peer_side(
    python: Path, positions: np.ndarray, repeats: int, warmup: int, map_size: int, threads: int
) -> tuple[float, np.ndarray]:
    """Median time (s) of coverage-control's Lloyd step and its centroids (in metres)."""
    scale = map_size / (2 * HALF)
    job = {
        "positions": ((positions + HALF) * scale).tolist(),
        "mean": [map_size / 2, map_size / 2],
        "sigma": [float(np.sqrt(COVARIANCE) * scale)] * 2,
        "truncation": 50.0,
        "map_size": map_size,
        "repeats": repeats,
        "warmup": warmup,
    }
    env = dict(os.environ)
    if threads > 0:
        env["OMP_NUM_THREADS"] = str(threads)
    done = subprocess.run(
        [str(python), str(HERE / "_peer_worker.py")],
        input=json.dumps(job),
        capture_output=True,
        text=True,
        check=True,
        env=env,
    )
    out = json.loads(done.stdout.strip().splitlines()[-1])
    sites = np.asarray(out["sites"]) / scale - HALF
    if not np.allclose(sites, positions, atol=1e-9):
        raise RuntimeError("coverage-control reordered or moved the robots")
    return float(np.median(out["times"])), np.asarray(out["centroids"]) / scale - HALF


def run(
    sizes: Sequence[int],
    repeats: int,
    warmup: int,
    seed: int,
    python: Path | None,
    map_size: int = 1024,
    threads: int = 1,
) -> list[dict[str, Any]]:
    """Rows of the comparison; without ``python`` (no peer venv), terracover's half only."""
    world = square_world()
    rows = []
    for n in sizes:
        p = team(n, seed)
        ref = reference(world, p)
        t_ours, c_ours = terracover_side(world, p, repeats, warmup)
        t_grid, c_grid = terracover_side(world, p, repeats, warmup, backend="grid")
        row: dict[str, Any] = {
            "n": n,
            "terracover_ms": t_ours * 1e3,
            "terracover_err_m": float(np.linalg.norm(c_ours - ref, axis=1).max()),
            "terracover_grid_ms": t_grid * 1e3,
            "terracover_grid_err_m": float(np.linalg.norm(c_grid - ref, axis=1).max()),
            "peer_ms": float("nan"),
            "peer_err_m": float("nan"),
            "ratio": float("nan"),
        }
        if python is not None:
            t_peer, c_peer = peer_side(python, p, repeats, warmup, map_size, threads)
            row["peer_ms"] = t_peer * 1e3
            row["peer_err_m"] = float(np.linalg.norm(c_peer - ref, axis=1).max())
            row["ratio"] = t_peer / t_ours
        rows.append(row)
    return rows


def table(rows: Sequence[dict[str, Any]]) -> str:
    head = [
        "N",
        "terracover exact (ms)",
        "coverage-control (ms)",
        "speed-up",
        "terracover centroid error (m)",
        "coverage-control centroid error (m)",
        "terracover grid 1024^2 (ms)",
        "its error (m)",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        lines.append(
            f"| {r['n']} | {r['terracover_ms']:.2f} | {r['peer_ms']:.1f} | {r['ratio']:.0f}x | "
            f"{r['terracover_err_m']:.1e} | {r['peer_err_m']:.1e} | "
            f"{r['terracover_grid_ms']:.1f} | {r['terracover_grid_err_m']:.1e} |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """Run the comparison, print its table, return its rows."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--warmup", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--map-size", type=int, default=1024, help="coverage-control's map cells")
    ap.add_argument(
        "--threads", type=int, default=1, help="OMP_NUM_THREADS for the peer (0: its default)"
    )
    ap.add_argument("--venv", type=Path, default=DEFAULT_VENV, help="the peer's own venv")
    ap.add_argument("--no-peer", action="store_true", help="terracover's half only")
    ap.add_argument("--json", help="also write the rows to this file")
    args = ap.parse_args(argv)
    python = None if args.no_peer else ensure_peer(args.venv)
    rows = run(
        args.sizes, args.repeats, args.warmup, args.seed, python, args.map_size, args.threads
    )
    threads = "its default" if args.threads <= 0 else str(args.threads)
    print(
        f"Lloyd step, one terrain and species, N(0, 0.3 I) on [-1.6, 1.6]^2 m; median of "
        f"{args.repeats}; coverage-control on its {args.map_size}^2 map, OMP threads {threads}"
    )
    print(table(rows))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(rows, fh, indent=1)
    return rows


if __name__ == "__main__":
    main()
