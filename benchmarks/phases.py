"""Where a control step's time goes: inclusive time per step of the partition's phases.

The team of :mod:`benchmarks.step` (half rabbits, half turtles, uniform in their accessible
domains of ``paper-exp2``, fixed seed) runs ``Controller.step`` in closed loop. Chosen functions
of the partition and the filter are wrapped with a timer (about a microsecond per call, far
less than cProfile's overhead), and each one's time per step is printed, inclusive of what it
calls, with its calls per step; also the vertices going into the ring clip and out of it per
step. The step's median is printed first, over the same steps. With ``--radius`` the team
has that communication radius (the r-limited cells of :mod:`terracover.partition.limited`),
the cut to the discs is timed too, and how many rings leave their discs is counted.

Run: ``python -m benchmarks.phases [--sizes 100 1000] [--steps 300] [--warmup 10]
[--radius R]``
"""

from __future__ import annotations

import argparse
import functools
import importlib
import time
from collections import defaultdict
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from benchmarks.step import team_scenario
from terracover import Controller

#: (module, attribute path) of each timed function, as the step calls it.
PHASES: tuple[tuple[str, str], ...] = (
    ("terracover.control.controller", "Controller.step"),
    ("terracover.partition.base", "Partitioner.__call__"),
    ("terracover.partition.exact", "ExactPartitioner._capable"),
    ("terracover.partition.exact", "ExactPartitioner._piece_cells"),
    ("terracover.partition.exact", "ExactPartitioner._cut"),
    ("terracover.partition.exact", "_clip_job"),
    ("terracover.partition.exact", "_Batch.integrate"),
    ("terracover.partition.exact", "oriented_ring_moments"),
    ("terracover.partition.exact", "clip_rings"),
    ("terracover.partition.exact", "ExactPartitioner._partition"),
    ("terracover.partition.kinetic", "Triangulations.rings"),
    ("terracover.partition.voronoi", "Rings.half_planes"),
    ("terracover.partition.compiled", "twin_edges"),
    ("terracover.control.filter", "SafetyFilter.__call__"),
    # the cut to the discs, with a communication radius
    ("terracover.partition.exact", "leaving_rings"),
    ("terracover.partition.limited", "Discs.ring_moments"),
    ("terracover.partition.limited", "cut_ring_moments"),  # cut and integrated in one pass:
    ("terracover.partition.compiled", "discs_inside"),  # the vertices in their discs,
    ("terracover.partition.compiled", "gaussian_ring_sums"),  # the whole edges (all rings),
    ("terracover.partition.compiled", "gaussian_cut_sums"),  # the rest of the leaving ones
    # (else the cut rings laid out, Discs.cut_then_integrated)
    ("terracover.partition.limited", "clip_to_discs"),
    ("terracover.partition.limited", "carried_twins"),
    ("terracover.partition.limited", "cap_moments"),
    ("terracover.partition.limited", "oriented_ring_moments"),  # the cut rings' quadrature
)


def _wrap(
    module: str, path: str, spent: dict[str, float], calls: dict[str, int]
) -> Callable[[], None]:
    """Time ``module.path`` into ``spent`` and ``calls``; returns what undoes it."""
    owner: Any = importlib.import_module(module)
    *parents, name = path.split(".")
    for p in parents:
        owner = getattr(owner, p)
    real = getattr(owner, name)

    @functools.wraps(real)
    def timed(*args: Any, **kwargs: Any) -> Any:
        t = time.perf_counter()
        try:
            return real(*args, **kwargs)
        finally:
            spent[path] += time.perf_counter() - t
            calls[path] += 1

    setattr(owner, name, timed)
    return lambda: setattr(owner, name, real)


