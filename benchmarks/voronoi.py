"""Time one Voronoi diagram: built anew with Qhull, or carried over from the last step.

For each size, ``n`` sites uniform in the unit square move by a random step of ``--motion``
times their mean spacing per step (robots of paper-exp2 move ~8% of their spacing at 1,000
robots); the diagram is made ``--repeats`` times each way and the medians are printed: Qhull's
triangulation alone, a whole new diagram
(:func:`terracover.partition.voronoi.voronoi_rings`), and the diagram carried over by
:class:`terracover.partition.kinetic.Triangulations` (edge flips), with the share of steps it
carried over. ``TERRACOVER_COMPILED=0`` times the numpy path.

Run: ``python -m benchmarks.voronoi [--sizes 100 500 5000] [--repeats 30] [--motion 0.05]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from terracover.partition import compiled
from terracover.partition.kinetic import Triangulations
from terracover.partition.voronoi import delaunay, guard_sites, voronoi_rings

BOX = (0.0, 0.0, 1.0, 1.0)


def _ms(f: Any, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def measure(n: int, repeats: int, motion: float, seed: int = 0) -> dict[str, Any]:
    """Medians (ms) for ``n`` sites: Qhull, a new diagram, a carried-over one."""
    rng = np.random.default_rng(seed)
    p = rng.uniform(0.05, 0.95, (n, 2))
    spacing = 1.0 / np.sqrt(n)
    warm = Triangulations()  # loads the compiled kernels before anything is timed
    warm.rings("k", np.arange(n), p, BOX)
    warm.rings("k", np.arange(n), p + 1e-4 * spacing, BOX)
    qhull = _ms(lambda: delaunay(p, BOX), repeats)
    new = _ms(lambda: voronoi_rings(p, BOX), repeats)
    kept = Triangulations()
    ids = np.arange(n)
    kept.rings("k", ids, p, BOX)
    carried = []
    for _ in range(repeats):
        p = np.clip(p + rng.normal(0.0, motion * spacing, p.shape), 0.01, 0.99)
        t0 = time.perf_counter()
        kept.rings("k", ids, p, BOX)
        carried.append(time.perf_counter() - t0)
    assert np.array_equal(guard_sites(p, BOX)[0], [-2.0, -2.0])
    return {
        "n": n,
        "qhull_ms": qhull,
        "new_ms": new,
        "carried_ms": 1e3 * statistics.median(carried),
        "carried_share": kept.reused / repeats,
    }


def main(argv: Sequence[str] | None = None) -> list[dict[str, Any]]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 500, 5000])
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--motion", type=float, default=0.05, help="step / mean spacing")
    args = ap.parse_args(argv)
    print(f"compiled kernels: {compiled.ENABLED}; load average {os.getloadavg()[0]:.2f}")
    print("| sites | Qhull (ms) | new diagram (ms) | carried over (ms) | carried over |")
    print("|---:|---:|---:|---:|---:|")
    rows = []
    for n in args.sizes:
        r = measure(n, args.repeats, args.motion)
        rows.append(r)
        print(
            f"| {n} | {r['qhull_ms']:.2f} | {r['new_ms']:.2f} | {r['carried_ms']:.2f} "
            f"| {100 * r['carried_share']:.0f}% |"
        )
    return rows


if __name__ == "__main__":
    main()
