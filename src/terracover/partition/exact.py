"""The ``exact`` backend: Voronoi polygons clipped to the accessible polygons.

Cells come from ``shapely.voronoi_polygons`` (GEOS; checked, with a half-plane fallback), one
diagram per *piece* (atoms reached by the same set of robots) under ``capable`` and one for the
whole team under ``paper``; only cells that cross the piece's boundary are clipped. Moments are
integrated on the cell boundaries (:func:`terracover.partition.quadrature.polygon_moments`;
Green's theorem for Gaussians), so the only approximation is the terrain polylines and the edge
quadrature.
"""

from __future__ import annotations

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy.spatial import cKDTree
from shapely.geometry.base import BaseGeometry

from terracover.errors import PartitionError
from terracover.partition.base import (
    Partition,
    Partitioner,
    access_groups,
    cell_statistics,
    merge_sites,
)
from terracover.partition.quadrature import polygon_moments
from terracover.world.world import World

__all__ = ["ExactPartitioner", "voronoi_cells"]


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
        Longest boundary sub-edge of the quadrature (m); default from the density's length scale.
    order : int
        Gauss-Legendre points per sub-edge.
    """

    backend = "exact"

    def __init__(
        self,
        world: World,
        definition: str = "capable",
        *,
        max_edge: float | None = None,
        order: int = 4,
    ) -> None:
        super().__init__(world, definition)
        self.max_edge = max_edge
        self.order = order
        a = world.arena
        pad = max(a.width, a.height)
        self._extent = shapely.box(a.xmin - pad, a.ymin - pad, a.xmax + pad, a.ymax + pad)
        self._pieces: dict[tuple[int, ...], BaseGeometry] = {}
        atoms = np.array([t.geometry for t in world.atoms], dtype=object)
        self._atom_mass = polygon_moments(atoms, world.density, max_edge=max_edge, order=order).mass

    def _piece(self, atoms: tuple[int, ...]) -> BaseGeometry:
        if atoms not in self._pieces:
            geom = shapely.unary_union([self.world.atoms[k].geometry for k in atoms])
            shapely.prepare(geom)
            self._pieces[atoms] = geom
        return self._pieces[atoms]

    def _compute(self, positions: NDArray[np.float64], access: NDArray[np.intp]) -> Partition:
        reach = self.world.domain_atoms[access]
        try:
            if self.definition == "capable":
                fragments, owners = self._capable(positions, reach)
            else:
                fragments, owners = self._paper(positions, access, reach)
        except shapely.errors.GEOSException as exc:
            raise PartitionError(f"clipping the Voronoi cells failed: {exc}") from exc
        mom = polygon_moments(
            fragments, self.world.density, max_edge=self.max_edge, order=self.order
        )
        mass, centroid, cost, empty = cell_statistics(
            positions, mom.mass, mom.first, mom.second, owners
        )
        return Partition(
            definition=self.definition,
            backend=self.backend,
            positions=positions,
            access=access,
            mass=mass,
            centroid=centroid,
            cost=cost,
            empty=empty,
            accessible_mass=float(self._atom_mass[reach.any(axis=0)].sum()),
            fragments=fragments,
            owners=owners,
        )

    def _capable(
        self, positions: NDArray[np.float64], reach: NDArray[np.bool_]
    ) -> tuple[NDArray[np.object_], NDArray[np.float64]]:
        frags: list[NDArray[np.object_]] = []
        rows: list[NDArray[np.float64]] = []
        offset = 0
        for atoms, robots in access_groups(reach):
            sites, site_of = merge_sites(positions[robots])
            frags.append(_clip(voronoi_cells(sites, self._extent), self._piece(atoms)))
            count = np.bincount(site_of, minlength=len(sites))
            rows.append(
                np.column_stack([offset + site_of, robots, 1.0 / count[site_of]]).astype(float)
            )
            offset += len(sites)
        if not frags:
            return np.empty(0, dtype=object), np.empty((0, 3))
        return np.concatenate(frags), np.concatenate(rows)

    def _paper(
        self,
        positions: NDArray[np.float64],
        access: NDArray[np.intp],
        reach: NDArray[np.bool_],
    ) -> tuple[NDArray[np.object_], NDArray[np.float64]]:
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
