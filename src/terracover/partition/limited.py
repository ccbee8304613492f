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
its robot.

**How they are computed.** By the lemma, the r-limited cells are the centralised cells cut to
the discs, and the centralised machinery of the backend computes them at its own price (the
``exact`` backend's kept Delaunay triangulations, pieces and compiled clip,
:mod:`terracover.partition.exact`; the ``grid`` backend's raster, masked by the discs,
:func:`masked_labels`). Which robots that takes is no matter: the set is the one robot i
computes from ``N_i``. In the diagram, the bisectors that bound ``V_i ∩ B(p_i, r_i/2)`` are
those of i's Delaunay neighbours within ``r_i``, the robots it hears: a bisector with a robot
farther than ``r_i`` lies farther than ``r_i / 2`` from ``p_i`` and misses the disc. Only
fragments that reach beyond ``R_i = r_i / 2`` meet the disc at all; the others are integrated
as in the centralised partition, and those that do are cut to it exactly
(:func:`terracover.partition.arcs.clip_to_discs`: the closed polylines of the fragment,
terrain boundaries included, with the circle's arcs integrated by Green's theorem; no
polygonal disc). Robots that share a site (within ``MERGE_DISTANCE``) share the disc of the
smallest radius among them, as the ``grid`` backend does. Who hears whom, for figures and
counts, is :func:`communication_graph` (a k-d tree, never all pairs).

**Cost.** The partition with a radius is the centralised one plus the cut of the rings that
leave their discs. One compiled scan per piece finds the rings that may (at 10,000 robots on
paper-exp2, per step, 2,207 of 10,265 rings at ``r = 0.05`` m, 24 of 10,288 at 0.1 m, none at
0.2 m: ``python -m benchmarks.phases --sizes 10000 --warmup 3 --radius R``, ``--steps 30`` at
0.05 m, 10 at 0.1 and 0.2 m); where none may, the rings are integrated as in the centralised
partition and the discs are not even made. Else, for a Gaussian mixture with the compiled
kernels, the rings are cut and integrated in one pass
(:func:`~terracover.partition.arcs.cut_ring_moments`): their edges whole in their discs as the
centralised partition sums them (an edge two cells share once, wherever both copies are whole),
then each leaving ring walked once for the parts of its other edges inside its disc and its
arcs; other densities lay the cut rings out (:meth:`Discs.cut_then_integrated`). What the cut
adds at ``r = 0.05`` m and 10,000 robots is that walk, 3.3 ms per step, against a centralised
step of about 36 ms; the robots move less, so the carried-over triangulations cost 1.6 ms less
(``python -m benchmarks.phases --sizes 10000 --steps 30 --warmup 3 [--radius 0.05]``). The
earlier route, a separate per-(robot, atom) numpy pipeline with a k-d tree of each robot's
nearest robots, cost 2.7-4.6 times the centralised step at 10,000 robots; the centralised
pipeline already carries its Delaunay triangulations from step to step
(:mod:`terracover.partition.kinetic`), so it is the one reused. Measured (``python -m
benchmarks.communication --sizes 1000 10000 --radii 0.05 0.1 0.2 0.5 --repeats 5 --rounds 3``,
all controllers side by side, ratios paired step by step, load average 0.70-0.97): the step
with a radius at 0.99 / 0.96 / 1.02 / 0.99 times the centralised step at 10,000 robots for r =
0.05 / 0.1 / 0.2 / 0.5 m (the partition alone at 1.18 / 1.05 / 1.05 / 1.01), against 1.09 /
0.98 / 1.01 / 1.01 before the one pass, read the same hour; later in the run (``--sizes
10000 --radii 0.05 0.1 0.2 --warmup 30 --repeats 10 --rounds 2``) 1.03 / 0.95 / 1.01
(``benchmarks/README.md``, "Limited communication").

