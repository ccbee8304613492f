"""Limited communication: r-limited cells, each computed from the robots within r.

A robot that hears only the robots within its communication radius ``r_i`` can still compute
its *r-limited cell* exactly (Cortés, Martínez and Bullo, "Spatially-distributed coverage
optimization and control with limited-range interactions", 2005), here constrained by the
terrains as the centralised cells are (``capable`` or ``paper``, see
:mod:`terracover.partition.base`)::

    V_i^r = V_i ∩ B(p_i, r_i / 2)

where ``V_i`` is robot i's cell of the centralised partition of the whole team.

**Lemma (exactness).** Let ``N_i = {j : |p_j - p_i| <= r_i}``. Then ``V_i^r`` is the same set
whether ``V_i`` is the cell of the whole team or of ``{i} ∪ N_i`` only.
*Proof.* Both cells are sets of points ``q`` of robot i's accessible domain that are not nearer
to a competing robot ``j`` (under ``capable``: a robot whose accessible domain holds ``q``;
under ``paper``: any robot). Leaving robots out can only remove such conditions, so the cell of
the sub-team holds the whole team's. Conversely let ``q`` be in the sub-team's cell and in
``B(p_i, r_i/2)``, and suppose a robot ``j`` is nearer to ``q``: ``|q - p_j| < |q - p_i|``.
Then ``|p_j - p_i| <= |p_j - q| + |q - p_i| < 2 |q - p_i| <= r_i``, so ``j`` is in ``N_i`` and
already excluded ``q``: a contradiction. (Ties, ``|q - p_j| = |q - p_i|``, are boundaries of
zero area and the same argument gives ``|p_j - p_i| <= r_i``.) Robots within
:data:`~terracover.partition.base.MERGE_DISTANCE` of ``p_i`` share what they both can reach, as
in the centralised partition; they are in ``N_i`` too. ∎

So with ``r_i`` at least twice the arena's diagonal every disc holds the arena and the r-limited
cells are the centralised ones; as ``r_i`` shrinks no cell reaches farther than ``r_i / 2`` from
its robot. Neighbours are found with a k-d tree (``scipy.spatial.cKDTree``), never by all
pairs: the cells need only the heard robots that can cut them, so each robot first takes its
12 nearest (those within its radius), and only a robot whose region reaches farther than half
the distance to the last of them takes 4 times as many, and so on (a robot farther than twice
the farthest point of a region holding the cell cannot cut the cell); the whole graph, for
figures and counts, is :func:`communication_graph`.

**The disc.** Where a cell lies inside one atom (a terrain component), the cell cut to the
disc is integrated exactly: a polygon plus circular caps, Green's theorem on the arcs
(:mod:`terracover.partition.arcs`). Where it crosses an atom's boundary, the atom's rings are
clipped by half-planes, so the disc there is its inscribed regular polygon with
:func:`disc_sides` vertices: the least number for which the sagitta ``R (1 - cos(pi / N))``
is at most :data:`DISC_TOLERANCE` ``* R`` (71 sides; its area is ``1 - 1.3e-3`` of the
disc's). Every point of the polygon lies in the disc, so no cell reaches beyond ``r_i / 2``;
the cells' polygons (:attr:`Partition.cells`, for figures and ``owner``) use it everywhere.
Only robots whose cell reaches beyond ``R`` meet the disc at all: for the others it cuts
nothing and the cell is computed as it is.

**How the exact cells are computed.** For each robot ``i`` and each atom ``a`` of its
accessible domain that the disc's box meets (the "jobs"), the half-planes of the competitors
``j in N_i`` (under ``capable`` those that reach ``a``) clip the arena's box to a convex cell.
Where the cell (cut to the disc) lies in the atom it is integrated as it is, or with its caps;
otherwise the atom's boundary rings near it are clipped by the cell's edges (or by those of
the cell cut to the disc's polygon; :func:`terracover.partition.clip.clip_rings`). The moments
follow by Green's theorem on the closed polylines
(:func:`terracover.partition.quadrature.oriented_ring_moments`), the same integrator as the
centralised ``exact`` cells'. The ``grid`` backend masks its own raster partition by the discs
instead (by the lemma, the same set).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from terracover.errors import ArgumentError
from terracover.partition.arcs import Caps, cap_moments, cut_to_disc
from terracover.partition.base import MERGE_DISTANCE, Partition, Partitioner
from terracover.partition.clip import clip_rings
from terracover.partition.pieces import INSIDE, MIXED, PieceIndex
from terracover.partition.quadrature import (
    Moments,
    _edge_length,
    oriented_ring_moments,
    polygon_moments,
)
from terracover.world.arena import Arena
from terracover.world.density import Density
from terracover.world.world import World

__all__ = [
    "DISC_TOLERANCE",
    "LimitedPartitioner",
    "Regions",
    "communication_graph",
    "disc_sides",
    "limit",
    "limited_regions",
    "radii",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Largest gap between the disc ``B(p, R)`` and its polygon, as a fraction of ``R``.
DISC_TOLERANCE = 1e-3


def disc_sides(tolerance: float = DISC_TOLERANCE) -> int:
    """Sides of the inscribed regular polygon within ``tolerance * R`` of a disc of radius R.

    Examples
    --------
    >>> disc_sides(), disc_sides(0.01)
    (71, 23)
    """
    return max(8, math.ceil(math.pi / math.acos(1.0 - tolerance)))


def radii(radius: ArrayLike | None, n: int) -> FloatArray:
    """Each robot's communication radius ``(n,)``: a number for all, one per robot, or ``None``.

    ``None`` (or ``inf``) entries mean "hears everyone" (centralised).

    Raises
    ------
    ArgumentError
        Radii that are not positive numbers, or not one per robot.

    Examples
    --------
    >>> radii(0.5, 2).tolist(), radii([1.0, None], 2).tolist()
    ([0.5, 0.5], [1.0, inf])
    """
    if radius is None:
        return np.full(n, np.inf)
    try:
        obj = np.array(radius, dtype=object)
        arr = np.array([np.inf if v is None else v for v in obj.ravel()], dtype=float)
        arr = arr.reshape(obj.shape)
    except (TypeError, ValueError) as exc:
        raise ArgumentError(f"communication radius must be numbers (m): {exc}") from None
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ArgumentError(
            f"communication radius must be a number or one per robot ({n}), got shape {arr.shape}"
        )
    bad = np.flatnonzero(~(arr > 0.0))  # NaN too
    if len(bad):
        raise ArgumentError(
            f"communication radius of robot {int(bad[0])}: expected a number > 0 (m), found "
            f"{arr[bad[0]]!r}"
        )
    return arr


def communication_graph(positions: ArrayLike, radius: ArrayLike | None) -> IntArray:
    """Who hears whom: ``(m, 2)`` rows ``(i, j)``, ``i != j``, with ``|p_i - p_j| <= r_i``.

    Sorted by ``i``, then ``j``. With one radius for all the graph is symmetric; with radii per
    robot (per species) a robot hears those within its own radius. A k-d tree per distinct
    finite radius finds the pairs (no all-pairs distances); robots of infinite radius hear all.

    Examples
    --------
    >>> communication_graph([[0.0, 0.0], [0.3, 0.0], [1.0, 0.0]], 0.5).tolist()
    [[0, 1], [1, 0]]
    >>> communication_graph([[0.0, 0.0], [0.3, 0.0], [1.0, 0.0]], [2.0, 0.5, 0.5]).tolist()
    [[0, 1], [0, 2], [1, 0]]
    """
    p = np.asarray(positions, dtype=float).reshape(-1, 2)
    n = len(p)
    r = radii(radius, n)
    if n < 2:
        return np.empty((0, 2), dtype=np.intp)
    everyone = cKDTree(p)
    parts = []
    for value in np.unique(r):
        rows = np.flatnonzero(r == value)
        if np.isinf(value):
            i = np.repeat(rows, n)
            j = np.tile(np.arange(n), len(rows))
        else:
            got = cKDTree(p[rows]).sparse_distance_matrix(everyone, value, output_type="ndarray")
            i, j = rows[got["i"]], got["j"].astype(np.intp)
        keep = i != j
        parts.append(np.column_stack([i[keep], j[keep]]))
    pairs = np.concatenate(parts).astype(np.intp)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


@dataclass(frozen=True, eq=False)
class Regions:
    """The fragments of r-limited cells and their moments (what a backend wraps as a partition).

    ``owners`` rows are ``(fragment, robot, share)`` as in :class:`Partition`; ``fragments``
    makes the fragments' polygons when called.
    """

    moments: Moments
    owners: FloatArray
    fragments: Callable[[], NDArray[np.object_]]


def _disc_ring(centre: FloatArray, radius: FloatArray, sides: int) -> FloatArray:
    """The inscribed regular polygons, counter-clockwise, ``(len(centre) * sides, 2)``."""
    t = 2.0 * np.pi * np.arange(sides) / sides
    unit = np.column_stack([np.cos(t), np.sin(t)])
    return (centre[:, None, :] + radius[:, None, None] * unit[None]).reshape(-1, 2)


def _starts(rid: IntArray, k: int) -> IntArray:
    """``first[r] .. first[r + 1]``: the vertices of ring ``r`` of ``k`` (rings in order)."""
    return np.searchsorted(rid, np.arange(k + 1)).astype(np.intp)


def _mask(which: IntArray, k: int) -> NDArray[np.bool_]:
    """``(k,)``: True at ``which``."""
    out = np.zeros(k, dtype=bool)
    out[which] = True
    return out


def _ring_max(values: FloatArray, rid: IntArray, k: int) -> FloatArray:
    """The largest of ``values`` on each of ``k`` rings (each contiguous in ``rid``), else 0."""
    out = np.zeros(k)
    if len(rid):
        cut = np.flatnonzero(np.diff(rid)) + 1
        start = np.concatenate([[0], cut])
        out[rid[start]] = np.maximum.reduceat(values, start)
    return out


#: Competitors every job is first clipped by: its robot's nearest robots (see limited_regions).
_NEAREST = 12


def _cells(
    positions: FloatArray,
    reach: NDArray[np.bool_],
    job_robot: IntArray,
    job_atom: IntArray,
    jobs: IntArray,
    indptr: IntArray,
    nbrs: IntArray,
    definition: str,
    arena: Arena,
) -> tuple[FloatArray, IntArray, FloatArray]:
    """The convex cells of ``jobs`` against the candidates ``nbrs[indptr[i]:indptr[i + 1]]``
    of their robots: the arena's box cut by the competitors' half-planes. Returns their
    vertices (counter-clockwise), each vertex's job (an index into ``jobs``) and each job's
    share (robots at one place share what they can all reach)."""
    k = len(jobs)
    robot, atom = job_robot[jobs], job_atom[jobs]
    deg = indptr[robot + 1] - indptr[robot]
    at = np.repeat(indptr[robot] - np.cumsum(deg) + deg, deg) + np.arange(int(deg.sum()))
    nb_job = np.repeat(np.arange(k), deg)
    nb = nbrs[at]
    pi, pj = positions[robot[nb_job]], positions[nb]
    near = np.hypot(*(pj - pi).T) <= MERGE_DISTANCE
    reaches = reach[nb, atom[nb_job]]
    competes = reaches if definition == "capable" else np.ones(len(nb), dtype=bool)
    share: FloatArray = (1.0 / (1.0 + np.bincount(nb_job[near & reaches], minlength=k))).astype(
        float
    )
    use = competes & ~near
    p_job, p_nb = nb_job[use], nb[use]
    normal = positions[p_nb] - positions[robot[p_job]]
    offset = 0.5 * (
        np.einsum("ij,ij->i", positions[p_nb], positions[p_nb])
        - np.einsum("ij,ij->i", positions[robot[p_job]], positions[robot[p_job]])
    )
    plane_n = np.bincount(p_job, minlength=k).astype(np.intp)
    plane_lo = (np.cumsum(plane_n) - plane_n).astype(np.intp)
    a = arena
    box = np.array([[a.xmin, a.ymin], [a.xmax, a.ymin], [a.xmax, a.ymax], [a.xmin, a.ymax]])
    cell, cell_rid, _ = clip_rings(
        np.tile(box, (k, 1)), np.repeat(np.arange(k), 4), plane_lo, plane_n, normal, offset
    )
    return cell, cell_rid.astype(np.intp), share


def _edges(coords: FloatArray, first: IntArray) -> tuple[FloatArray, FloatArray]:
    """Each edge of counter-clockwise rings ``coords[first[r]:first[r + 1]]`` as the
    half-plane ``normal . q <= offset`` holding the ring."""
    nxt = np.arange(1, len(coords) + 1)
    some = first[1:] > first[:-1]
    nxt[first[1:][some] - 1] = first[:-1][some]
    step = coords[nxt] - coords
    normal = np.column_stack([step[:, 1], -step[:, 0]])
    return normal, np.einsum("ij,ij->i", normal, coords)


def _sorted(parts: list[tuple[FloatArray, IntArray]]) -> tuple[FloatArray, IntArray]:
    """Vertices of rings gathered in pieces, sorted by ring (each ring stays in order)."""
    coords = np.concatenate([c for c, _ in parts])
    rid = np.concatenate([r for _, r in parts]).astype(np.intp)
    by = np.argsort(rid, kind="stable")
    return coords[by], rid[by]


def _boxes(coords: FloatArray, first: IntArray, rings: IntArray) -> FloatArray:
    """``(len(rings), 4)`` bounding boxes of the (non-empty) rings ``rings``."""
    s = first[rings]
    return np.column_stack(
        [
            np.minimum.reduceat(coords[:, 0], s),
            np.minimum.reduceat(coords[:, 1], s),
            np.maximum.reduceat(coords[:, 0], s),
            np.maximum.reduceat(coords[:, 1], s),
        ]
    ).reshape(-1, 4)


def limited_regions(
    world: World,
    positions: FloatArray,
    access: IntArray,
    radius: FloatArray,
    definition: str,
    index: Callable[[int], PieceIndex],
    *,
    max_edge: float | None = None,
    order: int = 4,
) -> Regions:
    """The exact r-limited cells' fragments: one per robot and atom of its domain it meets.

    ``index(a)`` is the :class:`PieceIndex` of atom ``a`` (the backend keeps them); see the
    module docstring for the method.
    """
    n = len(positions)
    a = world.arena
    diagonal = math.hypot(a.width, a.height)
    big = 2.0 * diagonal  # a disc this large holds the arena: the same as none
    R = 0.5 * np.minimum(radius, 2.0 * big)
    reach = world.domain_atoms[access]
    atoms = [t.geometry for t in world.atoms]
    abox = shapely.bounds(np.array(atoms, dtype=object))
    lo, hi = positions - R[:, None], positions + R[:, None]
    meets = (
        (lo[:, None, 0] <= abox[None, :, 2])
        & (hi[:, None, 0] >= abox[None, :, 0])
        & (lo[:, None, 1] <= abox[None, :, 3])
        & (hi[:, None, 1] >= abox[None, :, 1])
    )
    job_robot, job_atom = np.nonzero(reach & meets)
    k = len(job_robot)
    centre, Rj = positions[job_robot], R[job_robot]
    # Each job's competitors: the robots its robot hears (under capable, those that reach its
    # atom). First its robot's nearest few only: a competitor farther than twice the farthest
    # point of the region they leave cannot cut it (its bisector is farther than that point),
    # so only jobs whose region reaches beyond half the distance to the last of them take the
    # nearest four times as many, and so on.
    heard = np.minimum(radius, 2.0 * big)
    tree = cKDTree(positions)
    share = np.ones(k)
    parts: list[tuple[FloatArray, IntArray]] = []
    todo = np.arange(k)
    few = _NEAREST
    while len(todo):
        robots = np.unique(job_robot[todo])
        m = min(few, n - 1)
        count = np.zeros(n, dtype=np.intp)
        last = np.full(n, np.inf)
        nbrs = np.empty(0, dtype=np.intp)
        if m > 0:
            d, nbr = tree.query(positions[robots], m + 1)
            d, nbr = d.reshape(len(robots), -1), nbr.reshape(len(robots), -1)
            if m < n - 1:
                last[robots] = d[:, -1]
            ok = (nbr != robots[:, None]) & (d <= heard[robots, None])
            count[robots] = ok.sum(axis=1)
            nbrs = nbr[ok].astype(np.intp)
        indptr = np.zeros(n + 1, dtype=np.intp)
        np.cumsum(count, out=indptr[1:])
        got, rid, got_share = _cells(
            positions, reach, job_robot, job_atom, todo, indptr, nbrs, definition, a
        )
        far = _ring_max(np.hypot(*(got - centre[todo[rid]]).T), rid, len(todo))
        reach_out = 2.0 * np.minimum(far, Rj[todo])  # the region is the cell cut to the disc
        more = np.minimum(heard[job_robot[todo]], reach_out) > last[job_robot[todo]]
        done = ~more[rid]
        parts.append((got[done], todo[rid[done]]))
        share[todo[~more]] = got_share[~more]
        todo = todo[more]
        few *= 4
    # The cells P (convex, counter-clockwise); the disc cuts those that reach beyond R.
    cell, cell_rid = _sorted(parts)
    first = _starts(cell_rid, k)
    has = np.diff(first) >= 3
    far = _ring_max(np.hypot(*(cell - centre[cell_rid]).T), cell_rid, k)
    cut = has & (far > Rj)
    bounds = np.full((k, 4), np.nan)
    ok = np.flatnonzero(has)
    if len(ok):
        bounds[ok] = _boxes(cell, first, ok)
    disc_box = np.column_stack([centre - Rj[:, None], centre + Rj[:, None]])
    bounds[cut, :2] = np.maximum(bounds[cut, :2], disc_box[cut, :2])
    bounds[cut, 2:] = np.minimum(bounds[cut, 2:], disc_box[cut, 2:])
    cell_normal, cell_offset = _edges(cell, first)

    def disc_polygons(jobs: IntArray) -> tuple[FloatArray, IntArray]:
        """The inscribed polygons of the discs of ``jobs`` cut to their cells (local rid)."""
        sides = disc_sides()
        coords, rid, _ = clip_rings(
            _disc_ring(centre[jobs], Rj[jobs], sides),
            np.repeat(np.arange(len(jobs)), sides),
            first[jobs],
            np.diff(first)[jobs],
            cell_normal,
            cell_offset,
        )
        return coords, rid

    def regions(jobs: IntArray) -> tuple[FloatArray, IntArray]:
        """The regions of ``jobs``: each cell, or its disc's polygon where the disc cuts it."""
        plain, round_ = jobs[~cut[jobs]], jobs[cut[jobs]]
        sel = _mask(plain, k)[cell_rid]
        poly, poly_rid = disc_polygons(round_)
        return _sorted([(cell[sel], cell_rid[sel]), (poly, round_[poly_rid].astype(np.intp))])

    green = world.density.x_primitives(np.zeros(1), np.zeros(1)) is not None
    status = np.zeros(k, dtype=np.int8)
    lines: list[tuple[FloatArray, IntArray, IntArray]] = []  # (coords, local rid, owner job)
    caps: list[tuple[Caps, IntArray]] = []
    for atom in np.unique(job_atom[has]):
        jobs = np.flatnonzero(has & (job_atom == atom))
        idx = index(int(atom))
        status[jobs] = idx.classify(bounds[jobs])
        inside = jobs[status[jobs] == INSIDE]
        whole = inside[~cut[inside]]
        if len(whole):
            sel = _mask(whole, k)[cell_rid]
            lines.append((cell[sel], np.searchsorted(whole, cell_rid[sel]), whole))
        arcs = inside[cut[inside]]
        if len(arcs) and green:
            # Inside the atom the region is the cell cut to the disc, integrated exactly.
            sel = _mask(arcs, k)[cell_rid]
            rid = np.searchsorted(arcs, cell_rid[sel])
            q, q_rid, cap = cut_to_disc(cell[sel], rid, centre[arcs], Rj[arcs])
            lines.append((q, q_rid, arcs))
            caps.append((cap, arcs))
        mixed = jobs[status[jobs] == MIXED]
        if len(mixed):
            # Near the atom's boundary its rings are clipped by the region: the cell, or the
            # cell cut to the disc's polygon.
            clip, clip_rid = regions(mixed)
            clip_first = _starts(clip_rid, k)
            normal, offset = _edges(clip, clip_first)
            coords, rid, box_of = idx.tree.near(bounds[mixed])
            job = mixed[box_of]
            out, crid, _ = clip_rings(
                coords,
                rid,
                clip_first[job],
                np.diff(clip_first)[job],
                normal,
                offset,
                bounds[job],
            )
            lines.append((out, crid, job))
    moments = Moments(np.zeros(k), np.zeros((k, 2)), np.zeros((k, 2, 2)))
    if lines and green:
        base = np.cumsum([0] + [len(o) for _, _, o in lines[:-1]])
        moments = oriented_ring_moments(
            np.concatenate([c for c, _, _ in lines]),
            np.concatenate([r + b for (_, r, _), b in zip(lines, base, strict=True)]),
            np.concatenate([o for _, _, o in lines]),
            k,
            world.density,
            max_edge=max_edge,
            order=order,
        )
        edge = _edge_length(world.density, max_edge)
        for cap, owner in caps:
            cm = cap_moments(cap, centre[owner], Rj[owner], owner, k, world.density, edge, order)
            moments = Moments(
                moments.mass + cm.mass, moments.first + cm.first, moments.second + cm.second
            )

    def fragments() -> NDArray[np.object_]:
        out = np.empty(k, dtype=object)
        out[:] = [shapely.Polygon()] * k
        ok = np.flatnonzero(has & ((status == INSIDE) | (status == MIXED)))
        if len(ok):
            coords, rid = regions(ok)
            shown = np.unique(rid)
            rings = shapely.linearrings(coords, indices=np.searchsorted(shown, rid))
            out[shown] = shapely.polygons(rings)
            mixed = shown[status[shown] == MIXED]
            geoms = np.array(atoms, dtype=object)[job_atom[mixed]]
            out[mixed] = shapely.intersection(out[mixed], geoms)
        return out

    if k and not green:
        moments = polygon_moments(fragments(), world.density, max_edge=max_edge, order=order)
    owners = np.column_stack([np.arange(k), job_robot, share]).astype(float)
    return Regions(moments, owners, fragments)


