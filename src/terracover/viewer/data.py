"""What the viewer page shows of a run, as plain JSON data: ``viewer.json`` in a run folder.

The page's data is made once, from the :class:`~terracover.simulate.Result`, when the run is
written; ``terracover view RUN_DIR`` reads it back, so that a run folder alone makes its page.
To keep a page within budget the data is thinned, and says how it was:

- *Frames.* At most :data:`ROBOT_FRAMES` robot-samples are kept: every ``stride``-th sample
  (``stride = ceil((T + 1) n / ROBOT_FRAMES)``), and always the last. A 20-robot, 1,000-step
  run keeps every sample; a 1,000-robot one every 11th. Positions, ``h``, ``|u|`` and the filter
  flags are kept at those samples, the curves at those samples too.
- *Cells.* The driving partition is recomputed at every ``cells_every``-th kept frame (and the
  last), at most :data:`CELL_FRAMES` times and within :data:`CELL_BYTES` of coordinates (the
  size of one frame's cells is measured on the first); polygons are simplified to the
  quantum (arena's longer side / 20,000) and stored as integers of that quantum.
- *Density.* A heat map of at most :data:`DENSITY_PIXELS` pixels on the longer side, 8 bits.

Numbers are float32 (base64) where there are many; a page's positions are exact to float32.
"""

from __future__ import annotations

import base64
import math
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from terracover import __version__
from terracover.errors import ArgumentError
from terracover.partition import make_partitioner
from terracover.simulate import Result

__all__ = [
    "CELL_BYTES",
    "CELL_FRAMES",
    "DENSITY_PIXELS",
    "FORMAT",
    "ROBOT_FRAMES",
    "page_data",
]

#: The data format's version (``viewer.json``'s ``format``).
FORMAT = 1
#: Most robot-samples (frames times robots) a page keeps.
ROBOT_FRAMES = 100_000
#: Most frames at which the cells are recomputed and stored.
CELL_FRAMES = 200
#: Budget of the stored cells' coordinates, in bytes of JSON.
CELL_BYTES = 1_500_000
#: Pixels of the density heat map on the arena's longer side.
DENSITY_PIXELS = 240
#: Quantum of the cells' coordinates, relative to the arena's longer side.
QUANTUM = 1 / 20_000

#: Bits of the ``flags`` array.
FLAG_INTERVENED, FLAG_FALLBACK, FLAG_CORRECTED, FLAG_SPEED = 1, 2, 4, 8


def _b64(a: NDArray[Any]) -> str:
    return base64.b64encode(np.ascontiguousarray(a).tobytes()).decode("ascii")


def _f32(a: NDArray[np.float64]) -> str:
    b = np.where(np.isfinite(a), a, np.nan).astype("<f4")
    return _b64(b)


def _rings(geom: BaseGeometry) -> list[list[float]]:
    """Exterior and interior rings of a (multi)polygon, each a flat ``[x0, y0, x1, ...]``."""
    out: list[list[float]] = []
    for poly in getattr(geom, "geoms", [geom]):
        if poly.is_empty or not isinstance(poly, shapely.Polygon):
            continue
        for ring in (poly.exterior, *poly.interiors):
            xy = np.asarray(ring.coords)[:-1]
            out.append([round(float(v), 6) for v in xy.ravel()])
    return out


def _int_rings(geom: BaseGeometry, origin: tuple[float, float], q: float) -> list[list[int]]:
    """Rings as integers of the quantum ``q`` from ``origin``, simplified to ``q``."""
    out: list[list[int]] = []
    if geom is None or geom.is_empty:
        return out
    geom = shapely.simplify(geom, q, preserve_topology=True)
    for poly in getattr(geom, "geoms", [geom]):
        if poly.is_empty or not isinstance(poly, shapely.Polygon):
            continue
        for ring in (poly.exterior, *poly.interiors):
            xy = np.asarray(ring.coords)[:-1]
            if len(xy) < 3:
                continue
            ij = np.rint((xy - np.asarray(origin)) / q).astype(np.int64)
            out.append(ij.ravel().tolist())
    return out


def _frames(samples: int, n: int, robot_frames: int) -> NDArray[np.intp]:
    stride = max(1, math.ceil(samples * max(n, 1) / robot_frames))
    idx = np.arange(0, samples, stride)
    if idx[-1] != samples - 1:
        idx = np.append(idx, samples - 1)
    return idx.astype(np.intp)


def _density(result: Result, pixels: int) -> dict[str, Any]:
    a = result.world.arena
    scale = max(a.width, a.height) / pixels
    nx, ny = max(2, round(a.width / scale)), max(2, round(a.height / scale))
    xs = a.xmin + (np.arange(nx) + 0.5) * a.width / nx
    ys = a.ymin + (np.arange(ny) + 0.5) * a.height / ny
    gx, gy = np.meshgrid(xs, ys)
    values = np.asarray(result.world.density(np.column_stack([gx.ravel(), gy.ravel()])))
    top = float(np.nanmax(values)) if values.size else 0.0
    top = top if np.isfinite(top) and top > 0 else 1.0
    byte = np.clip(np.rint(255 * np.nan_to_num(values) / top), 0, 255).astype(np.uint8)
    return {"nx": nx, "ny": ny, "max": top, "values": _b64(byte)}