def phases(
    n: int, steps: int, warmup: int, seed: int = 0, radius: float | None = None
) -> dict[str, Any]:
    """The step's median (ms) and each phase's ms and calls per step, for ``n`` robots (with
    the communication ``radius``, m, if given)."""
    scenario = team_scenario(n, seed)
    if radius is not None:
        scenario = scenario.with_settings({"controller.communication_radius": radius})
    ctrl = Controller(scenario)
    dt = scenario.simulation.dt
    p = scenario.start_poses
    for _ in range(warmup):
        p = p + dt * ctrl.step(p).velocity
    spent: dict[str, float] = defaultdict(float)
    calls: dict[str, int] = defaultdict(int)
    vertices = {"clip in": 0, "clip out": 0}
    undo = [_wrap(m, path, spent, calls) for m, path in PHASES]
    exact: Any = importlib.import_module("terracover.partition.exact")
    limited: Any = importlib.import_module("terracover.partition.limited")
    compiled: Any = importlib.import_module("terracover.partition.compiled")
    clip, scan, inside = exact.clip_rings, limited.leaving_rings, compiled.discs_inside
    cut = limited.Discs.ring_moments
    rings = {"against discs": 0, "leaving": 0}

    def counted(coords: Any, *args: Any, **kwargs: Any) -> Any:
        out = clip(coords, *args, **kwargs)
        vertices["clip in"] += len(coords)
        vertices["clip out"] += len(out[0])
        return out

    def against(discs: Any, coords: Any, rid: Any, owner: Any, *args: Any, **kwargs: Any) -> Any:
        rings["against discs"] += len(owner)  # one owner per ring
        return cut(discs, coords, rid, owner, *args, **kwargs)

    def scanned(*args: Any, **kwargs: Any) -> Any:  # the rings leaving, laid out
        leaving = scan(*args, **kwargs)
        rings["leaving"] += int(leaving.sum())
        return leaving

    def found(*args: Any) -> Any:  # the rings leaving, in one pass
        got = inside(*args)
        rings["leaving"] += int(got[1].sum())
        return got

    exact.clip_rings, limited.leaving_rings, compiled.discs_inside = counted, scanned, found
    limited.Discs.ring_moments = against
    walls = []
    try:
        for _ in range(steps):
            t = time.perf_counter()
            cmd = ctrl.step(p)
            walls.append(time.perf_counter() - t)
            p = p + dt * cmd.velocity
    finally:
        exact.clip_rings, limited.leaving_rings, compiled.discs_inside = clip, scan, inside
        limited.Discs.ring_moments = cut
        for u in reversed(undo):
            u()
    return {
        "n": n,
        "step_ms": 1e3 * float(np.median(walls)),
        "phases": {k: (1e3 * spent[k] / steps, calls[k] / steps) for k in spent},
        "vertices": {k: v / steps for k, v in vertices.items()},
        "rings": {k: v / steps for k, v in rings.items()},
    }


def main(argv: Sequence[str] | None = None) -> list[dict[str, Any]]:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 1000])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--warmup", type=int, default=10)
    ap.add_argument("--radius", type=float, default=None, help="communication radius (m)")
    args = ap.parse_args(argv)
    with open("/proc/loadavg", encoding="ascii") as f:
        print(f"load average at the start: {f.read().strip()}")
    rows = []
    for n in args.sizes:
        row = phases(n, args.steps, args.warmup, radius=args.radius)
        rows.append(row)
        heard = "centralised" if args.radius is None else f"radius {args.radius:g} m"
        print(f"n = {n:,} ({heard}): step median {row['step_ms']:.3f} ms")
        for name, (ms, per) in sorted(row["phases"].items(), key=lambda kv: -kv[1][0]):
            print(f"  {name:32s} {ms:8.3f} ms per step  {per:4.1f} calls")
        v = row["vertices"]
        print(f"  ring clip: {v['clip in']:,.0f} vertices in, {v['clip out']:,.0f} out per step")
        if args.radius is not None:
            c = row["rings"]
            print(
                f"  discs: {c['leaving']:,.0f} of {c['against discs']:,.0f} rings leave"
                " theirs, per step"
            )
    with open("/proc/loadavg", encoding="ascii") as f:
        print(f"load average at the end: {f.read().strip()}")
    return rows


if __name__ == "__main__":
    main()