class LimitedPartitioner(Partitioner):
    """A backend's partitioner whose robots hear only the robots within their radius.

    Each call returns the backend's r-limited partition (:meth:`Partitioner.limited`):
    robot i's cell is its terrain-aware cell cut to ``B(p_i, r_i / 2)``.

    Parameters
    ----------
    inner : Partitioner
        The backend's partitioner (``exact`` or ``grid``).
    radius : float or (n,) array
        The communication radius (m), one for all or one per robot (``None``/``inf``:
        centralised).

    Examples
    --------
    >>> from terracover import Arena, Species, TerrainSpec, Uniform, build_world
    >>> from terracover.partition import make_partitioner
    >>> world = build_world([TerrainSpec("ground", rest=True)], [Species("r", ("ground",))],
    ...                     Uniform(1.0), Arena(0.0, 2.0, 0.0, 1.0))
    >>> p = [[0.5, 0.5], [1.5, 0.5]]
    >>> part = LimitedPartitioner(make_partitioner(world), 0.6)(p, world.locate(["r"] * 2, p))
    >>> [round(c.area, 4) for c in part.cells]  # discs of radius 0.3 (as 71-gons) in the cells
    [0.2824, 0.2824]
    """

    def __init__(self, inner: Partitioner, radius: ArrayLike) -> None:
        if not isinstance(inner, Partitioner):
            raise ArgumentError(f"LimitedPartitioner needs a Partitioner, got {inner!r}")
        super().__init__(inner.world, inner.definition)
        self.inner = inner
        self.backend = inner.backend
        self.radius = radius

    def _compute(self, positions: FloatArray, access: IntArray) -> Partition:
        return self.inner.limited(positions, access, radii(self.radius, len(positions)))

    def with_density(self, density: Density) -> Partitioner:
        """The same radii over the backend's partitioner for another density."""
        return LimitedPartitioner(self.inner.with_density(density), self.radius)

    def _density_changed(self) -> None:
        """Nothing here depends on the density: the backend's partitioner holds the caches."""


