"""Time one partition step on ``paper-exp2``'s team for each kind of density.

The densities: a three-Gaussian ``mixture`` (closed form, compiled kernels); a ``raster`` of
``--pixels`` (default 64 x 40) sampled from that mixture at the pixel centres
(:class:`~terracover.world.raster_density.RasterDensity`, integrated exactly); and the same
pixels as a ``bilinear`` heat map wrapped in a :class:`~terracover.world.density.CallableDensity`
(scipy's ``RegularGridInterpolator``), once with the adaptive quadrature at its default
tolerance and once with the old fixed rule (``tolerance = 0``). Each is partitioned by the
``capable`` cells on both backends (the grid at its default 400 x 250) along the same walk of
the team (2 mm normal steps from the scenario's start, fixed seed), after one untimed step;
the table gives the median, minimum and maximum over ``--repeats`` steps (``--slow-repeats``
for the callable densities, which are slow on ``exact``) and the ratio of each median to the
mixture's on the same backend.

Run: ``python -m benchmarks.density [--repeats 30] [--slow-repeats 3] [--pixels 64 40]``
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from terracover.partition import make_partitioner
from terracover.scenario.load import load_scenario
from terracover.world.arena import Arena
from terracover.world.density import CallableDensity, Density, Gaussian, GaussianMixture
from terracover.world.raster_density import RasterDensity

SCENARIO = "paper-exp2"
BACKENDS = ("exact", "grid")
MIXTURE = GaussianMixture(
    [1.0, 0.5, 0.8],
    (
        Gaussian([0.0, 0.0], [[0.3, 0.0], [0.0, 0.3]]),
        Gaussian([-1.0, 0.5], [[0.1, 0.0], [0.0, 0.05]]),
        Gaussian([1.0, -0.5], [[0.05, 0.01], [0.01, 0.1]]),
    ),
)
#: The table's columns (``tests/test_benchmarks.py`` checks them).
COLUMNS = ("density", "backend", "median_ms", "min_ms", "max_ms", "ratio", "steps")


def densities(arena: Arena, pixels: tuple[int, int]) -> dict[str, Density]:
    """The densities compared, by name: the mixture, its raster and bilinear heat maps."""
    nx, ny = pixels
    xs = arena.xmin + (np.arange(nx) + 0.5) * arena.width / nx
    ys = arena.ymax - (np.arange(ny) + 0.5) * arena.height / ny  # row 0 at the top
    X, Y = np.meshgrid(xs, ys)
    values = MIXTURE(np.column_stack([X.ravel(), Y.ravel()])).reshape(ny, nx)
    interp = RegularGridInterpolator(
        (ys[::-1], xs), values[::-1], bounds_error=False, fill_value=None
    )

    def bilinear(q: np.ndarray) -> np.ndarray:
        return np.maximum(interp(q[:, ::-1]), 0.0)

    return {
        "mixture": MIXTURE,
        "raster": RasterDensity(values, arena),
        "bilinear (adaptive)": CallableDensity(bilinear, name="bilinear"),
        "bilinear (fixed rule)": CallableDensity(bilinear, name="bilinear", tolerance=0.0),
    }


def time_steps(density: Density, backend: str, steps: int, seed: int) -> list[float]:
    """Wall times (ms) of ``steps`` partitions along the team's walk, after an untimed one."""
    scenario = load_scenario(SCENARIO)
    world = dataclasses.replace(scenario, density=density).world
    species = [r.species for r in scenario.team]
    start = np.array([r.position for r in scenario.team])
    access = world.locate(species, start)
    partitioner = make_partitioner(world, backend, "capable")
    partitioner(start, access)
    rng = np.random.default_rng(seed)
    p = start.copy()
    out = []
    for _ in range(steps):
        p = p + rng.normal(0.0, 0.002, p.shape)
        t = time.perf_counter()
        partitioner(p, access)
        out.append(1e3 * (time.perf_counter() - t))
    return out


def main(argv: Sequence[str] | None = None) -> list[dict[str, Any]]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--slow-repeats", type=int, default=3)
    ap.add_argument("--pixels", type=int, nargs=2, default=(64, 40), metavar=("NX", "NY"))
    ap.add_argument("--backends", nargs="+", default=list(BACKENDS), choices=BACKENDS)
    ap.add_argument("--only", nargs="+", help="density names to run (default: all)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    load = os.getloadavg()[0]
    arena = load_scenario(SCENARIO).arena
    table = densities(arena, (args.pixels[0], args.pixels[1]))
    names = args.only or list(table)
    rows: list[dict[str, Any]] = []
    for backend in args.backends:
        base = None
        for name in names:
            slow = isinstance(table[name], CallableDensity)
            steps = args.slow_repeats if slow else args.repeats
            ms = time_steps(table[name], backend, steps, args.seed)
            median = float(np.median(ms))
            if name == "mixture":
                base = median
            ratio = median / base if base else float("nan")
            rows.append(
                dict(
                    zip(
                        COLUMNS,
                        (name, backend, median, min(ms), max(ms), ratio, steps),
                        strict=True,
                    )
                )
            )
    print(
        f"{SCENARIO}, {len(load_scenario(SCENARIO).team)} robots, capable cells; raster "
        f"{args.pixels[0]} x {args.pixels[1]}; load average {load:.2f} at the start, "
        f"{os.getloadavg()[0]:.2f} at the end"
    )
    print("| density | backend | step median (ms) | min-max (ms) | / mixture | steps |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['density']} | {r['backend']} | {r['median_ms']:.2f} | "
            f"{r['min_ms']:.2f}-{r['max_ms']:.2f} | {r['ratio']:.2f} | {r['steps']} |"
        )
    return rows


if __name__ == "__main__":
    main()