The cells' *polygons* (:attr:`Partition.cells`, for figures and ``owner``) are the fragments
cut to the disc's inscribed regular polygon with :func:`disc_sides` vertices: the least number
for which the sagitta ``R (1 - cos(pi / N))`` is at most :data:`DISC_TOLERANCE` ``* R`` (71
sides; its area is ``1 - 1.3e-3`` of the disc's), so that every point of them lies in the disc.
The moments (masses, centroids, costs) are the exact disc's. Densities without x-primitives
have no Green's theorem: their moments are those of these polygons.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from terracover.errors import ArgumentError
from terracover.partition import compiled
from terracover.partition.arcs import (
    cap_moments,
    carried_twins,
    clip_to_discs,
    cut_ring_moments,
    leaving_rings,
    ring_starts,
)
from terracover.partition.base import Partition, Partitioner
from terracover.partition.quadrature import (
    ARC_CHORD,
    Moments,
    _edge_length,
    oriented_ring_moments,
    polygon_moments,
)
from terracover.partition.static_edges import StaticEdges
from terracover.world.arena import Arena
from terracover.world.density import Density

__all__ = [
    "DISC_TOLERANCE",
    "Discs",
    "LimitedPartitioner",
    "communication_graph",
    "disc_radii",
    "disc_sides",
    "limit",
    "masked_labels",
    "polygon_rings",
    "radii",
    "split_leaving",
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
    if isinstance(radius, np.ndarray) and radius.dtype.kind == "f":
        arr = radius.astype(float, copy=False)  # each call of a LimitedPartitioner: no loop
    else:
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
            f"{float(arr[bad[0]])!r}"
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


def disc_radii(radius: FloatArray, arena: Arena) -> FloatArray:
    """Each robot's disc radius ``r_i / 2`` (m), ``inf`` where the disc holds the arena.

    A disc of radius at least the arena's diagonal, centred in the arena, holds it; beyond
    twice that (robots may stand a little outside), the disc is no disc.

    Examples
    --------
    >>> disc_radii(np.array([0.5, 100.0]), Arena(0.0, 2.0, 0.0, 1.0)).tolist()
    [0.25, inf]
    """
    half = 0.5 * np.asarray(radius, dtype=float)
    return np.where(half >= 2.0 * math.hypot(arena.width, arena.height), np.inf, half)


def polygon_rings(geoms: NDArray[np.object_]) -> tuple[FloatArray, IntArray, IntArray]:
    """The rings of (multi)polygons: exteriors counter-clockwise, holes clockwise, unclosed.

    Returns the vertices, each vertex's ring (``0 ..``, in order) and each ring's geometry.

    Examples
    --------
    >>> sq = shapely.box(0.0, 0.0, 2.0, 2.0).difference(shapely.box(0.5, 0.5, 1.0, 1.0))
    >>> xy, rid, of = polygon_rings(np.array([shapely.Polygon(), sq], dtype=object))
    >>> len(xy), rid.tolist().count(1), of.tolist()
    (8, 4, [1, 1])
    """
    parts, of_part = shapely.get_parts(geoms, return_index=True)
    polygonal = shapely.get_type_id(parts) == 3
    parts, of_part = shapely.orient_polygons(parts[polygonal]), of_part[polygonal]
    rings, of_ring = shapely.get_rings(parts, return_index=True)
    coords, rid = shapely.get_coordinates(rings, return_index=True)
    if len(coords) == 0:  # nothing but empty geometries
        return np.empty((0, 2)), np.empty(0, dtype=np.intp), np.empty(0, dtype=np.intp)
    closing = np.append(rid[1:] != rid[:-1], True)  # each ring's repeated first vertex
    return coords[~closing], rid[~closing].astype(np.intp), of_part[of_ring].astype(np.intp)


def split_leaving(
    rid: IntArray, leaving: NDArray[np.bool_], tag: IntArray | None, twin: IntArray | None
) -> tuple[IntArray, IntArray | None, IntArray, IntArray, IntArray | None]:
    """Closed polylines (``rid``: each vertex's ring, in order) split into the rings that stay
    in their discs and those ``leaving`` them (see :meth:`Discs.ring_moments`).

    Returns the tags for the whole, with the leaving rings' edges left out
    (:data:`~terracover.partition.quadrature.ARC_CHORD`), and the twins for the whole, with
    none in or across to a leaving ring; the leaving rings' vertices (``sel``), their rings
    numbered among themselves, and their twins among themselves (renumbered as ``sel``).

    Examples
    --------
    >>> rid = np.array([0, 0, 0, 1, 1, 1, 2, 2, 2])
    >>> twin = np.array([3, -1, 6, 0, -1, 7, 2, 5, -1])
    >>> stay_tag, stay_twin, sel, sub_rid, sub_twin = split_leaving(
    ...     rid, np.array([False, True, True]), None, twin)
    >>> stay_tag.tolist(), stay_twin.tolist()
    ([-1, -1, -1, -2, -2, -2, -2, -2, -2], [-1, -1, -1, -1, -1, -1, -1, -1, -1])
    >>> sel.tolist(), sub_rid.tolist(), sub_twin.tolist()
    ([3, 4, 5, 6, 7, 8], [0, 0, 0, 1, 1, 1], [-1, -1, 4, -1, 2, -1])
    """
    if compiled.ENABLED:
        empty = np.empty(0, dtype=np.intp)
        got = compiled.split_leaving(
            rid,
            leaving,
            empty if tag is None else tag.astype(np.intp, copy=False),
            empty if twin is None else twin.astype(np.intp, copy=False),
        )
        st, stw, sel, sub_rid, sub_twin = got
        return st, None if twin is None else stw, sel, sub_rid, None if twin is None else sub_twin
    out_of = leaving[rid]
    stay_tag = np.full(len(rid), -1, dtype=np.intp) if tag is None else tag.astype(np.intp)
    stay_tag[out_of] = ARC_CHORD
    sel = np.flatnonzero(out_of)
    sub_rid = (np.cumsum(leaving) - 1)[rid[sel]]
    if twin is None:
        return stay_tag, None, sel, sub_rid, None
    across = twin >= 0
    across[across] = out_of[twin[across]]
    stay_twin = np.where(out_of | across, -1, twin)
    new = np.full(len(rid), -1, dtype=np.intp)
    new[sel] = np.arange(len(sel))
    t = twin[sel]
    sub_twin = np.where(t >= 0, new[np.maximum(t, 0)], -1)
    return stay_tag, stay_twin, sel, sub_rid, sub_twin


@dataclass(frozen=True, eq=False)
class Discs:
    """The disc each fragment of a partition is cut to: ``centre`` ``(k, 2)`` and ``radius``
    ``(k,)`` (m; ``inf``: none), and how fragments are cut to them (see the module)."""

    centre: FloatArray
    radius: FloatArray

    @classmethod
    def of_fragments(
        cls, positions: FloatArray, half: FloatArray, owners: FloatArray, k: int
    ) -> Discs:
        """The discs of ``k`` fragments with owner rows ``(fragment, robot, share)``: each
        its robots' disc (robots sharing a fragment stand at one place), the smallest."""
        frag, robot = owners[:, 0].astype(np.intp), owners[:, 1].astype(np.intp)
        centre = np.zeros((k, 2))
        centre[frag] = positions.take(robot, axis=0)
        radius = np.full(k, np.inf)
        if len(frag) == k and bool((np.bincount(frag, minlength=k) == 1).all()):
            radius[frag] = half.take(robot)  # one robot per fragment, the common case
        else:
            np.minimum.at(radius, frag, half.take(robot))
        return cls(centre, radius)

    def subset(self, which: IntArray) -> Discs:
        """The discs of the fragments ``which``."""
        return Discs(self.centre[which], self.radius[which])

    def ring_moments(
        self,
        coords: FloatArray,
        rid: IntArray,
        owner: IntArray,
        k: int,
        density: Density,
        *,
        max_edge: float | None = None,
        order: int = 4,
        tag: IntArray | None = None,
        static: StaticEdges | None = None,
        twin: IntArray | None = None,
        maybe: NDArray[np.bool_] | None = None,
    ) -> Moments:
        """:func:`~terracover.partition.quadrature.oriented_ring_moments` of the closed
        polylines cut to their fragments' discs (ring ``r``, numbered in order, of fragment
        ``owner[r]`` of the ``k`` fragments); twin edges are kept where both come out whole.
        ``maybe`` (per ring): the rings that may leave their discs, if known (the others are
        not scanned).

        For a Gaussian mixture with the kernels on, the rings are cut and integrated in one
        compiled pass (:func:`~terracover.partition.arcs.cut_ring_moments`); else as
        :meth:`cut_then_integrated`, which lays the cut rings out. The same moments up to
        rounding.
        """
        terms = density.kernel_terms() if compiled.ENABLED else None
        if terms is None:
            return self.cut_then_integrated(
                coords, rid, owner, k, density, max_edge=max_edge, order=order, tag=tag,
                static=static, twin=twin, maybe=maybe,
            )  # fmt: skip
        edge = _edge_length(density, max_edge)
        return cut_ring_moments(
            coords, rid, owner, k, terms, self.centre, self.radius, edge=edge, order=order,
            tag=tag, static=static, twin=twin, maybe=maybe,
        )  # fmt: skip

    def cut_then_integrated(
        self,
        coords: FloatArray,
        rid: IntArray,
        owner: IntArray,
        k: int,
        density: Density,
        *,
        max_edge: float | None = None,
        order: int = 4,
        tag: IntArray | None = None,
        static: StaticEdges | None = None,
        twin: IntArray | None = None,
        maybe: NDArray[np.bool_] | None = None,
    ) -> Moments:
        """:meth:`ring_moments` by laying the cut rings out: the rings that stay in their
        discs are integrated where they are, the leaving ones' edges left out and no twin
        across to them; those that leave are gathered, cut
        (:func:`~terracover.partition.arcs.clip_to_discs`) and integrated with their arcs
        (:func:`~terracover.partition.arcs.cap_moments`) over their own fragments."""
        centre, radius = self.centre[owner], self.radius[owner]
        leaving = leaving_rings(coords, ring_starts(rid, len(owner)), centre, radius, maybe)

        def integrate(
            xy: FloatArray,
            ring: IntArray,
            of: IntArray,
            t: IntArray | None,
            tw: IntArray | None,
            rows: int = k,
        ) -> Moments:
            return oriented_ring_moments(
                xy, ring, of, rows, density, max_edge=max_edge, order=order, tag=t,
                static=static, twin=tw,
            )  # fmt: skip

        if not leaving.any():  # the rings are their own cut
            return integrate(coords, rid, owner, tag, twin)
        # The rings that stay in their discs, as they are: the others' edges left out
        # (ARC_CHORD), and no twin across to them. Then those that leave, cut, on their own.
        stay_tag, stay_twin, sel, sub_rid, sub_twin = split_leaving(rid, leaving, tag, twin)
        m = integrate(coords, rid, owner, stay_tag, stay_twin)
        rings = np.flatnonzero(leaving)
        # Their fragments, numbered among themselves: the sums below are as long as they are few.
        frags, own = np.unique(owner[rings], return_inverse=True)
        c, r = centre[rings], radius[rings]
        out, out_rid, source, caps = clip_to_discs(
            coords[sel],
            sub_rid,
            c,
            r,
            np.arange(len(sel), dtype=np.intp),
            np.ones(len(rings), bool),
        )
        # The points on the circles keep the cut's tags (ARC_CHORD: the chord of an arc).
        # (Without tags, the kept vertices get none: -1, never a static edge's number.)
        kept = np.full(len(source), -1, dtype=np.intp) if tag is None else tag[sel][source]
        sub_tag = np.where(source >= 0, kept, source)
        if sub_twin is not None:
            sub_twin = carried_twins(sub_twin, sub_rid, source)
        cut = integrate(out, out_rid, own, sub_tag, sub_twin, len(frags))
        edge = _edge_length(density, max_edge)
        arcs = cap_moments(caps, c, r, own, len(frags), density, edge, order)
        m.mass[frags] += cut.mass + arcs.mass
        m.first[frags] += cut.first + arcs.first
        m.second[frags] += cut.second + arcs.second
        return m

    def polygon_moments(
        self, geoms: NDArray[np.object_], density: Density, *, max_edge: float | None, order: int
    ) -> Moments:
        """The moments of (multi)polygons, one per fragment, cut to their discs."""
        out = polygon_moments(geoms, density, max_edge=max_edge, order=order)
        cut = np.flatnonzero(np.isfinite(self.radius))
        if len(cut):
            coords, rid, of = polygon_rings(geoms[cut])
            sub = self.subset(cut).ring_moments(
                coords, rid, of, len(cut), density, max_edge=max_edge, order=order
            )
            out.mass[cut], out.first[cut], out.second[cut] = sub.mass, sub.first, sub.second
        return out

    def polygons(self, geoms: NDArray[np.object_]) -> NDArray[np.object_]:
        """The fragments' polygons cut to their discs' inscribed polygons (for figures): only
        those that reach beyond the polygon's inscribed circle are cut."""
        out = geoms.copy()
        coords, of = shapely.get_coordinates(geoms, return_index=True)
        far = np.zeros(len(geoms))
        if len(coords):
            np.maximum.at(far, of, np.hypot(*(coords - self.centre[of]).T))
        sides = disc_sides()
        cut = np.flatnonzero(far > self.radius * math.cos(math.pi / sides))
        if len(cut):
            t = 2.0 * np.pi * np.arange(sides) / sides
            unit = np.column_stack([np.cos(t), np.sin(t)])
            ring = self.centre[cut, None, :] + self.radius[cut, None, None] * unit[None]
            discs = shapely.polygons(ring)
            out[cut] = shapely.intersection(geoms[cut], discs)
        return out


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

    Raises
    ------
    ArgumentError
        Here, radii per robot that are not positive numbers; at a call, a radius for all that
        is not one, or radii per robot for another number of robots.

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
        # One per robot: checked and made floats once, here, not at each call.
        per_robot = isinstance(radius, list | tuple) or np.ndim(radius) == 1
        self.radius = radii(radius, len(np.asarray(radius, dtype=object))) if per_robot else radius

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
