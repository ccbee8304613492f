"""What events cost: the shortest-path graph of a domain, a path query, and the control step.

On ``paper-exp2-events``: the visibility graph of each accessible domain of the team (built on
first use, once per domain: the shrunk polygon's vertices and the all-pairs distances), one
path query (the vertices the two end points see, then the best pair; this is what a dispatched
robot re-plans at every sample), and ``Controller.step`` in closed loop with no event and with
``--busy`` robots on events far across their domains (the step's extra cost is the dispatcher:
a path query per busy robot). Medians over ``--repeats`` after ``--warmup`` untimed steps,
over ``--rounds`` rounds (median of the rounds' medians).

Run: ``python -m benchmarks.events [--repeats 60] [--rounds 3] [--busy 4]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Sequence

import numpy as np

import terracover as tc
from terracover.mission.paths import DomainPaths

SCENARIO = "paper-exp2-events"
#: Far points of each species' domains in paper-exp2 (across the water for turtles, round the
#: right crescent's corner for rabbits).
TARGETS = {"rabbit": [[0.3, 0.9], [-1.5, -0.9]], "turtle": [[1.5, -0.9], [-1.5, 0.9]]}


def _median_ms(times: Sequence[float]) -> float:
    return 1e3 * statistics.median(times)


def graph_times(sc: tc.Scenario, repeats: int) -> dict[str, tuple[float, float, int]]:
    """Per domain of the team: (graph build ms, path query ms, vertices)."""
    ctrl = tc.Controller(sc)
    out = {}
    for d in sorted({int(a) for a in ctrl.access}):
        domain = sc.world.domains[d]
        t0 = time.perf_counter()
        paths = DomainPaths(domain.geometry, ctrl.dispatcher.clearance)
        _ = paths._graph  # build it
        build = time.perf_counter() - t0
        start = sc.positions[list(ctrl.access).index(d)]
        goal = TARGETS[domain.species][0]
        queries = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            paths.path(start, goal)
            queries.append(time.perf_counter() - t0)
        out[domain.name] = (1e3 * build, _median_ms(queries), len(paths.vertices))
    return out


def step_times(sc: tc.Scenario, busy: int, repeats: int, warmup: int) -> float:
    """Median ``Controller.step`` (ms) with ``busy`` robots sent far across their domains."""
    ctrl = tc.Controller(sc)
    for i in range(min(busy, ctrl.n)):
        ctrl.add_event(TARGETS[sc.species_of_team[i]][i % 2], 0.0)
    p = ctrl.start
    times = []
    for k in range(warmup + repeats):
        t0 = time.perf_counter()
        cmd = ctrl.step(p)
        if k >= warmup:
            times.append(time.perf_counter() - t0)
        p = p + ctrl.dt * cmd.velocity
    return _median_ms(times)


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=60)
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--busy", type=int, default=4)
    args = ap.parse_args(argv)
    sc = tc.load_scenario(SCENARIO)
    print(f"load average at the start: {' '.join(str(x) for x in np.round(os.getloadavg(), 2))}")
    graphs = [graph_times(sc, args.repeats) for _ in range(args.rounds)]
    print("| domain | vertices | graph build (ms) | path query (ms) |")
    print("|---|---|---|---|")
    for name in graphs[0]:
        build = statistics.median(g[name][0] for g in graphs)
        query = statistics.median(g[name][1] for g in graphs)
        print(f"| {name} | {graphs[0][name][2]} | {build:.1f} | {query:.3f} |")
    idle = [step_times(sc, 0, args.repeats, args.warmup) for _ in range(args.rounds)]
    busy = [step_times(sc, args.busy, args.repeats, args.warmup) for _ in range(args.rounds)]
    print("| Controller.step, n = 10 | median (ms) |")
    print("|---|---|")
    print(f"| no event | {statistics.median(idle):.2f} |")
    print(f"| {args.busy} robots on events | {statistics.median(busy):.2f} |")
    print(f"load average at the end: {' '.join(str(x) for x in np.round(os.getloadavg(), 2))}")


if __name__ == "__main__":
    main()
