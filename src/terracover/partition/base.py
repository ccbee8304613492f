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

import copy
import dataclasses
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal, get_args

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_array
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from shapely.geometry.base import BaseGeometry

from terracover.errors import ArgumentError
from terracover.partition.raster import (
    Extent,
    OwnerRaster,
    check_shape,
    default_shape,
    pixel_centres,
)
from terracover.world.arena import as_points
from terracover.world.density import Density
from terracover.world.world import World

__all__ = [
    "MERGE_DISTANCE",
    "Backend",
    "Definition",
    "OwnerRaster",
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
    """Return ``value`` if it is one of ``options``, else raise an ArgumentError naming them.

    Examples
    --------
    >>> check_choice("grid", ("exact", "grid"), "partition backend")
    'grid'
    """
    if value not in options:
        raise ArgumentError(f"unknown {what} {value!r}; choose one of: {', '.join(options)}")
    return value


DEFINITIONS: tuple[str, ...] = get_args(Definition)
BACKENDS: tuple[str, ...] = get_args(Backend)


@dataclass(frozen=True, eq=False)
class Partition(ABC):
    """The mobility-constrained Voronoi partition of a team and what it integrates to.

    Each backend makes its own subclass (:class:`~terracover.partition.exact.ExactPartition`,
    :class:`~terracover.partition.grid.GridPartition`); all answer the same questions, so that
    nothing above this layer needs to know which backend it got:

    - the moments a controller needs, per robot: ``mass``, ``centroid``, ``cost`` (computed with
      the partition; everything else is made only when first asked for, so that a control step
      never pays for it);
    - :meth:`owner`: which robot's cell holds each of some points;
    - :meth:`raster`: the robot owning each cell of a raster (an :class:`OwnerRaster`);
    - :attr:`cells`: each robot's cell as a (multi)polygon.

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
    owners : (k, 3) array
        Backend detail: the ``(fragment, robot, share)`` triples behind the cells. A cell is the
        union of its robot's fragments; robots at one place share theirs.
    extent : (xmin, xmax, ymin, ymax), optional
        The arena the partition covers (matplotlib's ``imshow`` order); :meth:`raster`'s default.
    raster_shape : (int, int), optional
        ``(nx, ny)`` of the partition's own raster, for a backend that computes on one (the
        ``grid`` backend); ``None`` for one whose cells are polygons (``exact``).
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
    owners: NDArray[np.float64] | None = field(default=None, repr=False)
    extent: Extent | None = None
    raster_shape: tuple[int, int] | None = None

    @property
    def n(self) -> int:
        return len(self.positions)

    @property
    def total_cost(self) -> float:
        """``H_m(p)``, paper eq. (1)."""
        return float(self.cost.sum())

    @property
    def unassigned_mass(self) -> float:
        """Density mass of the robots' accessible domains that no cell holds (0 under capable)."""
        return max(self.accessible_mass - float(self.mass.sum()), 0.0)

    def gradient(self) -> NDArray[np.float64]:
        """``2 m_i (p_i - c_i)`` for each robot, ``(n, 2)`` (paper, Section III)."""
        return 2.0 * self.mass[:, None] * (self.positions - self.centroid)

    # -------------------------------------------------------------- geometry, made when asked

    @cached_property
    def fragment_robot(self) -> NDArray[np.intp]:
        """The robot of each fragment: the lowest index of the robots sharing it, ``-1`` none."""
        if self.owners is None or len(self.owners) == 0:
            return np.empty(0, dtype=np.intp)
        frag = self.owners[:, 0].astype(np.intp)
        robot = self.owners[:, 1].astype(np.intp)
        out = np.full(int(frag.max()) + 1, self.n, dtype=np.intp)
        np.minimum.at(out, frag, robot)
        out[out == self.n] = -1
        return out

    def owner(self, points: ArrayLike) -> NDArray[np.intp]:
        """The robot whose cell holds each point, ``(m,)``; ``-1`` where no cell does.

        Cells are closed: a point that several cells hold (on an edge between two cells, or in
        a cell shared by robots at one place) goes to the lowest robot index among them. The
        ``exact`` backend tests the points against :attr:`cells`; the ``grid`` backend gives the
        owner of the raster cell under each point (points on an edge between raster cells go to
        the one above / to the right), so the two differ within a raster cell of a cell's edge.

        Parameters
        ----------
        points : (m, 2) array_like
            Or one point ``(2,)``.

        Returns
        -------
        (m,) int array

        Raises
        ------
        ArgumentError
            ``points`` of another shape, or not finite.

        Examples
        --------
        >>> from terracover import Arena, Species, TerrainSpec, Uniform, build_world, partition
        >>> world = build_world([TerrainSpec("ground", rest=True)], [Species("r", ("ground",))],
        ...                     Uniform(1.0), Arena(0.0, 2.0, 0.0, 1.0))
        >>> team = (["r", "r"], [[0.5, 0.5], [1.5, 0.5]])
        >>> probe = [[0.2, 0.3], [1.9, 0.9], [1.0, 0.5], [3.0, 0.5]]
        >>> partition(world, *team).owner(probe).tolist()  # (1, 0.5) is on both cells' edge
        [0, 1, 0, -1]
        >>> partition(world, *team, backend="grid", shape=(8, 4)).owner(probe).tolist()
        [0, 1, 1, -1]
        """
        return self._owner(_points(points, "points"))

    def raster(self, shape: tuple[int, int] | None = None) -> OwnerRaster:
        """The robot owning each cell of a raster of :attr:`extent`, as an :class:`OwnerRaster`.

        Parameters
        ----------
        shape : (int, int), optional
            ``(nx, ny)``, raster cells along x and y. By default the partition's own raster
            (:attr:`raster_shape`, returned as it is) if it has one, else about square cells,
            :data:`~terracover.partition.raster.DEFAULT_RASTER_CELLS` along the longer side.
            Other shapes sample :meth:`owner` at the raster cells' centres.

        Returns
        -------
        OwnerRaster
            ``owner`` is ``(ny, nx)``, row 0 at ``ymin``; ``-1`` for nobody's raster cells.

        Raises
        ------
        ArgumentError
            A shape that is not two positive integers, or a partition that has no extent.

        Examples
        --------
        >>> from terracover import Arena, Species, TerrainSpec, Uniform, build_world, partition
        >>> world = build_world([TerrainSpec("ground", rest=True)], [Species("r", ("ground",))],
        ...                     Uniform(1.0), Arena(0.0, 2.0, 0.0, 1.0))
        >>> r = partition(world, ["r", "r"], [[0.5, 0.5], [1.5, 0.5]]).raster((4, 2))
        >>> r.owner.tolist(), r.extent
        ([[0, 0, 1, 1], [0, 0, 1, 1]], (0.0, 2.0, 0.0, 1.0))
        """
        if self.extent is None:
            raise ArgumentError(f"this {self.backend!r} partition has no extent to rasterise")
        if shape is None:
            shape = self.raster_shape or default_shape(self.extent)
        nx, ny = check_shape(shape)
        owner = self._owner(pixel_centres(self.extent, (nx, ny)))
        return OwnerRaster(owner.reshape(ny, nx), self.extent)

    @cached_property
    def cells(self) -> tuple[BaseGeometry, ...]:
        """Each robot's cell as a (multi)polygon, empty where it owns nothing.

        Robots at one place share one cell. The ``exact`` backend's cells are the clipped
        Voronoi polygons (up to the terrains' polylines); the ``grid`` backend's are unions of
        the raster cells each robot owns: exact for the raster, with staircase edges.

        Examples
        --------
        >>> from terracover import Arena, Species, TerrainSpec, Uniform, build_world, partition
        >>> world = build_world([TerrainSpec("ground", rest=True)], [Species("r", ("ground",))],
        ...                     Uniform(1.0), Arena(0.0, 2.0, 0.0, 1.0))
        >>> team = (["r", "r"], [[0.5, 0.5], [1.5, 0.5]])
        >>> [c.area for c in partition(world, *team).cells]
        [1.0, 1.0]
        >>> [c.area for c in partition(world, *team, backend="grid", shape=(8, 4)).cells]
        [1.0, 1.0]
        """
        return self._cells()

    @abstractmethod
    def _owner(self, points: NDArray[np.float64]) -> NDArray[np.intp]:
        """:meth:`owner` of validated ``(m, 2)`` points."""

    @abstractmethod
    def _cells(self) -> tuple[BaseGeometry, ...]:
        """:attr:`cells`, made on first use."""


def _points(points: ArrayLike, what: str) -> NDArray[np.float64]:
    """``as_points``, with its complaint as an :class:`ArgumentError`."""
    try:
        return as_points(points, what)
    except ArgumentError:
        raise
    except ValueError as exc:
        raise ArgumentError(str(exc)) from None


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
    #: The keyword options its constructor takes (``make_partitioner`` passes only these).
    OPTIONS: tuple[str, ...] = ()

    def __init__(self, world: World, definition: str = "capable") -> None:
        if not isinstance(world, World):
            raise ArgumentError(f"a partitioner needs a World, got {type(world).__name__}")
        self.world = world
        self.definition = check_choice(definition, DEFINITIONS, "partition definition")

    def __call__(self, positions: ArrayLike, access: ArrayLike) -> Partition:
        """Partition the team with positions ``(n, 2)`` and accessible domains ``access``.

        Raises
        ------
        ArgumentError
            Positions that are not a finite ``(n, 2)`` array, or ``access`` that is not one
            accessible domain (an index into ``World.domains``) per robot.
        PartitionError
            The geometry backend failed.
        """
        return self._compute(*self._checked(positions, access))

    def limited(self, positions: ArrayLike, access: ArrayLike, radius: ArrayLike) -> Partition:
        """The r-limited partition: each robot's cell cut to ``B(p_i, radius_i / 2)``.

        What robots that hear only the robots within ``radius_i`` compute exactly (see
        :mod:`terracover.partition.limited`); ``radius`` is ``(n,)`` (m, ``inf`` for none).
        :class:`~terracover.partition.limited.LimitedPartitioner` is the partitioner that calls
        it.

        Raises
        ------
        ArgumentError
            As for a call, or radii that are not ``n`` positive numbers.
        """
        from terracover.partition.limited import disc_radii  # limited builds on this module

        p, acc = self._checked(positions, access)
        r = np.asarray(radius, dtype=float)
        if r.shape != (len(p),) or not bool((r > 0).all()):
            raise ArgumentError(f"radius must be {len(p)} numbers > 0 (m), got {radius!r}")
        if not np.isfinite(disc_radii(r, self.world.arena)).any():
            return self._compute(p, acc)  # every disc holds the arena: the centralised cells
        return self._limited(p, acc, r)

    def _limited(
        self, positions: NDArray[np.float64], access: NDArray[np.intp], radius: NDArray[np.float64]
    ) -> Partition:
        """:meth:`limited` of validated inputs; backends with r-limited cells override it."""
        raise ArgumentError(f"the {self.backend!r} backend has no r-limited cells")

    def _checked(
        self, positions: ArrayLike, access: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
        """``positions`` and ``access`` validated, as arrays."""
        p = _points(positions, "positions")
        try:
            acc = np.asarray(access, dtype=np.intp).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise ArgumentError(f"access must be integers, one per robot: {exc}") from None
        if acc.shape != (len(p),):
            raise ArgumentError(f"access has shape {acc.shape}, expected ({len(p)},)")
        if len(acc) and (acc.min() < 0 or acc.max() >= len(self.world.domains)):
            raise ArgumentError("access holds an index that is not an accessible domain")
        return p, acc

    @abstractmethod
    def _compute(self, positions: NDArray[np.float64], access: NDArray[np.intp]) -> Partition:
        """The backend's work; inputs are already validated."""

    def with_density(self, density: Density) -> Partitioner:
        """This partitioner for the same world with another density (a density that moves).

        What depends only on the geometry (pieces, their indexes, the kinetic triangulations)
        is shared with this one; what depends on the density is made again
        (:meth:`_density_changed`). Use the new one in place of this one.
        """
        new = copy.copy(self)
        new.world = dataclasses.replace(self.world, density=density)
        new._density_changed()
        return new

    @abstractmethod
    def _density_changed(self) -> None:
        """Recompute the caches that depend on ``world.density`` (at construction too)."""
