"""The partition result and what both backends share.

Two cell definitions (paper, Section II, and the docs' ``cell-definitions`` page):

``paper``
    ``V_i = {q in A_i : |q - p_i| <= |q - p_j| for every robot j}``. Points of ``A_i`` nearer to
    a robot that cannot reach them belong to nobody.
``capable``
    Every point goes to the nearest robot among those whose accessible domain holds it. Then
    ``H(p)`` is the integral of ``min_i |q - p_i|^2 phi`` over capable robots and
    ``dH/dp_i = 2 m_i (p_i - c_i)`` holds exactly (the Leibniz boundary terms cancel).

Robots closer than :data:`MERGE_DISTANCE` are one Voronoi site (at the group's lexicographically
smallest position, whatever the robots' order); the points they win are shared
equally (the limit of the cells of two robots that meet), so masses still add up.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal, get_args

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_array
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from shapely.geometry.base import BaseGeometry

from terracover.errors import ScenarioError
from terracover.world.arena import as_points
from terracover.world.world import World

__all__ = [
    "MERGE_DISTANCE",
    "Backend",
    "Definition",
    "Partition",
    "Partitioner",
    "access_groups",
    "check_choice",
    "merge_sites",
]

Definition = Literal["paper", "capable"]
Backend = Literal["exact", "grid"]

#: Robots closer than this (m) share one Voronoi site (GEOS refuses coincident sites).
MERGE_DISTANCE = 1e-9


def check_choice(value: str, options: Sequence[str], what: str) -> str:
    """Return ``value`` if it is one of ``options``, else raise a ScenarioError naming them."""
    if value not in options:
        raise ScenarioError(f"unknown {what} {value!r}; choose one of: {', '.join(options)}")
    return value


DEFINITIONS: tuple[str, ...] = get_args(Definition)
BACKENDS: tuple[str, ...] = get_args(Backend)


@dataclass(frozen=True, eq=False)
class Partition:
    """The mobility-constrained Voronoi partition of a team and what it integrates to.

    Attributes
    ----------
    definition, backend : str
        Which cell definition and which backend made it.
    positions : (n, 2) array
    access : (n,) int array
        Each robot's accessible domain (index into ``World.domains``).
    mass : (n,) array
        ``m_i``, the density mass of robot i's cell.
    centroid : (n, 2) array
        ``c_i``; a robot's own position where its cell has no mass (flagged in ``empty``).
    cost : (n,) array
        ``H_{m,i}``, the integral of ``|q - p_i|^2 phi`` over the cell.
    empty : (n,) bool array
        Cells of zero density mass.
    accessible_mass : float
        The density mass of the union of the robots' accessible domains.
    fragments, owners
        Backend detail: pieces of cells and the (fragment, robot, share) triples behind them.
        The ``exact`` backend makes the fragments' polygons only when they are asked for
        (``fragment_source`` is then a function); the moments never need them.
    labels
        ``grid`` backend: the fragment of each raster cell (``-1``: nobody's), also made on
        first use (``label_source``).
    """

    definition: str
    backend: str
    positions: NDArray[np.float64]
    access: NDArray[np.intp]
    mass: NDArray[np.float64]
    centroid: NDArray[np.float64]
    cost: NDArray[np.float64]
    empty: NDArray[np.bool_]
    accessible_mass: float
    fragment_source: NDArray[np.object_] | Callable[[], NDArray[np.object_]] | None = field(
        default=None, repr=False
    )
    owners: NDArray[np.float64] | None = field(default=None, repr=False)
    label_source: NDArray[np.intp] | Callable[[], NDArray[np.intp]] | None = field(
        default=None, repr=False
    )

    @property
    def n(self) -> int:
        return len(self.positions)

    @cached_property
    def labels(self) -> NDArray[np.intp] | None:
        """Fragment of each raster cell, ``-1`` for none (``grid`` backend), made on first use."""
        src = self.label_source
        return src() if callable(src) else src

    @cached_property
    def fragments(self) -> NDArray[np.object_] | None:
        """The pieces of cells as shapely geometries (``exact`` backend), made on first use."""
        src = self.fragment_source
        return src() if callable(src) else src

    @property
    def total_cost(self) -> float:
        """``H_m(p)``, paper eq. (1)."""
        return float(self.cost.sum())

    @property
    def unassigned_mass(self) -> float:
        """Density mass of the robots' accessible domains that no cell holds (0 under capable)."""
        return max(self.accessible_mass - float(self.mass.sum()), 0.0)

    @cached_property
    def cells(self) -> tuple[BaseGeometry, ...]:
        """Each robot's cell as a (multi)polygon (``exact`` backend only; ties share a cell).

        Clipping can leave lines and points where a Voronoi cell only touches a piece; they have
        no area and are dropped, so that cells are polygonal (overlay refuses mixed dimensions).
        """
        if self.fragments is None or self.owners is None:
            raise ScenarioError(f"the {self.backend!r} backend keeps no cell polygons")
        frag = self.owners[:, 0].astype(np.intp)
        robot = self.owners[:, 1].astype(np.intp)
        out = []
        for i in range(self.n):
            parts = shapely.get_parts(self.fragments[frag[robot == i]])
            parts = parts[np.isin(shapely.get_type_id(parts), (3, 6))]  # (Multi)Polygon
            out.append(shapely.unary_union(parts) if len(parts) else shapely.Polygon())
        return tuple(out)

    def gradient(self) -> NDArray[np.float64]:
        """``2 m_i (p_i - c_i)`` for each robot, ``(n, 2)`` (paper, Section III)."""
        return 2.0 * self.mass[:, None] * (self.positions - self.centroid)


def merge_sites(points: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """Merge points closer than :data:`MERGE_DISTANCE`: ``(sites, site_of_each_point)``.

    Examples
    --------
    >>> sites, inv = merge_sites(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1e-12]]))
    >>> len(sites), inv.tolist()
    (2, [0, 1, 0])
    """
    n = len(points)
    if n < 2 or np.diff(np.sort(points[:, 0])).min() > MERGE_DISTANCE:
        # No two points are that close even in x alone (the usual case): nothing to merge.
        return points, np.arange(n, dtype=np.intp)
    pairs = cKDTree(points).query_pairs(MERGE_DISTANCE, output_type="ndarray")
    if len(pairs) == 0:
        return points, np.arange(n, dtype=np.intp)
    graph = coo_array((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    # Relabel by first appearance so that sites keep the robots' order.
    _, first, inv = np.unique(labels, return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    site_of = rank[inv].astype(np.intp)
    # Each site sits at its group's lexicographically smallest point, not at its first robot's,
    # so that the sites (and the partition) do not depend on the robots' order.
    lex = np.lexsort((points[:, 1], points[:, 0]))
    _, rep = np.unique(site_of[lex], return_index=True)
    sites = points[lex[rep]]
    return sites, site_of


def access_groups(
    reach: NDArray[np.bool_],
) -> list[tuple[tuple[int, ...], NDArray[np.intp]]]:
    """Group atoms by the set of robots that can reach them.

    ``reach`` is ``(n_robots, n_atoms)``. Returns ``(atoms, robots)`` for every non-empty robot
    set, in order of first atom: the "pieces" on which one Voronoi diagram is needed.
    """
    groups: dict[bytes, list[int]] = {}
    for a in range(reach.shape[1]):
        col = reach[:, a]
        if col.any():
            groups.setdefault(np.packbits(col).tobytes(), []).append(a)
    return [(tuple(atoms), np.flatnonzero(reach[:, atoms[0]])) for atoms in groups.values()]


def cell_statistics(
    positions: NDArray[np.float64],
    frag_mass: NDArray[np.float64],
    frag_first: NDArray[np.float64],
    frag_second: NDArray[np.float64],
    owners: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """Masses, centroids, costs and empty flags from fragment moments and their owners.

    ``owners`` rows are ``(fragment, robot, share)``. A robot's cost is
    ``sum share * (tr S_f - 2 p_i . M_f + |p_i|^2 m_f)`` with the raw moments ``m, M, S``.
    """
    n = len(positions)
    frag = owners[:, 0].astype(np.intp)
    robot = owners[:, 1].astype(np.intp)
    share = owners[:, 2]
    w = share * frag_mass[frag]
    mass = np.bincount(robot, w, minlength=n).astype(float)
    mx = np.bincount(robot, share * frag_first[frag, 0], minlength=n)
    my = np.bincount(robot, share * frag_first[frag, 1], minlength=n)
    tr = np.bincount(
        robot, share * (frag_second[frag, 0, 0] + frag_second[frag, 1, 1]), minlength=n
    )
    first = np.column_stack([mx, my])
    cost = (
        tr
        - 2.0 * np.einsum("ij,ij->i", positions, first)
        + mass * np.einsum("ij,ij->i", positions, positions)
    )
    # Zero-mass cells (nothing of phi inside): the centroid is undefined, keep the robot still.
    scale = max(float(frag_mass.sum()), np.finfo(float).tiny)
    empty = mass <= 1e-14 * scale
    centroid = positions.copy()
    ok = ~empty
    centroid[ok] = first[ok] / mass[ok, None]
    return mass, centroid, np.maximum(cost, 0.0).astype(float), empty


class Partitioner(ABC):
    """Computes partitions of teams in one world; holds what can be reused between steps."""

    backend: str

    def __init__(self, world: World, definition: str = "capable") -> None:
        self.world = world
        self.definition = check_choice(definition, DEFINITIONS, "partition definition")

    def __call__(self, positions: ArrayLike, access: ArrayLike) -> Partition:
        """Partition the team with positions ``(n, 2)`` and accessible domains ``access``."""
        p = as_points(positions, "positions")
        acc = np.asarray(access, dtype=np.intp).reshape(-1)
        if acc.shape != (len(p),):
            raise ScenarioError(f"access has shape {acc.shape}, expected ({len(p)},)")
        if len(acc) and (acc.min() < 0 or acc.max() >= len(self.world.domains)):
            raise ScenarioError("access holds an index that is not an accessible domain")
        return self._compute(p, acc)

    @abstractmethod
    def _compute(self, positions: NDArray[np.float64], access: NDArray[np.intp]) -> Partition:
        """The backend's work; inputs are already validated."""
