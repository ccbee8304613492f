"""The ``exact`` backend: Voronoi polygons clipped to the accessible polygons.

Under ``capable`` there is one Voronoi diagram per *piece* (atoms reached by the same set of
robots), built as flat arrays of rings (:func:`terracover.partition.voronoi.voronoi_rings`, the
dual of Qhull's Delaunay triangulation; GEOS's checked diagram where Qhull cannot be used).
Each piece keeps a raster of tiles that are inside it, outside it or on its boundary
(:class:`PieceIndex`): a cell whose bounding box covers only inside tiles lies in the piece and
is integrated straight from its ring; one that covers only outside tiles is dropped; for the
rest, the piece's rings near the cell (:class:`~terracover.partition.ringtree.RingTree`) are
clipped by the cell's bisectors (:func:`~terracover.partition.clip.clip_rings`) and integrated
as closed polylines; shapely polygons of those cells are cut only when asked for (or, for
densities without x-primitives and for GEOS's cells, cut at once). Robots whose cells in the
diagram of a smaller robot set miss a piece cannot own any of it and are left out of its
diagram. Under ``paper`` there is one diagram for the whole team, each cell cut to its robot's
accessible domain the same way.

Moments are integrated on the cell boundaries
(:mod:`terracover.partition.quadrature`; Green's theorem for Gaussians), so the only
approximation is the terrain polylines and the edge quadrature.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache, cached_property, partial

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy.spatial import cKDTree
from shapely.geometry.base import BaseGeometry

from terracover.errors import PartitionError
from terracover.partition.arcs import leaving_rings
from terracover.partition.base import (
    Partition,
    Partitioner,
    access_groups,
    cell_statistics,
    merge_sites,
)
from terracover.partition.clip import clip_rings
from terracover.partition.kinetic import Triangulations, site_ids, steady_subset
from terracover.partition.limited import Discs, disc_radii
from terracover.partition.pieces import INSIDE, MIXED, OUTSIDE, PieceIndex
from terracover.partition.quadrature import (
    EDGE_PER_ARENA,
    EDGE_PER_LENGTH_SCALE,
    Moments,
    oriented_ring_moments,
    polygon_moments,
    ring_moments,
)
from terracover.partition.static_edges import StaticEdges
from terracover.partition.voronoi import Rings, rings_from_polygons
from terracover.world.density import Density
from terracover.world.world import World

__all__ = ["ExactPartition", "ExactPartitioner", "voronoi_cells"]


@dataclass(frozen=True, eq=False)
class ExactPartition(Partition):
    """A partition of the ``exact`` backend: cells are clipped Voronoi polygons.

    The fragments (pieces of cells, one per site and piece) are cut only when first asked for
    (``fragment_source`` is then a function); the moments never need them.
    """

    fragment_source: NDArray[np.object_] | Callable[[], NDArray[np.object_]] | None = field(
        default=None, repr=False
    )

    @cached_property
    def fragments(self) -> NDArray[np.object_]:
        """The pieces of cells as shapely geometries, made on first use."""
        src = self.fragment_source
        out = src() if callable(src) else src
        return np.empty(0, dtype=object) if out is None else out

    def _cells(self) -> tuple[BaseGeometry, ...]:
        # Clipping can leave lines and points where a Voronoi cell only touches a piece; they
        # have no area and are dropped, so that cells are polygonal (overlay refuses mixed
        # dimensions).
        if self.owners is None:
            return tuple(shapely.Polygon() for _ in range(self.n))
        frag = self.owners[:, 0].astype(np.intp)
        robot = self.owners[:, 1].astype(np.intp)
        parts, row = shapely.get_parts(self.fragments[frag], return_index=True)
        polygonal = shapely.get_type_id(parts) == 3  # get_parts leaves no multi-part geometry
        parts, owner = parts[polygonal], robot[row[polygonal]]
        count = np.bincount(owner, minlength=self.n)
        out = np.empty(self.n, dtype=object)
        out[:] = [shapely.Polygon()] * self.n
        # Most robots hold one polygon (three in four at 1,000 robots on paper-exp2): it is
        # their cell; the others' polygons are united.
        single = count[owner] == 1
        out[owner[single]] = parts[single]
        many = np.flatnonzero(count > 1)
        if len(many):
            order = np.argsort(owner, kind="stable")
            start = np.concatenate([[0], np.cumsum(count)])
            for i in many:
                out[i] = shapely.unary_union(parts[order[start[i] : start[i + 1]]])
        return tuple(out)

    def _owner(self, points: NDArray[np.float64]) -> NDArray[np.intp]:
        # Cells in index order, each tested (prepared, boundary included) only on the points of
        # its bounding box that no lower-indexed cell holds: ties go to the lowest index.
        out = np.full(len(points), -1, dtype=np.intp)
        x, y = points[:, 0], points[:, 1]
        for i, cell in enumerate(self.cells):
            if cell.is_empty:
                continue
            x0, y0, x1, y1 = cell.bounds
            todo = np.flatnonzero((out < 0) & (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1))
            if len(todo):
                shapely.prepare(cell)
                out[todo[shapely.intersects_xy(cell, x[todo], y[todo])]] = i
        return out


def voronoi_cells(sites: NDArray[np.float64], extent: BaseGeometry) -> NDArray[np.object_]:
    """Voronoi cells of distinct ``sites`` covering ``extent`` (a box), one per site, in order.

    One site owns the whole extent (GEOS returns nothing for fewer than two sites). GEOS's
    diagram is checked (:func:`_is_voronoi`) and, where it is wrong, replaced by cells clipped
    half-plane by half-plane: GEOS 3.14 returns wrong, overlapping cells for many teams with
    cocircular sites, e.g. every team that is mirror-symmetric about an axis.
    """
    if len(sites) == 1:
        return np.array([extent], dtype=object)
    # GEOS sees the sites in a canonical order, so the cells do not depend on the robots' order.
    order = np.lexsort((sites[:, 1], sites[:, 0]))
    cells = np.empty(len(sites), dtype=object)
    cells[order] = _voronoi_sorted(sites[order], extent)
    return cells


def _voronoi_sorted(sites: NDArray[np.float64], extent: BaseGeometry) -> NDArray[np.object_]:
    try:
        diagram = shapely.voronoi_polygons(
            shapely.multipoints(sites), extend_to=extent, ordered=True
        )
        cells = shapely.get_parts(diagram)
        if len(cells) == len(sites) and _is_voronoi(cells, sites, extent):
            return cells
    except shapely.errors.GEOSException:
        pass
    return np.array([_halfplane_cell(sites, i, extent) for i in range(len(sites))], dtype=object)


def _is_voronoi(
    cells: NDArray[np.object_], sites: NDArray[np.float64], extent: BaseGeometry
) -> bool:
    """Whether ``cells`` are the Voronoi cells of ``sites`` in ``extent``.

    Every vertex of cell ``i`` must be no farther from site ``i`` than from any site (so the
    valid polygon lies in the convex Voronoi region of ``i``) and inside the extent's box; and
    the cells' areas must add up to the extent's. Then each cell is its Voronoi region.
    """
    if not shapely.is_valid(cells).all():
        return False
    area = float(extent.area)
    if abs(float(shapely.area(cells).sum()) - area) > 1e-9 * area:
        return False
    coords, owner = shapely.get_coordinates(cells, return_index=True)
    xmin, ymin, xmax, ymax = extent.bounds
    slack = 1e-9 * max(xmax - xmin, ymax - ymin)
    if not (
        (coords[:, 0] >= xmin - slack).all()
        and (coords[:, 0] <= xmax + slack).all()
        and (coords[:, 1] >= ymin - slack).all()
        and (coords[:, 1] <= ymax + slack).all()
    ):
        return False
    own = np.linalg.norm(coords - sites[owner], axis=1)
    nearest, _ = cKDTree(sites).query(coords)
    return bool((own <= nearest + slack).all())


def _halfplane_cell(sites: NDArray[np.float64], i: int, extent: BaseGeometry) -> shapely.Polygon:
    """The Voronoi cell of ``sites[i]`` in the box ``extent``: the box clipped by every bisector.

    Vertices within rounding of a bisector count as on it (cocircular sites put several
    bisectors through one vertex), and the convex cell is returned as the convex hull of its
    vertices, which is always a valid polygon.
    """
    xmin, ymin, xmax, ymax = extent.bounds
    poly = np.array([[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax]])
    scale = max(xmax - xmin, ymax - ymin)
    p = sites[i]
    for j in range(len(sites)):
        if j == i:
            continue
        # Keep the points q nearer to p than to sites[j]: (q - mid) . d <= 0.
        d = sites[j] - p
        s = (poly - 0.5 * (p + sites[j])) @ d
        s[np.abs(s) <= 1e-13 * scale * np.linalg.norm(d)] = 0.0
        if (s <= 0.0).all():
            continue
        nxt, s_nxt = np.roll(poly, -1, axis=0), np.roll(s, -1)
        keep = s <= 0.0
        cross = ((s < 0.0) & (s_nxt > 0.0)) | ((s > 0.0) & (s_nxt < 0.0))
        t = np.where(cross, s / np.where(cross, s - s_nxt, 1.0), 0.0)
        hit = poly + t[:, None] * (nxt - poly)
        # Sutherland-Hodgman: each vertex if kept, then the crossing of its outgoing edge.
        out = np.concatenate([poly[:, None], hit[:, None]], axis=1).reshape(-1, 2)
        poly = out[np.column_stack([keep, cross]).ravel()]
    return shapely.convex_hull(shapely.multipoints(poly))


def _clip(cells: NDArray[np.object_], region: BaseGeometry) -> NDArray[np.object_]:
    """``cells ∩ region``, intersecting only the cells that are not already inside."""
    shapely.prepare(region)
    out = cells.copy()
    crossing = ~shapely.within(cells, region)
    if crossing.any():
        out[crossing] = shapely.intersection(cells[crossing], region)
    return out


class ExactPartitioner(Partitioner):
    """Exact-geometry partitions; see the module docstring.

    Parameters
    ----------
    world : World
    definition : {"capable", "paper"}
    max_edge : float, optional
        Longest boundary sub-edge of the quadrature (m); default ``min(L / 32, 0.2 s)`` with
        ``L`` the arena's longer side and ``s`` the density's length scale (the Robotarium's
        0.1 m cap on its 3.2 m arena, so that a world scaled by any factor is integrated alike).
    order : int
        Gauss-Legendre points per sub-edge.
    """

    backend = "exact"

    #: The keyword options of this backend (see :func:`make_partitioner`).
    OPTIONS = ("max_edge", "order")

    def __init__(
        self,
        world: World,
        definition: str = "capable",
        *,
        max_edge: float | None = None,
        order: int = 4,
    ) -> None:
        super().__init__(world, definition)
        if max_edge is None:
            longer = max(world.arena.width, world.arena.height)
            max_edge = min(
                longer * EDGE_PER_ARENA, EDGE_PER_LENGTH_SCALE * world.density.length_scale
            )
        self.max_edge = max_edge
        self.order = order
        a = world.arena
        pad = max(a.width, a.height)
        self._extent = shapely.box(a.xmin - pad, a.ymin - pad, a.xmax + pad, a.ymax + pad)
        self._box = (a.xmin, a.ymin, a.xmax, a.ymax)
        self._pieces: dict[tuple[int, ...], BaseGeometry] = {}
        self._index: dict[tuple[int, ...], PieceIndex] = {}
        # The pieces' rings, numbered once: their whole edges' sums are kept across steps.
        self._static = StaticEdges()
        self._static_first: dict[tuple[int, ...], int] = {}
        self._piece_moments: dict[tuple[int, ...], Moments] = {}
        self._triangulations = Triangulations()
        self._robots: dict[tuple[int, ...], NDArray[np.intp]] = {}
        self._density_changed()

    def _density_changed(self) -> None:
        world = self.world
        # Clipped cells are integrated by Green's theorem only: it needs the x-primitives.
        self._green = world.density.x_primitives(np.zeros(1), np.zeros(1)) is not None
        atoms = np.array([t.geometry for t in world.atoms], dtype=object)
        self._atom_mass = polygon_moments(
            atoms, world.density, max_edge=self.max_edge, order=self.order
        ).mass
        self._piece_moments = {}

    def _piece(self, atoms: tuple[int, ...]) -> BaseGeometry:
        if atoms not in self._pieces:
            geom = shapely.unary_union([self.world.atoms[k].geometry for k in atoms])
            shapely.prepare(geom)
            self._pieces[atoms] = geom
        return self._pieces[atoms]

    def _piece_index(self, atoms: tuple[int, ...]) -> PieceIndex:
        if atoms not in self._index:
            index = PieceIndex(self._piece(atoms), self._box)
            self._index[atoms] = index
            self._static_first[atoms] = self._static.add(index.tree.successor)
        return self._index[atoms]

    def _whole_piece(self, atoms: tuple[int, ...]) -> Moments:
        if atoms not in self._piece_moments:
            self._piece_moments[atoms] = self._moments(np.array([self._piece(atoms)], dtype=object))
        return self._piece_moments[atoms]

    def _moments(self, geoms: NDArray[np.object_]) -> Moments:
        return polygon_moments(geoms, self.world.density, max_edge=self.max_edge, order=self.order)

    def _compute(
        self,
        positions: NDArray[np.float64],
        access: NDArray[np.intp],
        half: NDArray[np.float64] | None = None,
    ) -> Partition:
        """The partition; with ``half`` (each robot's disc radius), its cells cut to the discs."""
        reach = self.world.domain_atoms[access]
        fragments: FragmentSource | NDArray[np.object_]
        try:
            if self.definition == "capable":
                fragments, mom, owners = self._capable(positions, reach, half)
            else:
                fragments, mom, owners = self._paper(positions, access, reach, half)
        except shapely.errors.GEOSException as exc:
            raise PartitionError(f"clipping the Voronoi cells failed: {exc}") from exc
        if half is not None:
            # The cells' polygons cut to the discs' polygons, when asked for.
            whole, k = fragments, len(mom.mass)

            def fragments() -> NDArray[np.object_]:
                discs = Discs.of_fragments(positions, half, owners, k)
                return discs.polygons(whole() if callable(whole) else whole)

            if not self._green:
                mom = self._moments(fragments())
        return self._partition(positions, access, fragments, mom, owners)

    def _limited(
        self, positions: NDArray[np.float64], access: NDArray[np.intp], radius: NDArray[np.float64]
    ) -> Partition:
        # The centralised cells cut to the discs (terracover.partition.limited).
        return self._compute(positions, access, disc_radii(radius, self.world.arena))

    def _partition(
        self,
        positions: NDArray[np.float64],
        access: NDArray[np.intp],
        fragments: FragmentSource | NDArray[np.object_],
        mom: Moments,
        owners: NDArray[np.float64],
    ) -> ExactPartition:
        """The partition of fragments with moments ``mom`` and owner rows ``owners``."""
        reach = self.world.domain_atoms[access]
        mass, centroid, cost, empty = cell_statistics(
            positions, mom.mass, mom.first, mom.second, owners
        )
        a = self.world.arena
        return ExactPartition(
            definition=self.definition,
            backend=self.backend,
            positions=positions,
            access=access,
            mass=mass,
            centroid=centroid,
            cost=cost,
            empty=empty,
            accessible_mass=float(self._atom_mass[reach.any(axis=0)].sum()),
            owners=owners,
            extent=(a.xmin, a.xmax, a.ymin, a.ymax),
            fragment_source=fragments,
        )

    def _capable(
        self,
        positions: NDArray[np.float64],
        reach: NDArray[np.bool_],
        half: NDArray[np.float64] | None = None,
    ) -> tuple[FragmentSource, Moments, NDArray[np.float64]]:
        groups = access_groups(reach)
        # Smaller robot sets first, so that a piece can leave out the robots whose cells in the
        # diagram of a subset of its robots miss it.
        sizes = [len(robots) for _, robots in groups]
        done: list[_Diagram] = []
        pieces: list[_PieceCells] = []
        batch = _Batch()
        for g in sorted(range(len(groups)), key=lambda g: (sizes[g], g)):
            atoms, robots = groups[g]
            index = self._piece_index(atoms)
            culled = self._cull(robots, index, done, reach.shape[0])
            # Robots culled since the last step may stay (they own nothing of the piece), so
            # that the piece's triangulation can be carried over.
            robots = steady_subset(self._robots.get(atoms), culled, robots)
            self._robots[atoms] = robots
            sites, site_of = merge_sites(positions[robots])
            order = np.lexsort((sites[:, 1], sites[:, 0]))
            rank = np.empty_like(order)
            rank[order] = np.arange(len(order))
            sites, site_of = sites[order], rank[site_of]
            near = (
                None if half is None else (sites, *_site_radii(len(sites), site_of, half[robots]))
            )
            cells = self._piece_cells(atoms, index, sites, site_ids(robots, site_of), batch, near)
            cells.group, cells.robots, cells.site_of = g, robots, site_of
            pieces.append(cells)
            done.append(_Diagram(robots, site_of, cells.bounds))
        # Fragment ids: one per site, pieces in the order of their groups.
        pieces.sort(key=lambda c: c.group)
        offset = 0
        for c in pieces:
            c.offset = offset
            offset += c.k
        rows = _owner_rows(pieces)
        if half is not None and self._green:
            batch.discs = cache(partial(Discs.of_fragments, positions, half, rows, offset))
        mom = batch.integrate(
            offset, self.world.density, self.max_edge, self.order, self._green, self._static
        )
        return _assemble(pieces, mom, rows)

    def _cull(
        self, robots: NDArray[np.intp], index: PieceIndex, done: list[_Diagram], n: int
    ) -> NDArray[np.intp]:
        """``robots`` less those whose cell in an earlier diagram of a subset misses the piece.

        Adding sites only shrinks cells, so such a robot's cell misses the piece here too, and
        leaving out sites whose cells miss a region does not change the other cells there.
        """
        mine = np.zeros(n, dtype=bool)
        mine[robots] = True
        best: _Diagram | None = None
        for d in done:
            usable = d.bounds is not None and mine[d.robots].all()
            if usable and (best is None or len(d.robots) > len(best.robots)):
                best = d
        if best is None or best.bounds is None:
            return robots
        out = index.classify(best.bounds) == OUTSIDE
        if not out.any():
            return robots
        drop = np.zeros(n, dtype=bool)
        drop[best.robots[out[best.site_of]]] = True
        return robots[~drop[robots]]

    def _piece_cells(
        self,
        atoms: tuple[int, ...],
        index: PieceIndex,
        sites: NDArray[np.float64],
        ids: NDArray[np.intp] | None,
        batch: _Batch,
        near: _Near | None = None,
    ) -> _PieceCells:
        """The cells of ``sites`` (sorted; each the robot ``ids``, if not merged) cut to the
        piece (and to the discs ``near``, sites and radii, if any); their integrals go to
        ``batch``."""
        k = len(sites)
        out = _PieceCells(atoms, k)
        if k == 1:
            out.mixed = np.array([0])
            out.mixed_geoms = np.array([self._piece(atoms)], dtype=object)
            batch.known.append((out, np.array([0]), self._whole_piece(atoms)))
            return out
        if k <= FEW_SITES:
            # Few large cells: GEOS's diagram (checked), each cell intersected with the whole
            # piece unless it lies inside it, costs less than any bookkeeping.
            cells = voronoi_cells(sites, self._extent)
            geoms = _clip(cells, self._piece(atoms))
            out.bounds = shapely.bounds(cells)
            out.mixed, out.mixed_geoms = np.arange(k), geoms
            batch.cut.append((out, out.mixed, geoms))
            return out
        rings = self._triangulations.rings(atoms, ids, sites, self._box)
        if rings is None:
            rings = rings_from_polygons(voronoi_cells(sites, self._extent))
        return self._cut(atoms, index, rings, np.arange(k), batch, near)

    def _cut(
        self,
        atoms: tuple[int, ...],
        index: PieceIndex,
        rings: Rings,
        which: NDArray[np.intp],
        batch: _Batch,
        near: _Near | None = None,
    ) -> _PieceCells:
        """The cells ``which`` of ``rings`` cut to the piece (fragment ``i``: cell
        ``which[i]``); their integrals go to ``batch``. With ``near`` (each site's centre and
        largest and smallest disc radius, :data:`_Near`, for r-limited cells), what is
        integrated lies in the cell's box and the largest disc's: only that box is classified
        and clipped (the cells' own boxes are kept for culling)."""
        out = _PieceCells(atoms, len(which))
        out.rings, out.which = rings, which
        out.bounds = rings.bounds[which]
        box = out.bounds
        leave = None
        if near is not None:
            # Which cells leave the disc their fragment is cut to (that of the site's robot of
            # the smallest radius), for the cut; only cells that leave the largest of their
            # robots' discs have boxes larger than that disc's.
            centre, radius, smallest = near
            leave = leaving_rings(rings.coords, rings.start, centre, smallest)[which]
            if smallest is not radius:
                out_of = np.flatnonzero(
                    leaving_rings(rings.coords, rings.start, centre, radius)[which]
                )
            else:
                out_of = np.flatnonzero(leave)
            if len(out_of):
                c, r = centre[which[out_of]], radius[which[out_of], None]
                box = box.copy()
                box[out_of, :2] = np.maximum(box[out_of, :2], c - r)
                box[out_of, 2:] = np.minimum(box[out_of, 2:], c + r)
        status = index.classify(box)
        inside = np.flatnonzero(status == INSIDE)
        mixed = np.flatnonzero(status == MIXED)
        out.inside = inside
        if len(inside):
            cells = which[inside]
            flags = None if leave is None else leave[inside]
            batch.inside.append((out, inside, rings.subset(cells), rings.twins(cells), flags))
        if len(mixed):
            out.mixed = mixed
            out.piece = index.geometry
            if rings.other is None or not self._green:
                # GEOS's cells carry no bisectors; a density without primitives needs polygons.
                out.mixed_geoms = shapely.intersection(rings.polygons(which[mixed]), index.geometry)
                batch.cut.append((out, mixed, out.mixed_geoms))
            else:
                first = self._static_first[atoms]
                job = _clip_job(index, first, rings, which[mixed], box[mixed])
                # A part of a cell that stays in its disc stays in it too.
                flags = None if leave is None else leave[mixed][job.cell]
                batch.clip.append((out, mixed, job, flags))
        return out

    def _paper(
        self,
        positions: NDArray[np.float64],
        access: NDArray[np.intp],
        reach: NDArray[np.bool_],
        half: NDArray[np.float64] | None = None,
    ) -> tuple[FragmentSource, Moments, NDArray[np.float64]]:
        """One diagram of the whole team; each robot's cell cut to its accessible domain."""
        sites, site_of = merge_sites(positions)
        order = np.lexsort((sites[:, 1], sites[:, 0]))
        rank = np.empty_like(order)
        rank[order] = np.arange(len(order))
        sites, site_of = sites[order], rank[site_of]
        k = len(sites)
        ids = site_ids(np.arange(len(positions)), site_of)
        rings = self._triangulations.rings("team", ids, sites, self._box) if k > FEW_SITES else None
        if rings is None:
            frags, owners = self._paper_geos(positions, access, reach)
            if half is not None and self._green:
                discs = Discs.of_fragments(positions, half, owners, len(frags))
                mom = discs.polygon_moments(
                    frags, self.world.density, max_edge=self.max_edge, order=self.order
                )
                return (lambda: frags), mom, owners
            return (lambda: frags), self._moments(frags), owners
        count = np.bincount(site_of, minlength=k)
        batch = _Batch()
        pieces: list[_PieceCells] = []
        near = None if half is None else (sites, *_site_radii(k, site_of, half))
        # A robot alone at its site: its cell cut to its own accessible domain.
        alone = np.flatnonzero(count[site_of] == 1)
        for d in np.unique(access[alone]):
            robots = alone[access[alone] == d]
            atoms = tuple(int(a) for a in np.flatnonzero(self.world.domain_atoms[d]))
            index = self._piece_index(atoms)
            cells = self._cut(atoms, index, rings, site_of[robots], batch, near)
            cells.robots, cells.site_of = robots, np.arange(len(robots))
            pieces.append(cells)
        # Robots sharing a site share the points that several of them can reach.
        for s in np.flatnonzero(count > 1):
            tied = np.flatnonzero(site_of == s)
            for atoms, sub in access_groups(reach[tied]):
                index = self._piece_index(atoms)
                cells = self._cut(atoms, index, rings, np.array([s]), batch, near)
                cells.robots, cells.site_of = tied[sub], np.zeros(len(sub), dtype=np.intp)
                pieces.append(cells)
        offset = 0
        for c in pieces:
            c.offset = offset
            offset += c.k
        rows = _owner_rows(pieces)
        if half is not None and self._green:
            batch.discs = cache(partial(Discs.of_fragments, positions, half, rows, offset))
        mom = batch.integrate(
            offset, self.world.density, self.max_edge, self.order, self._green, self._static
        )
        return _assemble(pieces, mom, rows)

    def _paper_geos(
        self,
        positions: NDArray[np.float64],
        access: NDArray[np.intp],
        reach: NDArray[np.bool_],
    ) -> tuple[NDArray[np.object_], NDArray[np.float64]]:
        """The paper's cells from GEOS's diagram (few robots, or no triangulation)."""
        sites, site_of = merge_sites(positions)
        cells = voronoi_cells(sites, self._extent)
        count = np.bincount(site_of, minlength=len(sites))
        alone = np.flatnonzero(count[site_of] == 1)
        domains = np.array([d.geometry for d in self.world.domains], dtype=object)
        for g in domains:
            shapely.prepare(g)
        # A robot alone at its site: its cell clipped to its own accessible domain.
        frag_alone = shapely.intersection(cells[site_of[alone]], domains[access[alone]])
        frags = [frag_alone]
        rows = [np.column_stack([np.arange(len(alone)), alone, np.ones(len(alone))])]
        offset = len(alone)
        # Robots sharing a site share the points that several of them can reach.
        for s in np.flatnonzero(count > 1):
            tied = np.flatnonzero(site_of == s)
            for atoms, sub in access_groups(reach[tied]):
                frags.append(np.array([shapely.intersection(cells[s], self._piece(atoms))]))
                share = np.full(len(sub), 1.0 / len(sub))
                rows.append(np.column_stack([np.full(len(sub), offset), tied[sub], share]))
                offset += 1
        return np.concatenate(frags), np.concatenate(rows).astype(float)


FragmentSource = Callable[[], NDArray[np.object_]]
#: Per site of a piece, for r-limited cells: the site, and the largest and smallest disc radius
#: among its robots (:func:`_site_radii`).
_Near = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]
#: Per ring, whether it may leave its disc (r-limited cells); ``None``: not known.
_Flags = NDArray[np.bool_] | None

