"""Geographic sites: how straight a projected edge stays, round trips, and what a site costs.

Measures, for the built-in ``field-coast`` site (48.30 N, 4.50 W, ``local`` frame):

* the bow of straight lon/lat edges once projected to metres (the largest distance of the
  projected curve from the chord between the projected ends), for diagonal edges of about
  1,800 m, 180 m and 18 m, and of 1,000 m, 100 m and 10 m edges from UTM to the ``local``
  frame: why :data:`terracover.geo.place.SEGMENT` cuts edges before projecting;
* the largest round-trip error, lon/lat -> metres -> lon/lat (geodesic, m), over ``--points``
  random points within 1.5 km of the origin, for ``local`` and ``utm``;
* the time to read the scenario (parse and project its maps) and to build its world (median of
  ``--repeats``), and to turn ``--robots`` positions into lon/lat (a trajectory chunk's extra
  work per sample).

Run: ``python -m benchmarks.geo [--points 100000] [--robots 10000] [--repeats 5]``
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from terracover.geo import GeoFrame
from terracover.scenario.load import load_scenario

ORIGIN = (-4.5, 48.3)


def bow(points: np.ndarray) -> float:
    """Largest distance of ``points`` (a projected edge) from the chord of its ends (m)."""
    a, b = points[0], points[-1]
    d = b - a
    return float(
        np.max(np.abs(d[0] * (points[:, 1] - a[1]) - d[1] * (points[:, 0] - a[0]))) / np.hypot(*d)
    )


def bows() -> list[tuple[str, float, float]]:
    frame = GeoFrame("local", *ORIGIN)
    t = np.linspace(0.0, 1.0, 201)[:, None]
    out = []
    for half in (0.00675, 0.000675, 0.0000675):  # degrees
        a = np.array(ORIGIN) - half
        xy = frame.to_metres(a + 2 * half * t)
        out.append(("lon/lat diagonal", float(np.hypot(*(xy[-1] - xy[0]))), bow(xy)))
    utm = GeoFrame("utm", *ORIGIN)
    for length in (1000.0, 100.0, 10.0):
        a = utm.offset - length / 2
        xy = frame.from_crs(a + length * t, utm.projected)
        out.append(("UTM diagonal", length * np.sqrt(2), bow(xy)))
    return out


def round_trips(points: int, seed: int = 0) -> dict[str, float]:
    import pyproj

    rng = np.random.default_rng(seed)
    lonlat = np.array(ORIGIN) + rng.uniform(-0.0135, 0.0135, (points, 2))
    geod = pyproj.Geod(ellps="WGS84")
    out = {}
    for crs in ("local", "utm"):
        frame = GeoFrame(crs, *ORIGIN)
        back = frame.to_lonlat(frame.to_metres(lonlat))
        _, _, d = geod.inv(lonlat[:, 0], lonlat[:, 1], back[:, 0], back[:, 1])
        out[crs] = float(np.max(d))
    return out


def median_ms(fn: Any, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=100_000)
    parser.add_argument("--robots", type=int, default=10_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    print(f"load average at start: {os.getloadavg()[0]:.2f}")
    rows = bows()
    print("| edge | length (m) | bow once projected (m) |\n|---|---|---|")
    for what, length, b in rows:
        print(f"| {what} | {length:.0f} | {b:.2g} |")
    trips = round_trips(args.points)
    print(f"\nround trip lon/lat -> m -> lon/lat, {args.points} points, largest error (m):")
    for crs, err in trips.items():
        print(f"  {crs}: {err:.2g}")
    read = median_ms(lambda: load_scenario("field-coast"), args.repeats)
    world = median_ms(lambda: load_scenario("field-coast").world, args.repeats) - read
    frame = GeoFrame("local", *ORIGIN)
    xy = np.random.default_rng(1).uniform(-600, 600, (args.robots, 2))
    lonlat = median_ms(lambda: frame.to_lonlat(xy), args.repeats)
    print(f"\n| field-coast | median (ms) |\n|---|---|\n| read (parse, project) | {read:.1f} |")
    print(
        f"| build the world | {world:.1f} |\n| {args.robots} positions to lon/lat | {lonlat:.2f} |"
    )
    print(f"load average at end: {os.getloadavg()[0]:.2f}")
    return {
        "bows": rows,
        "round_trips": trips,
        "read_ms": read,
        "world_ms": world,
        "lonlat_ms": lonlat,
    }


if __name__ == "__main__":
    main()
