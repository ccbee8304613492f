"""Maps with many rings: the ring tree and the ``exact`` partition on ground dotted with ponds.

The built-in scenarios have pieces of one to three rings; a map of islands or lakes has hundreds
or thousands. This benchmark makes ``ponds`` small round ponds (16-gons) on a grid over the
Robotarium arena, water in them and ground around, and times

* :meth:`terracover.partition.ringtree.RingTree.near` for ``--boxes`` random 4 cm boxes on the
  ground piece (every pond a ring of it), with the peak memory it adds;
* the ``exact`` ``capable`` partition of ``--robots`` random robots (rabbits on the ground,
  turtles anywhere; median of ``--repeats`` at fixed positions) and its total mass.

Run: ``python -m benchmarks.rings [--ponds 900 2500] [--boxes 5000] [--robots 10000]``
"""

from __future__ import annotations

import argparse
import math
import resource
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import shapely

from benchmarks.step import random_team
from terracover.partition import make_partitioner
from terracover.partition.ringtree import RingTree
from terracover.scenario.load import load_scenario
from terracover.world.terrain import TerrainSpec
from terracover.world.world import World, build_world


def pond_world(ponds: int) -> World:
    """``paper-exp2``'s species, density and arena, with ``ponds`` ponds of water on ground."""
    sc = load_scenario("paper-exp2")
    g = math.ceil(math.sqrt(ponds))
    xs, ys = np.meshgrid(np.linspace(-1.5, 1.5, g), np.linspace(-0.9, 0.9, g))
    centres = np.column_stack([xs.ravel(), ys.ravel()])[:ponds]
    water = shapely.union_all(shapely.buffer(shapely.points(centres), 0.25 / g, quad_segs=4))
    terrains = [TerrainSpec("water", geometry=water), TerrainSpec("ground", rest=True)]
    return build_world(terrains, sc.species, sc.density, sc.arena)


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # kB on Linux


def run(ponds: int, boxes: int, robots: int, repeats: int, seed: int) -> dict[str, Any]:
    """One row: the ring tree's walk and the partition on a world of ``ponds`` ponds."""
    world = pond_world(ponds)
    ground = next(d for d in world.domains if d.species == "rabbit")
    tree = RingTree(ground.geometry)
    rng = np.random.default_rng(seed)
    arena = world.arena
    centre = rng.uniform([arena.xmin, arena.ymin], [arena.xmax, arena.ymax], size=(boxes, 2))
    query = np.column_stack([centre - 0.02, centre + 0.02])
    before = _peak_mb()
    t = time.perf_counter()
    coords, _, box_of = tree.near(query)
    near_ms = (time.perf_counter() - t) * 1e3
    near_peak = _peak_mb() - before
    species, p = random_team(world, robots, rng)
    access = world.locate(species, p)
    part = make_partitioner(world, "exact", "capable")
    part(p, access)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        result = part(p, access)
        times.append(time.perf_counter() - t)
    return {
        "ponds": ponds,
        "rings": tree.n_rings,
        "vertices": tree.n_vertices,
        "boxes": boxes,
        "near_ms": near_ms,
        "near_peak_mb": near_peak,
        "near_rings_out": len(box_of),
        "near_vertices_out": len(coords),
        "robots": robots,
        "partition_ms": float(np.median(times)) * 1e3,
        "mass": float(result.mass.sum()),
    }


def main(argv: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """Run the benchmark, print its table, return its rows."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ponds", type=int, nargs="+", default=[900, 2500])
    ap.add_argument("--boxes", type=int, default=5000)
    ap.add_argument("--robots", type=int, default=10000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if min(args.ponds) < 1 or args.boxes < 1 or args.robots < 2 or args.repeats < 1:
        ap.error("--ponds, --boxes, --repeats must be at least 1 and --robots at least 2")
    rows = [run(k, args.boxes, args.robots, args.repeats, args.seed) for k in args.ponds]
    print(
        f"ground with ponds on paper-exp2's arena; {args.boxes} boxes of 4 cm; "
        f"{args.robots} robots, median of {args.repeats} partitions; seed {args.seed}"
    )
    print(
        "| ponds | ground rings | vertices | tree walk (ms) | its peak memory (MB) | "
        "rings / vertices out | partition (ms) | total mass |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['ponds']:,} | {r['rings']:,} | {r['vertices']:,} | {r['near_ms']:.1f} | "
            f"{r['near_peak_mb']:.0f} | {r['near_rings_out']:,} / {r['near_vertices_out']:,} | "
            f"{r['partition_ms']:.1f} | {r['mass']:.12f} |"
        )
    return rows


if __name__ == "__main__":
    main()