#: Pieces with at most this many sites take GEOS's diagram and plain intersections.
FEW_SITES = 16


@dataclass(frozen=True, eq=False)
class _Diagram:
    """A piece's diagram, kept for culling the robots of later pieces."""

    robots: NDArray[np.intp]
    site_of: NDArray[np.intp]
    bounds: NDArray[np.float64] | None  # of each site's cell


@dataclass(eq=False)
class _PieceCells:
    """One piece's cells: which lie inside it, which were cut, and their moments."""

    atoms: tuple[int, ...]
    k: int
    rings: Rings | None = None
    which: NDArray[np.intp] = field(default_factory=lambda: np.empty(0, dtype=np.intp))
    bounds: NDArray[np.float64] | None = None
    inside: NDArray[np.intp] = field(default_factory=lambda: np.empty(0, dtype=np.intp))
    mixed: NDArray[np.intp] = field(default_factory=lambda: np.empty(0, dtype=np.intp))
    #: The polygons of the mixed cells cut to the piece, made when asked for if clipped.
    mixed_geoms: NDArray[np.object_] | None = None
    piece: BaseGeometry | None = None
    group: int = 0
    offset: int = 0
    robots: NDArray[np.intp] = field(default_factory=lambda: np.empty(0, dtype=np.intp))
    site_of: NDArray[np.intp] = field(default_factory=lambda: np.empty(0, dtype=np.intp))

    def fragments(self) -> NDArray[np.object_]:
        out = np.empty(self.k, dtype=object)
        out[:] = [shapely.Polygon()] * self.k
        if len(self.inside) and self.rings is not None:
            out[self.inside] = self.rings.polygons(self.which[self.inside])
        if len(self.mixed) and self.mixed_geoms is None and self.rings is not None:
            # The clipped cells' polygons, cut only now that they are asked for.
            polys = self.rings.polygons(self.which[self.mixed])
            self.mixed_geoms = shapely.intersection(polys, self.piece)
        if len(self.mixed) and self.mixed_geoms is not None:
            out[self.mixed] = self.mixed_geoms
        return out