def limit(inner: Partitioner, radius: ArrayLike | None) -> Partitioner:
    """``inner`` if ``radius`` is ``None`` (centralised), else its :class:`LimitedPartitioner`.

    Examples
    --------
    >>> from terracover import Arena, Species, TerrainSpec, Uniform, build_world
    >>> from terracover.partition import make_partitioner
    >>> world = build_world([TerrainSpec("ground", rest=True)], [Species("r", ("ground",))],
    ...                     Uniform(1.0), Arena(0.0, 2.0, 0.0, 1.0))
    >>> inner = make_partitioner(world)
    >>> type(limit(inner, 0.5)).__name__, limit(inner, None) is inner
    ('LimitedPartitioner', True)
    """
    return inner if radius is None else LimitedPartitioner(inner, radius)


def masked_labels(
    points: FloatArray,
    weight: FloatArray,
    labels: IntArray,
    owners: FloatArray,
    positions: FloatArray,
    radius: FloatArray,
) -> tuple[IntArray, FloatArray]:
    """A raster partition's fragment labels cut to the discs, and the fragments' raster sums.

    ``labels`` give each raster cell's fragment (``-1`` none), ``owners`` the ``(fragment,
    robot, share)`` rows; a raster cell stays in its fragment if its centre is within
    ``radius / 2`` of the fragment's robot (of the smallest radius among robots that share it,
    robots at one place). Returns the new labels and ``(6, k)`` sums of ``weight * [1, x, y,
    x x, x y, y y]`` per fragment.
    """
    frag = owners[:, 0].astype(np.intp)
    robot = owners[:, 1].astype(np.intp)
    k = int(frag.max()) + 1 if len(frag) else 0
    half = np.full(k, np.inf)
    np.minimum.at(half, frag, 0.5 * radius[robot])
    centre = np.zeros((k, 2))
    centre[frag] = positions[robot]  # robots sharing a fragment are at one place
    ok = labels >= 0
    f = labels[ok]
    d2 = ((points[ok] - centre[f]) ** 2).sum(axis=1)
    out = labels.copy()
    out[np.flatnonzero(ok)[d2 > half[f] ** 2]] = -1
    keep = out >= 0
    x, y, w, g = points[keep, 0], points[keep, 1], weight[keep], out[keep]
    sums: FloatArray = np.stack(
        [np.bincount(g, w * v, minlength=k) for v in (np.ones_like(x), x, y, x * x, x * y, y * y)]
    ).astype(float)
    return out, sums
