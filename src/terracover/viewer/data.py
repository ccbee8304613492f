"""What the viewer page shows of a run, as plain JSON data: ``viewer.json`` in a run folder.

The page's data is made while the run goes (:class:`PageRecorder`, one of the recorders of
``terracover run``), or from a finished :class:`~terracover.simulate.Result`
(:func:`page_data`); ``terracover view RUN_DIR`` reads it back, so that a run folder alone makes
its page. To keep a page within budget, and its making within memory and time whatever the
run's length, the data is thinned, and says how it was:

- *Frames.* At most :data:`ROBOT_FRAMES` robot-samples are kept: every ``stride``-th sample
  (``stride = ceil((T + 1) n / ROBOT_FRAMES)``, ``T`` the most steps the run may take:
  ``simulation.steps`` while it runs, the steps run for a finished Result), and always the
  last. A 20-robot, 1,000-step run keeps every sample; a 1,000-robot one every 11th. Positions,
  ``h``, ``|u|`` and the filter flags are kept at those samples, the curves at those samples
  too: the other cell definition's cost only where it was recorded
  (``simulation.other_every``; ``null`` at the other frames, and the chart joins its points).
- *Cells.* The driving partition's cells at every ``cells_every``-th kept frame (and the
  last), ``cells_every`` spreading the frames from the first to the last: at most
  :data:`CELL_FRAMES` frames, within :data:`CELL_BYTES` of coordinates (the
  size of one frame's cells is measured on the first) and within :data:`CELL_ROBOTS` cells in
  all (but always the first and last frame's). While the run goes they are the partition the
  controller computed; from a finished Result they are recomputed. Polygons are simplified to
  the quantum (arena's longer side / 20,000) and stored as integers of that quantum.
- *Density.* A heat map of at most :data:`DENSITY_PIXELS` pixels on the longer side, 8 bits.

Numbers are float32 (base64) where there are many; a page's positions are exact to float32.
"""

from __future__ import annotations

import base64
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from terracover import __version__
from terracover.errors import ArgumentError
from terracover.partition import make_partitioner
from terracover.simulate import Recorder, Result, RunEnd, RunInfo, Sample, replay
from terracover.world.world import World