def _clip_job(
    index: PieceIndex,
    first: int,
    rings: Rings,
    cells: NDArray[np.intp],
    bounds: NDArray[np.float64],
) -> _ClipJob:
    """The piece's rings near each of ``cells`` (in ``bounds``, a box holding what is
    integrated of each), and the cells' bisectors to clip them by (the piece's vertices
    numbered from ``first`` in the partitioner's static edges)."""
    normal, offset = rings.half_planes(cells)  # these cells' only, laid end to end
    n = rings.counts[cells]
    lo = np.cumsum(n) - n
    coords, rid, cell, vertex = index.tree.near_vertices(bounds, (lo, n, normal, offset))
    return _ClipJob(
        coords, vertex + first, rid, cell, lo[cell], n[cell], normal, offset, bounds[cell]
    )


@dataclass(frozen=True, eq=False)
class _ClipJob:
    """Rings to clip (``rid`` from 0), the cell (local) each belongs to, and the cells' planes."""

    coords: NDArray[np.float64]
    tag: NDArray[np.intp]  # each vertex's number among the static edges
    rid: NDArray[np.intp]
    cell: NDArray[np.intp]
    plane_lo: NDArray[np.intp]
    plane_n: NDArray[np.intp]
    normal: NDArray[np.float64]
    offset: NDArray[np.float64]
    box: NDArray[np.float64]  # each ring's cell's bounding box


