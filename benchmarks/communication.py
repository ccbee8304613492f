"""Time the decentralised (r-limited) control step against the centralised one.

The team of :mod:`benchmarks.step` (half rabbits, half turtles, uniform in their accessible
domains of ``paper-exp2``, fixed seed) runs ``Controller.step`` in closed loop, centralised and
with each communication radius, all controllers side by side in this process: each step runs
every controller once, in an order that rotates from step to step, so that a change of the
machine's load weighs on all rows alike. The table gives the median time per step (after
``--warmup`` untimed steps), the median partition time alone (the same partition again, from
the same positions), their ratios to the centralised ones, and the mean number of robots each
robot hears, with the time to find them (``communication_graph``: the k-d tree, built and
queried from scratch, every pair listed). The whole is run ``--rounds`` times; the times are
medians over all timed steps of all rounds, and the ratios are *paired*: the median, over the
same steps, of each step's time over the centralised step's of the same round of controllers
(a ratio of medians taken over different moments would carry the machine's drift).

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

Times = tuple[list[float], list[float], list[float]]  # per step: step, partition, search (s)


def run_size(
    n: int, radii: Sequence[float | None], repeats: int, warmup: int, seed: int
) -> tuple[dict[float | None, Times], dict[float | None, float]]:
    """Per radius (``None``: centralised): the step, partition and neighbour-search times of
    each timed step (s, aligned: entry ``i`` of every radius is the same round of controllers)
    and the graph's mean degree, all controllers stepped side by side."""
    sc = load_scenario(SCENARIO)
    species, start = random_team(sc.world, n, np.random.default_rng(seed))
    ctrls = {
        r: Controller(
            sc.world, species, start, gain=3.0, filter_config=sc.filter, communication_radius=r
        )
        for r in radii
    }
    p = {r: start.copy() for r in radii}
    times: dict[float | None, Times] = {r: ([], [], []) for r in radii}
    keys = list(radii)
    for k in range(warmup + repeats):
        for r in keys[k % len(keys) :] + keys[: k % len(keys)]:
            ctrl = ctrls[r]
            t0 = time.perf_counter()
            cmd = ctrl.step(p[r])
            t1 = time.perf_counter()
            ctrl.partitioner(p[r], ctrl.access)
            t2 = time.perf_counter()
            if r is not None:
                communication_graph(p[r], r)
            t3 = time.perf_counter()
            if k >= warmup:
                for got, dt in zip(times[r], (t1 - t0, t2 - t1, t3 - t2), strict=True):
                    got.append(dt)
            p[r] = p[r] + ctrl.dt * cmd.velocity
    degree = {r: 0.0 if r is None else len(communication_graph(p[r], r)) / n for r in radii}
    return times, degree


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000])
    ap.add_argument("--radii", type=float, nargs="+", default=[0.05, 0.1, 0.2])
    ap.add_argument("--repeats", type=int, default=10)
    ap.add_argument("--warmup", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    with open("/proc/loadavg", encoding="ascii") as f:
        print(f"load average at the start: {f.read().strip()}")
    radii: list[float | None] = [None, *args.radii]
    times: dict[tuple[int, float | None], Times] = {}
    degree: dict[tuple[int, float | None], float] = {}
    for _ in range(args.rounds):
        for n in args.sizes:
            got, deg = run_size(n, radii, args.repeats, args.warmup, args.seed)
            for r in radii:
                rows = times.setdefault((n, r), ([], [], []))
                for into, new in zip(rows, got[r], strict=True):
                    into.extend(new)
                degree[(n, r)] = deg[r]
    print(
        "| n | radius (m) | robots heard (mean) | neighbour search (ms) | step (ms) "
        "| partition (ms) | step / centralised | partition / centralised |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for n in args.sizes:
        step_c, part_c, _ = (np.array(v) for v in times[(n, None)])
        for r in radii:
            step, part, search = (np.array(v) for v in times[(n, r)])
            name = "centralised" if r is None else f"{r:g}"
            found = "—" if r is None else f"{1e3 * np.median(search):.1f}"
            # Paired: each step's time over the centralised step's of the same round of
            # controllers, so that the machine's load between rounds does not enter the ratio.
            print(
                f"| {n:,} | {name} | {degree[(n, r)]:.1f} | {found} "
                f"| {1e3 * np.median(step):.1f} | {1e3 * np.median(part):.1f} "
                f"| {np.median(step / step_c):.2f} | {np.median(part / part_c):.2f} |"
            )
    with open("/proc/loadavg", encoding="ascii") as f:
        print(f"load average: {f.read().strip()}")


if __name__ == "__main__":
    main()