__all__ = [
    "CELL_BYTES",
    "CELL_FRAMES",
    "CELL_ROBOTS",
    "DENSITY_PIXELS",
    "FORMAT",
    "ROBOT_FRAMES",
    "PageRecorder",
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
#: Most cells (frames with cells times robots) a page stores: the cells are the costly part of
#: a page to make (about 0.2 s per frame of 1,000 robots).
CELL_ROBOTS = 2_000
#: Pixels of the density heat map on the arena's longer side.
DENSITY_PIXELS = 240
#: Quantum of the cells' coordinates, relative to the arena's longer side.
QUANTUM = 1 / 20_000

#: Bits of the ``flags`` array.
FLAG_INTERVENED, FLAG_FALLBACK, FLAG_CORRECTED, FLAG_SPEED = 1, 2, 4, 8


def _b64(a: NDArray[Any]) -> str:
    return base64.b64encode(np.ascontiguousarray(a).tobytes()).decode("ascii")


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


def _int_rings(
    cells: Sequence[BaseGeometry], origin: tuple[float, float], q: float
) -> list[list[list[int]]]:
    """Each cell's rings as integers of the quantum ``q`` from ``origin``, simplified to ``q``.

    Per cell a list of rings (exterior, then interiors, polygon by polygon), each a flat
    ``[i0, j0, i1, j1, ...]`` without the closing point; rings of fewer than 3 points dropped.
    """
    out: list[list[list[int]]] = [[] for _ in cells]
    geoms = np.empty(len(cells), dtype=object)
    geoms[:] = list(cells)
    present = np.flatnonzero(~shapely.is_missing(geoms))
    present = present[~shapely.is_empty(geoms[present])]
    if not len(present):
        return out
    simple = shapely.simplify(geoms[present], q, preserve_topology=True)
    parts, part_of = shapely.get_parts(simple, return_index=True)
    polygon = (shapely.get_type_id(parts) == 3) & ~shapely.is_empty(parts)
    parts, owner = parts[polygon], present[part_of[polygon]]
    rings, ring_of = shapely.get_rings(parts, return_index=True)
    xy, point_of = shapely.get_coordinates(rings, return_index=True)
    flat = np.rint((xy - np.asarray(origin)) / q).astype(np.int64).reshape(-1)
    counts = np.bincount(point_of, minlength=len(rings))
    starts = np.cumsum(counts) - counts
    ring_owner = owner[ring_of]
    for r in np.flatnonzero(counts - 1 >= 3).tolist():
        s = int(starts[r])
        out[ring_owner[r]].append(flat[2 * s : 2 * (s + int(counts[r]) - 1)].tolist())
    return out


def _frames(samples: int, n: int, robot_frames: int) -> NDArray[np.intp]:
    stride = max(1, math.ceil(samples * max(n, 1) / robot_frames))
    idx = np.arange(0, samples, stride)
    if idx[-1] != samples - 1:
        idx = np.append(idx, samples - 1)
    return idx.astype(np.intp)


def _density(world: World, pixels: int) -> dict[str, Any]:
    a = world.arena
    scale = max(a.width, a.height) / pixels
    nx, ny = max(2, round(a.width / scale)), max(2, round(a.height / scale))
    xs = a.xmin + (np.arange(nx) + 0.5) * a.width / nx
    ys = a.ymin + (np.arange(ny) + 0.5) * a.height / ny
    gx, gy = np.meshgrid(xs, ys)
    values = np.asarray(world.density(np.column_stack([gx.ravel(), gy.ravel()])))
    top = float(np.nanmax(values)) if values.size else 0.0
    top = top if np.isfinite(top) and top > 0 else 1.0
    byte = np.clip(np.rint(255 * np.nan_to_num(values) / top), 0, 255).astype(np.uint8)
    return {"nx": nx, "ny": ny, "max": top, "values": _b64(byte)}


def _budget(name: str, value: object) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise ArgumentError(f"{name} must be a positive integer, got {value!r}")
    return value


class PageRecorder(Recorder):
    """Makes a run's page data (:attr:`data`) while the run goes, thinned as the module says.

    Its frames are planned from the most samples the run may have (``simulation.steps + 1``),
    so what it keeps is bounded whatever the run's length; a run that converges early keeps
    the frames planned up to then and its last sample. The cells of a kept frame are the
    driving partition's, as the loop computed it (recomputed only for a :func:`replay`, whose
    samples between the first and the last carry no partition).
    """

    def __init__(
        self,
        scenario: str,
        *,
        robot_frames: int = ROBOT_FRAMES,
        cell_frames: int = CELL_FRAMES,
        cell_bytes: int = CELL_BYTES,
        cell_robots: int = CELL_ROBOTS,
    ) -> None:
        self.scenario = scenario
        self.robot_frames = _budget("robot_frames", robot_frames)
        self.cell_frames = _budget("cell_frames", cell_frames)
        self.cell_bytes = _budget("cell_bytes", cell_bytes)
        self.cell_robots = _budget("cell_robots", cell_robots)
        self.data: dict[str, Any] | None = None

    def begin(self, run: RunInfo) -> None:
        self._run = run
        planned = run.planned
        self._plan = planned[_frames(len(planned), run.n, self.robot_frames)]
        self._planned = {int(k): f for f, k in enumerate(self._plan.tolist())}
        self._limit = run.filter_config.speed_limit
        a = run.world.arena
        self._q = max(a.width, a.height) * QUANTUM
        self._origin = (a.xmin, a.ymin)
        self._partitioner: Any = None
        self._cell_plan: set[int] = set()
        self._kept: dict[str, list[Any]] = {
            k: [] for k in ("step", "t", "positions", "h", "speed", "flags", "heading")
        }
        self._cost: dict[str, list[float | None]] = {d: [] for d in run.definitions}
        self._cells: list[tuple[int, list[list[list[int]]]]] = []

    def _cells_of(self, sample: Sample) -> list[list[list[int]]]:
        part = sample.partition
        if part is None:
            run = self._run
            if self._partitioner is None:
                self._partitioner = make_partitioner(
                    run.world,
                    run.config.backend,
                    run.config.definition,
                    **run.config.partition_options(),
                )
            part = self._partitioner(sample.positions, run.access)
        return _int_rings(part.cells, self._origin, self._q)

    def record(self, sample: Sample) -> None:
        if sample.index not in self._planned and not sample.last:
            return
        kept = self._kept
        frame = len(kept["step"])
        n = len(sample.positions)
        kept["step"].append(sample.index)
        kept["t"].append(round(float(sample.time), 9))
        kept["positions"].append(sample.positions.astype("<f4"))
        kept["h"].append(np.where(np.isfinite(sample.h), sample.h, np.nan).astype("<f4"))
        flags = np.zeros(n, dtype=np.uint8)
        if sample.u is None:
            speed = np.full(n, np.nan)
        else:
            speed = np.linalg.norm(sample.u, axis=1)
            for bit, set_ in (
                (FLAG_INTERVENED, sample.intervened),
                (FLAG_FALLBACK, sample.fallback),
                (FLAG_CORRECTED, sample.corrected),
            ):
                if set_ is not None:
                    flags |= np.where(set_, bit, 0).astype(np.uint8)
            at_limit = speed >= self._limit * (1 - 1e-6)
            flags |= np.where(at_limit, FLAG_SPEED, 0).astype(np.uint8)
        kept["speed"].append(speed.astype("<f4"))
        kept["flags"].append(flags)
        if sample.poses is not None:
            kept["heading"].append(sample.poses[:, 2].astype("<f4"))
        for d, values in self._cost.items():
            c = sample.cost.get(d)
            values.append(None if c is None or not np.isfinite(c) else float(c))
        if frame == 0:
            first = self._cells_of(sample)
            size = max(1, len(str(first)))
            frames = len(self._plan)
            count = min(self.cell_frames, self.cell_bytes // size, frames)
            count = max(2, min(count, self.cell_robots // max(n, 1)))
            # count frames from the first to the last planned one (the last is always added)
            every = max(1, math.ceil((frames - 1) / (count - 1)))
            self._every = every
            self._cell_plan = set(range(0, frames, every))
            self._cells.append((0, first))
        elif frame in self._cell_plan or sample.last:
            self._cells.append((frame, self._cells_of(sample)))

    def end(self, run: RunEnd) -> None:
        info, kept = self._run, self._kept
        world = info.world
        a = world.arena
        n = info.n
        steps = np.asarray(kept["step"], dtype=np.intp)
        names = list(world.species_names)
        species_index = {s: i for i, s in enumerate(names)}
        robot_species = [species_index.get(s, 0) for s in info.species]

        def stack(key: str, dtype: str) -> NDArray[Any]:
            tail = (2,) if key == "positions" else ()
            return np.array(kept[key], dtype=dtype).reshape(len(steps), n, *tail)

        h = stack("h", "<f4")
        min_h: dict[str, list[float | None]] = {}
        for s in names:
            cols = [i for i, rs in enumerate(info.species) if rs == s]
            if not cols:
                continue
            m = np.fmin.reduce(h[:, np.asarray(cols, dtype=np.intp)].astype(float), axis=1)
            min_h[s] = [None if not np.isfinite(v) else round(float(v), 7) for v in m]
        self.data = {
            "format": FORMAT,
            "terracover_version": __version__,
            "scenario": self.scenario,
            "definition": info.config.definition,
            "backend": info.config.backend,
            "dt": info.config.dt,
            "steps": run.steps,
            "converged": bool(run.converged),
            "speed_limit": info.filter_config.speed_limit,
            "arena": [a.xmin, a.xmax, a.ymin, a.ymax],
            "terrains": [
                {
                    "name": t.name,
                    "components": [
                        {"name": c.name, "rings": _rings(c.geometry)} for c in t.components
                    ],
                }
                for t in world.terrains
            ],
            "species": [{"name": s.name, "terrains": list(s.terrains)} for s in world.species],
            "robots": {
                "n": n,
                "species": robot_species,
                "domain": [world.domains[int(d)].name for d in info.access],
            },
            "density": _density(world, DENSITY_PIXELS),
            "frames": {
                "stride": int(steps[1] - steps[0]) if len(steps) > 1 else 1,
                "step": steps.tolist(),
                "t": list(kept["t"]),
            },
            "positions": _b64(stack("positions", "<f4")),
            "h": _b64(h),
            "speed": _b64(stack("speed", "<f4")),
            "flags": _b64(stack("flags", "u1")),
            "heading": _b64(stack("heading", "<f4")) if info.unicycle else None,
            "cost": self._cost,
            "min_h": min_h,
            "cells": {
                "every": self._every,
                "frames": [f for f, _ in self._cells],
                "origin": list(self._origin),
                "quantum": self._q,
                "data": [c for _, c in self._cells],
            },
        }


def page_data(
    result: Result,
    scenario: str,
    *,
    robot_frames: int = ROBOT_FRAMES,
    cell_frames: int = CELL_FRAMES,
    cell_bytes: int = CELL_BYTES,
    cell_robots: int = CELL_ROBOTS,
) -> dict[str, Any]:
    """The viewer page's data of a run (JSON-ready), thinned as the module says.

    The same data :class:`PageRecorder` makes while the run goes (``terracover run``), from a
    finished run; the cells between the first and the last sample are recomputed.

    Parameters
    ----------
    result : Result
        A run of :func:`terracover.simulate`.
    scenario : str
        The scenario's name, the page's title.
    robot_frames, cell_frames, cell_bytes, cell_robots : int
        Budgets (see :data:`ROBOT_FRAMES`, :data:`CELL_FRAMES`, :data:`CELL_BYTES`,
        :data:`CELL_ROBOTS`).

    Raises
    ------
    ArgumentError
        ``result`` not a Result, or a budget not a positive integer.
    """
    if not isinstance(result, Result):
        raise ArgumentError(f"result must be a Result of simulate(), got {type(result).__name__}")
    recorder = PageRecorder(
        scenario,
        robot_frames=robot_frames,
        cell_frames=cell_frames,
        cell_bytes=cell_bytes,
        cell_robots=cell_robots,
    )
    replay(result, [recorder])
    assert recorder.data is not None
    return recorder.data