@dataclass(eq=False)
class _Batch:
    """What all pieces of one partition need integrated: done in one call per method."""

    known: list[tuple[_PieceCells, NDArray[np.intp], Moments]] = field(default_factory=list)
    #: The inside cells: their rings, twin edges and, for r-limited cells, which leave their
    #: discs (``None``: not known).
    inside: list[tuple[_PieceCells, NDArray[np.intp], Rings, NDArray[np.intp] | None, _Flags]] = (
        field(default_factory=list)
    )
    cut: list[tuple[_PieceCells, NDArray[np.intp], NDArray[np.object_]]] = field(
        default_factory=list
    )
    #: The cells to clip to their pieces and, for r-limited cells, which of their clipped rings
    #: may leave their discs (those of cells that do; ``None``: not known).
    clip: list[tuple[_PieceCells, NDArray[np.intp], _ClipJob, _Flags]] = field(default_factory=list)
    #: Each fragment's disc, for r-limited cells: everything is cut to it (made when first
    #: needed, and kept: where no ring may leave its disc, never).
    discs: Callable[[], Discs] | None = None

    def integrate(
        self,
        k: int,
        density: Density,
        max_edge: float | None,
        order: int,
        green: bool,
        static: StaticEdges,
    ) -> Moments:
        """Moments of all ``k`` fragments (the pieces' offsets set); ``green``: the density has
        x-primitives; ``static``: the pieces' edges, whose sums are kept."""
        mass, first, second = np.zeros(k), np.zeros((k, 2)), np.zeros((k, 2, 2))

        def put(at: NDArray[np.intp], m: Moments) -> None:
            mass[at], first[at], second[at] = m.mass, m.first, m.second

        discs = self.discs
        for piece, idx, m in self.known:
            at = piece.offset + idx
            if discs is not None and np.isfinite(discs().radius[at]).any():
                assert piece.mixed_geoms is not None  # a piece of one site: the whole piece
                m = (
                    discs()
                    .subset(at)
                    .polygon_moments(
                        piece.mixed_geoms[idx], density, max_edge=max_edge, order=order
                    )
                )
            put(at, m)
        # Closed polylines integrated as they run, in one call: the inside cells' rings
        # (counter-clockwise) and the clipped rings.
        lines: list[
            tuple[NDArray[np.float64], NDArray[np.intp], NDArray[np.intp], NDArray[np.intp]]
        ] = []
        flags: list[_Flags] = []  # per line, which of its rings may leave their discs
        # the inside cells' rings' twin edges (laid first: where each starts, its twins)
        twins: list[tuple[int, NDArray[np.intp] | None]] = []
        if self.inside:
            at = np.concatenate([p.offset + idx for p, idx, *_ in self.inside])
            rings = [r for _, _, r, *_ in self.inside]
            counts = np.concatenate([r.counts for r in rings])
            coords = np.concatenate([r.coords for r in rings])
            if green:
                rid = np.repeat(np.arange(len(counts)), counts)
                lines.append((coords, rid, at, np.full(len(coords), -1, dtype=np.intp)))
                flags.append(_joined([f for *_, f in self.inside]))
                base = np.cumsum([0] + [len(r.coords) for r in rings[:-1]])
                twins = [(int(b), t) for b, (*_, t, _) in zip(base, self.inside, strict=True)]
            else:
                start = np.zeros(len(counts) + 1, dtype=np.intp)
                np.cumsum(counts, out=start[1:])
                put(at, ring_moments(coords, start, density, max_edge=max_edge, order=order))
        if self.cut:
            at = np.concatenate([p.offset + idx for p, idx, _ in self.cut])
            geoms = np.concatenate([g for _, _, g in self.cut])
            cut = polygon_moments if discs is None else discs().subset(at).polygon_moments
            put(at, cut(geoms, density, max_edge=max_edge, order=order))
        if self.clip:
            parts: dict[str, list[NDArray[np.generic]]] = {
                k: []
                for k in ("coords", "tag", "rid", "owner", "lo", "n", "normal", "offset", "box")
            }
            rings_so_far = planes_so_far = 0
            for piece, idx, job, _ in self.clip:
                parts["coords"].append(job.coords)
                parts["tag"].append(job.tag)
                parts["rid"].append(job.rid + rings_so_far)
                parts["owner"].append(piece.offset + idx[job.cell])
                parts["lo"].append(job.plane_lo + planes_so_far)
                parts["n"].append(job.plane_n)
                parts["normal"].append(job.normal)
                parts["offset"].append(job.offset)
                parts["box"].append(job.box)
                rings_so_far += len(job.cell)
                planes_so_far += len(job.offset)
            cat = {key: np.concatenate(v) for key, v in parts.items()}
            clipped, crid, ctag = clip_rings(
                cat["coords"],
                cat["rid"],
                cat["lo"],
                cat["n"],
                cat["normal"],
                cat["offset"],
                cat["box"],
                cat["tag"],
            )
            lines.append((clipped, crid, cat["owner"], ctag))
            flags.append(_joined([f for *_, f in self.clip]))
        if lines:
            ring_base = np.cumsum([0] + [len(line[2]) for line in lines[:-1]])
            coords = np.concatenate([line[0] for line in lines])
            twin = None
            if any(t is not None for _, t in twins):
                twin = np.full(len(coords), -1, dtype=np.intp)  # the clipped rings have none
                for b, t in twins:
                    if t is not None:
                        twin[b : b + len(t)] = np.where(t >= 0, t + b, -1)
            integrate: Callable[..., Moments] = oriented_ring_moments
            maybe = _joined(flags)
            if discs is not None and (maybe is None or maybe.any()):  # some ring may be cut
                integrate = partial(discs().ring_moments, maybe=maybe)
            m = integrate(
                coords,
                np.concatenate([line[1] + b for line, b in zip(lines, ring_base, strict=True)]),
                np.concatenate([line[2] for line in lines]),
                k,
                density,
                max_edge=max_edge,
                order=order,
                tag=np.concatenate([line[3] for line in lines]),
                static=static,
                twin=twin,
            )
            mass += m.mass
            first += m.first
            second += m.second
        return Moments(mass, first, second)


