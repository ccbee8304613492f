"""Time the decentralised (r-limited) control step against the centralised one.

The team of :mod:`benchmarks.step` (half rabbits, half turtles, uniform in their accessible
domains of ``paper-exp2``, fixed seed) runs ``Controller.step`` in closed loop, centralised and
with each communication radius; the table gives the median time per step (after ``--warmup``
untimed steps), the median partition time alone, and the mean number of robots each robot
hears, with the time to find them (``communication_graph``: the k-d tree, built and queried
from scratch). Everything runs in this process, one row after another, ``--rounds`` times; the table
gives the median over the rounds.

Run: ``python -m benchmarks.communication [--sizes 1000 10000] [--radii 0.05 0.1 0.2]
[--repeats 10] [--rounds 3]``
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

import numpy as np

from benchmarks.step import SCENARIO, random_team
from terracover.control.controller import Controller
from terracover.partition.limited import communication_graph
from terracover.scenario.load import load_scenario


def run_one(
    n: int, radius: float | None, repeats: int, warmup: int, seed: int
) -> tuple[float, float, float, float]:
    """Median step, partition and neighbour-search times (ms), the graph's mean degree."""
    sc = load_scenario(SCENARIO)
    species, p = random_team(sc.world, n, np.random.default_rng(seed))
    ctrl = Controller(
        sc.world, species, p, gain=3.0, filter_config=sc.filter, communication_radius=radius
    )
    step, part, search = [], [], []
    for k in range(warmup + repeats):
        t0 = time.perf_counter()
        cmd = ctrl.step(p)
        t1 = time.perf_counter()
        ctrl.partitioner(p, ctrl.access)
        t2 = time.perf_counter()
        if radius is not None:
            communication_graph(p, radius)
        t3 = time.perf_counter()
        if k >= warmup:
            step.append(t1 - t0)
            part.append(t2 - t1)
            search.append(t3 - t2)
        p = p + ctrl.dt * cmd.velocity
    degree = 0.0 if radius is None else len(communication_graph(p, radius)) / n
    ms = [1e3 * float(np.median(v)) for v in (step, part, search)]
    return ms[0], ms[1], ms[2], degree


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000])
    ap.add_argument("--radii", type=float, nargs="+", default=[0.05, 0.1, 0.2])
    ap.add_argument("--repeats", type=int, default=10)
    ap.add_argument("--warmup", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    rows: dict[tuple[int, float | None], list[tuple[float, float, float, float]]] = {}
    for _ in range(args.rounds):
        for n in args.sizes:
            for r in [None, *args.radii]:
                got = run_one(n, r, args.repeats, args.warmup, args.seed)
                rows.setdefault((n, r), []).append(got)
    print(
        "| n | radius (m) | robots heard (mean) | neighbour search (ms) | step (ms) "
        "| partition (ms) | step / centralised |"
    )
    print("|---|---|---|---|---|---|---|")
    for n in args.sizes:
        base = float(np.median([g[0] for g in rows[(n, None)]]))
        for r in [None, *args.radii]:
            got = rows[(n, r)]
            s = float(np.median([g[0] for g in got]))
            q = float(np.median([g[1] for g in got]))
            g = float(np.median([g[2] for g in got]))
            d = got[0][3]
            name = "centralised" if r is None else f"{r:g}"
            print(f"| {n:,} | {name} | {d:.1f} | {g:.1f} | {s:.1f} | {q:.1f} | {s / base:.2f} |")
    with open("/proc/loadavg", encoding="ascii") as f:
        print(f"load average: {f.read().strip()}")


if __name__ == "__main__":
    main()
