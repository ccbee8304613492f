"""The ``exact`` backend: Voronoi polygons clipped to the accessible polygons.

Cells come from ``shapely.voronoi_polygons`` (GEOS), one diagram per *piece* (atoms reached by the
same set of robots) under ``capable`` and one for the whole team under ``paper``; only cells that
cross the piece's boundary are clipped. Moments are integrated on the cell boundaries
(:func:`terracover.partition.quadrature.polygon_moments`; Green's theorem for Gaussians), so the
only approximation is the terrain polylines and the edge quadrature.
"""

from __future__ import annotations

import numpy as np
import shapely
from numpy.typing import NDArray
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
    """Voronoi cells of distinct ``sites`` covering ``extent``, one per site, in site order.

    One site owns the whole extent (GEOS returns nothing for fewer than two sites).
    """
    if len(sites) == 1:
        return np.array([extent], dtype=object)
    try:
        diagram = shapely.voronoi_polygons(
            shapely.multipoints(sites), extend_to=extent, ordered=True
        )
    except shapely.errors.GEOSException as exc:
        raise PartitionError(f"Voronoi diagram of {len(sites)} sites failed: {exc}") from exc
    cells = shapely.get_parts(diagram)
    if len(cells) != len(sites):
        raise PartitionError(f"Voronoi diagram gave {len(cells)} cells for {len(sites)} sites")
    return cells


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
        if self.definition == "capable":
            fragments, owners = self._capable(positions, reach)
        else:
            fragments, owners = self._paper(positions, access, reach)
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