def _joined(parts: list[_Flags]) -> _Flags:
    """The parts end to end, or ``None`` if one is not known."""
    known = [f for f in parts if f is not None]
    return np.concatenate(known) if parts and len(known) == len(parts) else None


def _site_radii(
    k: int, site_of: NDArray[np.intp], half: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(k,)`` twice: each site's largest disc radius ``half`` among its robots
    (``site_of``), whose disc holds the disc of any of them, and its smallest, the disc its
    fragment is cut to (:meth:`~terracover.partition.limited.Discs.of_fragments`); the same
    array where no site has robots of different radii."""
    largest = np.zeros(k)
    np.maximum.at(largest, site_of, half)
    smallest = np.full(k, np.inf)
    np.minimum.at(smallest, site_of, half)
    return largest, largest if np.array_equal(largest, smallest) else smallest


def _owner_rows(pieces: list[_PieceCells]) -> NDArray[np.float64]:
    """The owner rows ``(fragment, robot, share)`` of all pieces, one fragment per site."""
    rows = [np.empty((0, 3))]
    for c in pieces:
        count = np.bincount(c.site_of, minlength=c.k)
        share = 1.0 / count[c.site_of]
        rows.append(np.column_stack([c.offset + c.site_of, c.robots, share]).astype(float))
    return np.concatenate(rows)


def _assemble(
    pieces: list[_PieceCells], mom: Moments, rows: NDArray[np.float64]
) -> tuple[FragmentSource, Moments, NDArray[np.float64]]:
    """Fragments (made on demand) and the owner rows of all pieces."""
    if not pieces:
        return (lambda: np.empty(0, dtype=object)), mom, rows

    def fragments() -> NDArray[np.object_]:
        return np.concatenate([c.fragments() for c in pieces])

    return fragments, mom, rows
