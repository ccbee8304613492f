"""The ``grid`` backend: a raster of cell centres, owners by nearest capable robot.

Every raster cell carries the density's mass over it (:meth:`Density.box_masses
<terracover.world.density.Density.box_masses>`: the midpoint rule, exact for rasters) and the
terrain component that holds its centre. The owner of a raster cell is the nearest capable
robot; masses, first and second moments are sums of the raster cells' weights.

How it is computed: the Voronoi cells of each piece's robots
(:func:`terracover.partition.voronoi.voronoi_rings`) are rasterised row by row. A convex cell
covers one run of raster centres per row, bounded by where its edges cross the row; an edge is
shared by two cells and its crossing is computed from its lower endpoint for both, so adjacent
runs meet exactly and every centre is covered once. The moments of a run are differences of
per-atom row prefix sums of the weights (computed once), so a step costs time in the number of
runs, not of raster cells; the per-cell labels are filled in only when asked for. Where the
triangulation cannot be used, owners come from a KD-tree over the raster centres instead.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy.spatial import cKDTree
from shapely.geometry.base import BaseGeometry

from terracover.errors import ArgumentError
from terracover.partition.base import (
    Partition,
    Partitioner,
    access_groups,
    cell_statistics,
    merge_sites,
)
from terracover.partition.kinetic import Triangulations, site_ids, steady_subset
from terracover.partition.limited import masked_labels
from terracover.partition.pieces import OUTSIDE, PieceIndex
from terracover.partition.raster import OwnerRaster, check_shape, pixel_boxes, pixel_of
from terracover.partition.voronoi import Rings
from terracover.world.world import World

__all__ = ["DEFAULT_SHAPE", "GridPartition", "GridPartitioner"]

#: Raster cells ``(nx, ny)`` used when none are given: about 4 mm on the Robotarium's arena.
DEFAULT_SHAPE = (800, 500)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


def _nearest(sites: NDArray[np.float64], points: NDArray[np.float64]) -> NDArray[np.intp]:
    """Index of the site nearest to each point; ties go the same way whatever the sites' order.

    The KD-tree breaks exact ties (raster centres on a bisector, common for symmetric teams) by
    input order, so it is built on the sites sorted by coordinates and mapped back.
    """
    order = np.lexsort((sites[:, 1], sites[:, 0]))
    _, nearest = cKDTree(sites[order]).query(points)
    return order[nearest].astype(np.intp)


@dataclass(frozen=True, eq=False)
class GridPartition(Partition):
    """A partition of the ``grid`` backend: cells are sets of raster cells.

    ``raster_shape`` and ``extent`` are those of the partitioner's raster. The fragment of each
    raster cell (``labels``) is filled in only when first asked for (``label_source`` is then a
    function); the moments never need it.
    """

    label_source: NDArray[np.intp] | Callable[[], NDArray[np.intp]] | None = field(
        default=None, repr=False
    )

    @cached_property
    def labels(self) -> NDArray[np.intp]:
        """Fragment of each raster cell, row-major from ``ymin``, ``-1`` for none."""
        src = self.label_source
        out = src() if callable(src) else src
        if out is None:
            nx, ny = self._shape
            return np.full(nx * ny, -1, dtype=np.intp)
        return out

    @property
    def _shape(self) -> tuple[int, int]:
        if self.raster_shape is None or self.extent is None:
            raise ArgumentError("this grid partition has no raster shape or extent")
        return self.raster_shape

    @cached_property
    def _own_raster(self) -> OwnerRaster:
        nx, ny = self._shape
        labels = self.labels
        robot = self.fragment_robot
        if len(labels) and labels.max() >= len(robot):  # fragments nobody owns
            robot = np.concatenate([robot, np.full(labels.max() + 1 - len(robot), -1)])
        owner = np.where(labels >= 0, robot[np.maximum(labels, 0)], -1) if len(robot) else labels
        assert self.extent is not None
        return OwnerRaster(owner.astype(np.intp).reshape(ny, nx), self.extent)

    def raster(self, shape: tuple[int, int] | None = None) -> OwnerRaster:
        """:meth:`Partition.raster`: the partition's own raster, unless another shape is asked.

        The own raster (``shape`` omitted or equal to :attr:`raster_shape`) is returned as it
        is, no sampling; other shapes sample :meth:`owner` at their raster cells' centres.
        """
        if shape is None or check_shape(shape) == self._shape:
            return self._own_raster
        return super().raster(shape)

    def _owner(self, points: NDArray[np.float64]) -> NDArray[np.intp]:
        assert self.extent is not None
        pixel = pixel_of(points, self.extent, self._shape)
        own = self._own_raster.owner.ravel()
        return np.where(pixel >= 0, own[np.maximum(pixel, 0)], -1).astype(np.intp)

    def _cells(self) -> tuple[BaseGeometry, ...]:
        nx, ny = self._shape
        assert self.extent is not None and self.owners is not None
        boxes, frag = pixel_boxes(self.labels.reshape(ny, nx), self.extent)
        rows_frag = self.owners[:, 0].astype(np.intp)
        rows_robot = self.owners[:, 1].astype(np.intp)
        out = []
        for i in range(self.n):
            mine = boxes[np.isin(frag, rows_frag[rows_robot == i])]
            out.append(shapely.union_all(mine) if len(mine) else shapely.Polygon())
        return tuple(out)


@dataclass(frozen=True, eq=False)
class _Runs:
    """Runs of raster centres: row ``row``, columns ``lo .. hi - 1``, owned by cell ``cell``."""

    row: IntArray
    lo: IntArray
    hi: IntArray
    cell: IntArray


@dataclass(eq=False)
class _PieceOwners:
    """Who owns the raster cells of one piece: runs of cells, or one label per raster cell."""

    pixels: IntArray
    offset: int
    runs: _Runs | None = None
    labels: IntArray | None = None  # fragment per pixel of ``pixels`` (KD-tree fallback)
    single: bool = False


class GridPartitioner(Partitioner):
    """Raster partitions; see the module docstring.

    Parameters
    ----------
    world : World
    definition : {"capable", "paper"}
    shape : (int, int)
        Raster cells along x and y.
    """

    backend = "grid"

    #: The keyword options of this backend (see :func:`make_partitioner`).
    OPTIONS = ("shape",)

    def __init__(
        self, world: World, definition: str = "capable", *, shape: tuple[int, int] = DEFAULT_SHAPE
    ) -> None:
        super().__init__(world, definition)
        nx, ny = check_shape(shape)
        self.shape = (nx, ny)
        a = world.arena
        self._h = (a.width / nx, a.height / ny)
        hx, hy = self._h
        xs = a.xmin + hx * (np.arange(nx) + 0.5)
        ys = a.ymin + hy * (np.arange(ny) + 0.5)
        X, Y = np.meshgrid(xs, ys)  # (ny, nx): row = y, the image convention
        self.points = np.column_stack([X.ravel(), Y.ravel()])
        atom = np.full(len(self.points), -1, dtype=np.intp)
        for k, comp in enumerate(world.atoms):
            free = atom < 0
            inside = shapely.contains_xy(comp.geometry, self.points[free, 0], self.points[free, 1])
            atom[np.flatnonzero(free)[inside]] = k
        lost = atom < 0  # centres exactly on a boundary, or in a sliver between polylines
        if lost.any():
            atom[lost] = world.atom_at(self.points[lost])
        self.atom = atom
        self._by_atom = [np.flatnonzero(atom == k) for k in range(len(world.atoms))]
        self._box = (a.xmin, a.ymin, a.xmax, a.ymax)
        self._density_changed()
        self._index: dict[tuple[int, ...], PieceIndex] = {}
        self._triangulations = Triangulations()
        self._robots: dict[tuple[int, ...], IntArray] = {}

    def _density_changed(self) -> None:
        hx, hy = self._h
        self.weight = self.world.density.box_masses(self.points, hx, hy)
        self._atom_mass = np.bincount(self.atom, self.weight, minlength=len(self.world.atoms))
        self._prefix: dict[int, FloatArray] = {}

    def labels_image(self, labels: NDArray[np.intp]) -> NDArray[np.intp]:
        """Reshape per-raster-cell labels to an image ``(ny, nx)``, row 0 at ``ymin``."""
        return labels.reshape(self.shape[1], self.shape[0])

    # ------------------------------------------------------------------ raster sums

    def _atom_prefix(self, a: int) -> FloatArray:
        """``(6, ny, nx + 1)`` row prefix sums of ``w * [1, x, y, xx, xy, yy]`` on atom ``a``."""
        if a not in self._prefix:
            nx, ny = self.shape
            w = np.where(self.atom == a, self.weight, 0.0)
            x, y = self.points[:, 0], self.points[:, 1]
            vals = np.stack([w, w * x, w * y, w * x * x, w * x * y, w * y * y])
            out = np.zeros((6, ny, nx + 1))
            np.cumsum(vals.reshape(6, ny, nx), axis=2, out=out[:, :, 1:])
            self._prefix[a] = out
        return self._prefix[a]

    def _run_sums(self, runs: _Runs, atoms: tuple[int, ...], k: int) -> FloatArray:
        """``(6, k)``: sums of the runs' raster weights on ``atoms``, per cell."""
        out = np.zeros((6, k))
        for a in atoms:
            pre = self._atom_prefix(a)
            vals = pre[:, runs.row, runs.hi] - pre[:, runs.row, runs.lo]
            for j in range(6):
                out[j] += np.bincount(runs.cell, vals[j], minlength=k)
        return out

    def _pixel_sums(self, frag: IntArray, pixels: IntArray, k: int) -> FloatArray:
        w, q = self.weight[pixels], self.points[pixels]
        vals = (
            w,
            w * q[:, 0],
            w * q[:, 1],
            w * q[:, 0] ** 2,
            w * q[:, 0] * q[:, 1],
            w * q[:, 1] ** 2,
        )
        return np.stack([np.bincount(frag, v, minlength=k) for v in vals])

    # ------------------------------------------------------------------ rasterising cells

    def _runs(self, rings: Rings) -> _Runs | None:
        """The runs of raster centres each cell covers; ``None`` if they do not tile the raster."""
        nx, ny = self.shape
        hx, hy = self._h
        x0, y0 = self._box[0], self._box[1]
        v = rings.coords
        w = v[rings.next]
        dy = w[:, 1] - v[:, 1]
        e = np.flatnonzero(dy != 0.0)
        up = dy[e] > 0.0  # counter-clockwise: rising edges bound a cell on the right
        a = np.where(up[:, None], v[e], w[e])  # lower endpoint
        b = np.where(up[:, None], w[e], v[e])
        # Rows whose centre y_r lies in [a_y, b_y): each row meets a convex cell's boundary once
        # on each side.
        r0 = np.clip(np.ceil((a[:, 1] - y0) / hy - 0.5), 0, ny).astype(np.intp)
        r1 = np.clip(np.ceil((b[:, 1] - y0) / hy - 0.5), 0, ny).astype(np.intp)
        n = np.maximum(r1 - r0, 0)
        total = int(n.sum())
        edge = np.repeat(np.arange(len(e)), n)
        row = np.repeat(r0 - (np.cumsum(n) - n), n) + np.arange(total)
        yr = y0 + hy * (row + 0.5)
        ae, be = a[edge], b[edge]
        x = ae[:, 0] + (yr - ae[:, 1]) * ((be[:, 0] - ae[:, 0]) / (be[:, 1] - ae[:, 1]))
        col = np.ceil((x - x0) / hx - 0.5)
        cell = rings.ring[e][edge]
        right = up[edge]
        if rings.other is not None and rings.points is not None:
            # A raster centre on (or within rounding of) an edge is a tie between the edge's two
            # sites: give it to the nearer, the lower index on a tie, as the KD-tree fallback
            # does. Both cells of the edge decide alike, so their runs still meet.
            m = np.rint((x - x0) / hx - 0.5)
            near = np.abs(x0 + hx * (m + 0.5) - x) <= 1e-6 * hx
            if near.any():
                t = np.flatnonzero(near)
                own, far = cell[t], rings.other[e][edge[t]]
                left = np.where(right[t], own, far)
                rite = np.where(right[t], far, own)
                q = np.column_stack([x0 + hx * (m[t] + 0.5), yr[t]])
                dl = ((q - rings.points[left]) ** 2).sum(axis=1)
                dr = ((q - rings.points[rite]) ** 2).sum(axis=1)
                goes_right = (dr < dl) | ((dr == dl) & (rite < left))
                col[t] = np.where(goes_right, m[t], m[t] + 1)
        col = np.clip(col, 0, nx).astype(np.intp)
        key = (cell * ny + row) * 2 + right
        order = np.argsort(key)
        key, col = key[order], col[order]
        if len(key) % 2 or not ((key[0::2] % 2 == 0).all() and (key[1::2] == key[0::2] + 1).all()):
            return None  # a row met a cell other than once on each side
        pair = key[0::2] // 2
        lo, hi = col[0::2], col[1::2]
        runs = _Runs(pair % ny, lo, np.maximum(hi, lo), pair // ny)
        # The cells tile the plane, so the runs tile every row.
        if not (np.bincount(runs.row, runs.hi - runs.lo, minlength=ny) == nx).all():
            return None
        return runs

    def _fill(self, runs: _Runs, offset: int) -> IntArray:
        """Fragment per raster cell (``offset + cell``) from runs that tile the raster."""
        nx = self.shape[0]
        length = runs.hi - runs.lo
        out = np.empty(len(self.points), dtype=np.intp)
        start = runs.row * nx + runs.lo
        idx = np.repeat(start - (np.cumsum(length) - length), length) + np.arange(length.sum())
        out[idx] = np.repeat(offset + runs.cell, length)
        return out

    def _piece_index(self, atoms: tuple[int, ...]) -> PieceIndex:
        if atoms not in self._index:
            geom = shapely.unary_union([self.world.atoms[k].geometry for k in atoms])
            self._index[atoms] = PieceIndex(geom, self._box)
        return self._index[atoms]

    # ------------------------------------------------------------------ partitions

    def _compute(self, positions: NDArray[np.float64], access: NDArray[np.intp]) -> Partition:
        reach = self.world.domain_atoms[access]
        if self.definition == "capable":
            rows, sums, labels = self._capable(positions, reach)
        else:
            rows, sums, labels = self._paper(positions, reach)
        return self._partition(positions, access, rows, sums, labels)

    def _partition(
        self,
        positions: NDArray[np.float64],
        access: NDArray[np.intp],
        rows: FloatArray,
        sums: FloatArray,
        labels: IntArray | Callable[[], IntArray],
    ) -> GridPartition:
        """The partition of fragments with raster ``sums`` ``(6, k)``, owners ``rows``."""
        reach = self.world.domain_atoms[access]
        n_frag = sums.shape[1]
        second = np.stack([sums[3], sums[4], sums[4], sums[5]], axis=-1).reshape(n_frag, 2, 2)
        first = np.stack([sums[1], sums[2]], axis=-1)
        m, c, h, empty = cell_statistics(positions, sums[0], first, second, rows)
        a = self.world.arena
        return GridPartition(
            definition=self.definition,
            backend=self.backend,
            positions=positions,
            access=access,
            mass=m,
            centroid=c,
            cost=h,
            empty=empty,
            accessible_mass=float(self._atom_mass[reach.any(axis=0)].sum()),
            owners=rows,
            extent=(a.xmin, a.xmax, a.ymin, a.ymax),
            raster_shape=self.shape,
            label_source=labels,
        )

    def _limited(
        self, positions: NDArray[np.float64], access: NDArray[np.intp], radius: FloatArray
    ) -> Partition:
        # The raster partition cut to the discs: by the lemma of terracover.partition.limited,
        # what each robot computes from the robots within its radius.
        part = self._compute(positions, access)
        assert isinstance(part, GridPartition) and part.owners is not None
        labels, sums = masked_labels(
            self.points, self.weight, part.labels, part.owners, positions, radius
        )
        return self._partition(positions, access, part.owners, sums, labels)

    def _cells_of(self, atoms: tuple[int, ...]) -> NDArray[np.intp]:
        return np.concatenate([self._by_atom[k] for k in atoms])

    def _capable(
        self, positions: NDArray[np.float64], reach: NDArray[np.bool_]
    ) -> tuple[FloatArray, FloatArray, Callable[[], IntArray]]:
        groups = access_groups(reach)
        sizes = [len(robots) for _, robots in groups]
        done: list[tuple[IntArray, IntArray, Rings]] = []
        parts: dict[int, tuple[IntArray, IntArray, int, _PieceOwners, FloatArray]] = {}
        # Smaller robot sets first: a piece leaves out the robots whose cells in the diagram of
        # a subset of its robots miss it (see ExactPartitioner._cull).
        for g in sorted(range(len(groups)), key=lambda g: (sizes[g], g)):
            atoms, robots = groups[g]
            index = self._piece_index(atoms)
            culled = _cull(robots, index, done, reach.shape[0])
            # As in ExactPartitioner._capable: a steady set lets the triangulation carry over.
            robots = steady_subset(self._robots.get(atoms), culled, robots)
            self._robots[atoms] = robots
            sites, site_of = merge_sites(positions[robots])
            order = np.lexsort((sites[:, 1], sites[:, 0]))
            rank = np.empty_like(order)
            rank[order] = np.arange(len(order))
            sites, site_of = sites[order], rank[site_of]
            owners, sums, rings = self._owners(atoms, sites, site_ids(robots, site_of))
            if rings is not None:
                done.append((robots, site_of, rings))
            parts[g] = (robots, site_of, len(sites), owners, sums)
        rows, sums_all, owned = [], [], []
        offset = 0
        for g in range(len(groups)):
            robots, site_of, k, owners, sums = parts[g]
            count = np.bincount(site_of, minlength=k)
            rows.append(np.column_stack([offset + site_of, robots, 1.0 / count[site_of]]))
            sums_all.append(sums)
            owners.offset = offset
            owned.append(owners)
            offset += k
        rows_arr = np.concatenate(rows).astype(float) if rows else np.empty((0, 3))
        total = np.concatenate(sums_all, axis=1) if sums_all else np.zeros((6, 0))

        def labels() -> IntArray:
            out = np.full(len(self.points), -1, dtype=np.intp)
            for o in owned:
                if o.single:
                    out[o.pixels] = o.offset
                elif o.runs is not None:
                    out[o.pixels] = self._fill(o.runs, o.offset)[o.pixels]
                elif o.labels is not None:
                    out[o.pixels] = o.offset + o.labels
            return out

        return rows_arr, total, labels

    def _owners(
        self, atoms: tuple[int, ...], sites: FloatArray, ids: IntArray | None
    ) -> tuple[_PieceOwners, FloatArray, Rings | None]:
        """Who owns the piece's raster cells among ``sites`` (sorted; each the robot ``ids``,
        if not merged), and the sums per site."""
        pixels = self._cells_of(atoms)
        k = len(sites)
        if k == 1:
            return (
                _PieceOwners(pixels, 0, single=True),
                self._pixel_sums(np.zeros(len(pixels), dtype=np.intp), pixels, 1),
                None,
            )
        rings = self._triangulations.rings(atoms, ids, sites, self._box)
        runs = self._runs(rings) if rings is not None else None
        if runs is None:
            near = _nearest(sites, self.points[pixels])
            return _PieceOwners(pixels, 0, labels=near), self._pixel_sums(near, pixels, k), None
        return _PieceOwners(pixels, 0, runs=runs), self._run_sums(runs, atoms, k), rings

    def _paper(
        self, positions: NDArray[np.float64], reach: NDArray[np.bool_]
    ) -> tuple[FloatArray, FloatArray, Callable[[], IntArray]]:
        # A fragment per (site, atom): the raster cells of that atom the site is nearest to.
        n_atoms = reach.shape[1]
        sites, site_of = merge_sites(positions)
        order = np.lexsort((sites[:, 1], sites[:, 0]))
        rank = np.empty_like(order)
        rank[order] = np.arange(len(order))
        sorted_sites = sites[order]
        k = len(sites)
        runs = None
        if k > 1:
            ids = site_ids(np.arange(len(positions)), rank[site_of])
            rings = self._triangulations.rings("team", ids, sorted_sites, self._box)
            runs = self._runs(rings) if rings is not None else None
        # Robot i owns fragment (site_of[i], a) for each atom a it reaches, shared with the other
        # robots at its site that reach a too.
        robot, atom = np.nonzero(reach)
        frag = site_of[robot] * n_atoms + atom
        count = np.bincount(frag, minlength=k * n_atoms)
        rows = np.column_stack([frag, robot, 1.0 / count[frag]]).astype(float)
        owned = np.zeros(k * n_atoms, dtype=bool)
        owned[frag] = True
        sums = np.zeros((6, k * n_atoms))
        nearest: IntArray | None = None
        if k == 1:
            nearest = np.zeros(len(self.points), dtype=np.intp)
        elif runs is None:
            nearest = _nearest(sites, self.points)
        if nearest is not None:
            sums = self._pixel_sums(
                nearest * n_atoms + self.atom, np.arange(len(self.points)), k * n_atoms
            )
        else:
            assert runs is not None
            site_runs = _Runs(runs.row, runs.lo, runs.hi, order[runs.cell])
            for a in range(n_atoms):
                s = self._run_sums(site_runs, (a,), k)
                sums[:, a::n_atoms] = s
        # Raster cells won by a site whose robots cannot reach them belong to nobody.
        sums[:, ~owned] = 0.0

        def labels() -> IntArray:
            if nearest is not None:
                near = nearest
            else:
                assert runs is not None
                near = order[self._fill(runs, 0)]
            out = near * n_atoms + self.atom
            out[~owned[out]] = -1
            return out

        return rows, sums, labels


def _cull(
    robots: IntArray, index: PieceIndex, done: list[tuple[IntArray, IntArray, Rings]], n: int
) -> IntArray:
    """``robots`` less those whose cell in an earlier diagram of a subset misses the piece."""
    mine = np.zeros(n, dtype=bool)
    mine[robots] = True
    best = None
    for d in done:
        if mine[d[0]].all() and (best is None or len(d[0]) > len(best[0])):
            best = d
    if best is None:
        return robots
    out = index.classify(best[2].bounds) == OUTSIDE
    if not out.any():
        return robots
    drop = np.zeros(n, dtype=bool)
    drop[best[0][out[best[1]]]] = True
    return robots[~drop[robots]]
