"""Time ``Controller.step`` with the pieces' whole edges summed once and kept, and without.

For each size, a random team of paper-exp2 (as in :mod:`benchmarks.step`) is driven by two
controllers side by side, one step of each in turn so that both see the same load: one as
shipped, whose partitioner keeps the sums of the terrains' whole edges
(:mod:`terracover.partition.static_edges`), and one whose partitioner registers no edges, so
that every edge is summed at every step. Printed: the medians of ``--steps`` steps after a
warm-up, their ratio, and the largest difference of the two runs' positions after the steps
(0 or rounding: the kept sums are the same numbers).

Run: ``python -m benchmarks.static_edges [--sizes 100 1000] [--steps 200]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from benchmarks.step import team_scenario
from terracover import Controller
from terracover.partition.static_edges import StaticEdges


class _NoEdges(StaticEdges):
    """Registers nothing: every edge is summed at every step."""

    def add(self, successor: Any) -> int:
        return 0


def measure(n: int, steps: int, seed: int = 0) -> dict[str, Any]:
    scenario = team_scenario(n, seed)
    dt = scenario.simulation.dt
    kept, summed = Controller(scenario), Controller(scenario)
    summed.partitioner._static = _NoEdges()  # type: ignore[attr-defined]
    runs = {"kept": [kept, scenario.start_poses, []], "summed": [summed, scenario.start_poses, []]}
    for k in range(steps + 5):
        for run in runs.values():
            controller, p, times = run
            t0 = time.perf_counter()
            command = controller.step(p)
            if k >= 5:
                times.append(time.perf_counter() - t0)
            run[1] = p + dt * command.velocity
    a, b = (1e3 * statistics.median(runs[key][2]) for key in ("kept", "summed"))
    return {
        "n": n,
        "kept_ms": a,
        "summed_ms": b,
        "ratio": b / a,
        "position_difference": float(np.abs(runs["kept"][1] - runs["summed"][1]).max()),
        "edges_kept": int(np.isfinite(kept.partitioner._static._table[0]).sum()),  # type: ignore[attr-defined]
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 1000])
    parser.add_argument("--steps", type=int, default=200)
    args = parser.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.2f}")
    print(
        f"{'n':>6} {'kept ms':>9} {'summed ms':>10} {'ratio':>6} {'position diff (m)':>18}"
        f" {'sums kept':>10}"
    )
    for n in args.sizes:
        r = measure(n, args.steps)
        print(
            f"{r['n']:>6} {r['kept_ms']:>9.3f} {r['summed_ms']:>10.3f} {r['ratio']:>6.2f} "
            f"{r['position_difference']:>18.1e} {r['edges_kept']:>10}"
        )
    print(f"load average {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
