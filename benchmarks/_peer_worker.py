"""Lloyd steps of coverage-control 1.3.1, run by ``benchmarks/peer.py`` inside the peer's venv.

This file imports nothing from terracover (it runs in another virtual environment). It reads a
JSON job on stdin, times ``repeats`` Lloyd steps (the Voronoi cells of the robots on the map and
their centroids) at fixed positions and prints one JSON line: the times (s) and the centroids.

``import coverage_control`` needs torch; its compiled core does not, so it is loaded by path.
"""

from __future__ import annotations

import glob
import importlib.util
import json
import os
import sys
import time

import numpy as np


def load_core():  # type: ignore[no-untyped-def]
    spec = importlib.util.find_spec("coverage_control")  # finds the package, does not run it
    if spec is None or not spec.submodule_search_locations:
        raise SystemExit("coverage_control is not installed in this environment")
    folder = next(iter(spec.submodule_search_locations))
    path = glob.glob(os.path.join(folder, "_core*.so"))[0]
    core_spec = importlib.util.spec_from_file_location("_core", path)
    core = importlib.util.module_from_spec(core_spec)  # type: ignore[arg-type]
    core_spec.loader.exec_module(core)  # type: ignore[union-attr]
    return core


def main() -> None:
    job = json.loads(sys.stdin.read())
    cc = load_core()
    positions = np.asarray(job["positions"], dtype=float)
    params = cc.Parameters()
    params.pWorldMapSize = int(job["map_size"])
    params.pRobotMapSize = int(job["map_size"])
    params.pResolution = 1.0
    params.pNumRobots = len(positions)
    params.pTruncationBND = float(job["truncation"])  # no truncation inside the map
    params.pUpdateRobotMap = False  # nothing but the Lloyd step is timed or needed
    params.pUpdateSensorView = False
    world = cc.WorldIDF(params)
    mean = np.asarray(job["mean"], dtype=float)
    sigma = np.asarray(job["sigma"], dtype=float)
    world.AddNormalDistribution(cc.BivariateNormalDistribution(mean, sigma, 0.0, 1.0))
    world.GenerateMap()
    system = cc.CoverageSystem(params, world, cc.PointVector(list(positions)))
    times = []
    cells = None
    for _ in range(int(job["warmup"]) + int(job["repeats"])):
        t0 = time.perf_counter()
        system.ComputeVoronoiCells()
        cells = system.GetVoronoiCells()
        centroids = [c.centroid for c in cells]
        times.append(time.perf_counter() - t0)
    assert cells is not None
    sites = np.array([c.site for c in cells])
    print(
        json.dumps(
            {
                "times": times[int(job["warmup"]) :],
                "centroids": np.asarray(centroids, dtype=float).tolist(),
                "sites": sites.tolist(),
                "threads": os.environ.get("OMP_NUM_THREADS", "default"),
            }
        )
    )


if __name__ == "__main__":
    main()
