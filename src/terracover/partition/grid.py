"""The ``grid`` backend: a raster of cell centres, owners by nearest capable robot.

Every raster cell carries the density at its centre times its area (the midpoint rule) and the
terrain component that holds its centre. Owners come from a KD-tree per piece (``capable``) or
one for the whole team (``paper``); masses, first and second moments by ``np.bincount``.
"""

from __future__ import annotations

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from terracover.errors import ScenarioError
from terracover.partition.base import (
    Partition,
    Partitioner,
    access_groups,
    cell_statistics,
    merge_sites,
)
from terracover.world.world import World

__all__ = ["DEFAULT_SHAPE", "GridPartitioner"]

#: Raster cells ``(nx, ny)`` used when none are given: about 4 mm on the Robotarium's arena.
DEFAULT_SHAPE = (800, 500)


def _nearest(sites: NDArray[np.float64], points: NDArray[np.float64]) -> NDArray[np.intp]:
    """Index of the site nearest to each point; ties go the same way whatever the sites' order.

    The KD-tree breaks exact ties (raster centres on a bisector, common for symmetric teams) by
    input order, so it is built on the sites sorted by coordinates and mapped back.
    """
    order = np.lexsort((sites[:, 1], sites[:, 0]))
    _, nearest = cKDTree(sites[order]).query(points)
    return order[nearest].astype(np.intp)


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

    def __init__(
        self, world: World, definition: str = "capable", *, shape: tuple[int, int] = DEFAULT_SHAPE
    ) -> None:
        super().__init__(world, definition)
        nx, ny = (int(v) for v in shape)
        if nx < 1 or ny < 1:
            raise ScenarioError(f"grid shape must be two positive integers, got {shape!r}")
        self.shape = (nx, ny)
        a = world.arena
        hx, hy = a.width / nx, a.height / ny
        xs = a.xmin + hx * (np.arange(nx) + 0.5)
        ys = a.ymin + hy * (np.arange(ny) + 0.5)
        X, Y = np.meshgrid(xs, ys)  # (ny, nx): row = y, the image convention
        self.points = np.column_stack([X.ravel(), Y.ravel()])
        self.weight = world.density(self.points) * (hx * hy)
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
        self._atom_mass = np.bincount(atom, self.weight, minlength=len(world.atoms))

    def labels_image(self, labels: NDArray[np.intp]) -> NDArray[np.intp]:
        """Reshape per-raster-cell labels to an image ``(ny, nx)``, row 0 at ``ymin``."""
        return labels.reshape(self.shape[1], self.shape[0])

    def _compute(self, positions: NDArray[np.float64], access: NDArray[np.intp]) -> Partition:
        reach = self.world.domain_atoms[access]
        owner = np.full(len(self.points), -1, dtype=np.intp)  # a fragment id per raster cell
        if self.definition == "capable":
            rows = self._capable(positions, reach, owner)
        else:
            rows = self._paper(positions, reach, owner)
        n_frag = int(rows[:, 0].max()) + 1 if len(rows) else 0
        held = owner >= 0
        f, w, q = owner[held], self.weight[held], self.points[held]
        mass = np.bincount(f, w, minlength=n_frag).astype(float)
        first = np.column_stack(
            [
                np.bincount(f, w * q[:, 0], minlength=n_frag),
                np.bincount(f, w * q[:, 1], minlength=n_frag),
            ]
        ).astype(float)
        second = np.zeros((n_frag, 2, 2))
        second[:, 0, 0] = np.bincount(f, w * q[:, 0] ** 2, minlength=n_frag)
        second[:, 1, 1] = np.bincount(f, w * q[:, 1] ** 2, minlength=n_frag)
        second[:, 0, 1] = second[:, 1, 0] = np.bincount(f, w * q[:, 0] * q[:, 1], minlength=n_frag)
        m, c, h, empty = cell_statistics(positions, mass, first, second, rows)
        return Partition(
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
            labels=owner,
        )

    def _cells_of(self, atoms: tuple[int, ...]) -> NDArray[np.intp]:
        return np.concatenate([self._by_atom[k] for k in atoms])

    def _capable(
        self, positions: NDArray[np.float64], reach: NDArray[np.bool_], owner: NDArray[np.intp]
    ) -> NDArray[np.float64]:
        rows = []
        offset = 0
        for atoms, robots in access_groups(reach):
            sites, site_of = merge_sites(positions[robots])
            cells = self._cells_of(atoms)
            owner[cells] = offset + _nearest(sites, self.points[cells])
            count = np.bincount(site_of, minlength=len(sites))
            rows.append(np.column_stack([offset + site_of, robots, 1.0 / count[site_of]]))
            offset += len(sites)
        return np.concatenate(rows).astype(float) if rows else np.empty((0, 3))

    def _paper(
        self, positions: NDArray[np.float64], reach: NDArray[np.bool_], owner: NDArray[np.intp]
    ) -> NDArray[np.float64]:
        # A fragment per (site, atom): the raster cells of that atom the site is nearest to.
        n_atoms = reach.shape[1]
        sites, site_of = merge_sites(positions)
        owner[:] = _nearest(sites, self.points) * n_atoms + self.atom
        # Robot i owns fragment (site_of[i], a) for each atom a it reaches, shared with the other
        # robots at its site that reach a too.
        robot, atom = np.nonzero(reach)
        frag = site_of[robot] * n_atoms + atom
        count = np.bincount(frag, minlength=len(sites) * n_atoms)
        rows = np.column_stack([frag, robot, 1.0 / count[frag]]).astype(float)
        # Raster cells won by a site whose robots cannot reach them belong to nobody.
        owned = np.zeros(len(sites) * n_atoms, dtype=bool)
        owned[frag] = True
        owner[~owned[owner]] = -1
        return rows