def _cells(
    result: Result, frames: NDArray[np.intp], cell_frames: int, cell_bytes: int
) -> dict[str, Any]:
    a = result.world.arena
    q = max(a.width, a.height) * QUANTUM
    origin = (a.xmin, a.ymin)
    partitioner = make_partitioner(
        result.world, result.config.backend, result.definition, **result.config.partition_options()
    )

    def cells_at(step: int) -> list[list[list[int]]]:
        part = result.initial if step == 0 else partitioner(result.positions[step], result.access)
        return [_int_rings(c, origin, q) for c in part.cells]

    first = cells_at(int(frames[0]))
    size = max(1, len(str(first)))
    count = max(2, min(cell_frames, cell_bytes // size, len(frames)))
    every = max(1, math.ceil(len(frames) / count))
    picked = list(range(0, len(frames), every))
    if picked[-1] != len(frames) - 1:
        picked.append(len(frames) - 1)
    data = [first] + [cells_at(int(frames[f])) for f in picked[1:]]
    return {"every": every, "frames": picked, "origin": list(origin), "quantum": q, "data": data}


def page_data(
    result: Result,
    scenario: str,
    *,
    robot_frames: int = ROBOT_FRAMES,
    cell_frames: int = CELL_FRAMES,
    cell_bytes: int = CELL_BYTES,
) -> dict[str, Any]:
    """The viewer page's data of a run (JSON-ready), thinned as the module says.

    Parameters
    ----------
    result : Result
        A run of :func:`terracover.simulate`.
    scenario : str
        The scenario's name, the page's title.
    robot_frames, cell_frames, cell_bytes : int
        Budgets (see :data:`ROBOT_FRAMES`, :data:`CELL_FRAMES`, :data:`CELL_BYTES`).

    Raises
    ------
    ArgumentError
        ``result`` not a Result, or a budget not a positive integer.
    """
    if not isinstance(result, Result):
        raise ArgumentError(f"result must be a Result of simulate(), got {type(result).__name__}")
    for name, value in (
        ("robot_frames", robot_frames),
        ("cell_frames", cell_frames),
        ("cell_bytes", cell_bytes),
    ):
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise ArgumentError(f"{name} must be a positive integer, got {value!r}")
    world = result.world
    a = world.arena
    samples, n = result.positions.shape[:2]
    frames = _frames(samples, n, robot_frames)
    speed = np.full((samples, n), np.nan)
    flags = np.zeros((samples, n), dtype=np.uint8)
    steps = result.steps
    if steps:
        speed[:steps] = np.linalg.norm(result.u, axis=2)
        limit = result.filter_config.speed_limit
        flags[:steps] |= np.where(result.intervened, FLAG_INTERVENED, 0).astype(np.uint8)
        flags[:steps] |= np.where(result.fallback, FLAG_FALLBACK, 0).astype(np.uint8)
        flags[:steps] |= np.where(result.corrected, FLAG_CORRECTED, 0).astype(np.uint8)
        at_limit = speed[:steps] >= limit * (1 - 1e-6)
        flags[:steps] |= np.where(at_limit, FLAG_SPEED, 0).astype(np.uint8)
    names = list(world.species_names)
    species_index = {s: i for i, s in enumerate(names)}
    robot_species = [species_index.get(s, 0) for s in result.species]
    h = np.where(np.isfinite(result.h), result.h, np.nan)
    min_h: dict[str, list[float | None]] = {}
    for s in names:
        cols = [i for i, rs in enumerate(result.species) if rs == s]
        if not cols:
            continue
        m = np.fmin.reduce(h[frames][:, np.asarray(cols, dtype=np.intp)], axis=1)
        min_h[s] = [None if not np.isfinite(v) else round(float(v), 7) for v in m]
    cost = {
        d: [None if not np.isfinite(v) else float(v) for v in c[frames]]
        for d, c in result.cost.items()
    }
    return {
        "format": FORMAT,
        "terracover_version": __version__,
        "scenario": scenario,
        "definition": result.definition,
        "backend": result.config.backend,
        "dt": result.config.dt,
        "steps": steps,
        "converged": bool(result.converged),
        "speed_limit": result.filter_config.speed_limit,
        "arena": [a.xmin, a.xmax, a.ymin, a.ymax],
        "terrains": [
            {
                "name": t.name,
                "components": [{"name": c.name, "rings": _rings(c.geometry)} for c in t.components],
            }
            for t in world.terrains
        ],
        "species": [{"name": s.name, "terrains": list(s.terrains)} for s in world.species],
        "robots": {
            "n": n,
            "species": robot_species,
            "domain": [world.domains[int(d)].name for d in result.access],
        },
        "density": _density(result, DENSITY_PIXELS),
        "frames": {
            "stride": int(frames[1] - frames[0]) if len(frames) > 1 else 1,
            "step": frames.tolist(),
            "t": [round(float(result.times[k]), 9) for k in frames],
        },
        "positions": _f32(result.positions[frames]),
        "h": _f32(h[frames]),
        "speed": _f32(speed[frames]),
        "flags": _b64(flags[frames]),
        "heading": None if result.poses is None else _f32(result.poses[frames][..., 2]),
        "cost": cost,
        "min_h": min_h,
        "cells": _cells(result, frames, cell_frames, cell_bytes),
    }
