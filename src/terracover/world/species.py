"""Species, their feasible sets F_s and accessible domains A_{i,s(i)} (paper, Section II).

A species names the terrains it can operate on; its feasible set is their union. Every
connected component of a feasible set is an :class:`AccessibleDomain`: a robot's accessible
domain is the one that holds its position. Components are unions of terrain components (the
"atoms" of the world), joined when they share a boundary of positive length.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy.sparse import csr_array
from scipy.sparse.csgraph import connected_components
from shapely.geometry.base import BaseGeometry

from terracover.errors import ArgumentError, TerrainError
from terracover.expr import Inequality
from terracover.settings import setting, validate
from terracover.world.terrain import Terrain, TerrainComponent, _solid

__all__ = ["AccessibleDomain", "Constraint", "Species", "adjacency", "build_domains"]


@dataclass(frozen=True)
class Species:
    """A mobility type: a name and the terrains it can operate on.

    Examples
    --------
    >>> Species("rabbit", ("ground",)).terrains
    ('ground',)
    """

    name: str
    terrains: tuple[str, ...]
    communication_radius: float | None = setting(
        None,
        "This species' own communication radius (default: controller.communication_radius).",
        unit="m",
        kind="number",
        positive=True,
        maximum=1e6,
    )

    def __post_init__(self) -> None:
        validate(self)
        if not isinstance(self.name, str) or not self.name.strip():
            raise TerrainError(f"a species needs a non-empty name, got {self.name!r}")
        terrains = self.terrains
        if isinstance(terrains, str) or not isinstance(terrains, Sequence):
            raise ArgumentError(
                f"species {self.name!r}: terrains must be a sequence of terrain names, got "
                f"{terrains!r}"
            )
        if not all(isinstance(t, str) for t in terrains):
            raise ArgumentError(
                f"species {self.name!r}: terrains must be names (strings), got {terrains!r}"
            )
        object.__setattr__(self, "terrains", tuple(terrains))
        if not self.terrains:
            raise TerrainError(f"species {self.name!r} names no terrain")
        if len(set(self.terrains)) != len(self.terrains):
            raise TerrainError(f"species {self.name!r} names a terrain twice: {self.terrains}")


@dataclass(frozen=True)
class Constraint:
    """One smooth function ``c(q)`` of the domain's description: the domain lies in ``c >= 0``.

    ``negate=True`` stands for the outside of a forbidden one-inequality region, ``c = -g``.
    """

    inequality: Inequality
    negate: bool = False

    @property
    def text(self) -> str:
        g = str(self.inequality.function)
        return f"-({g}) >= 0" if self.negate else f"{g} >= 0"

    @property
    def polynomial_degree(self) -> int | None:
        return self.inequality.function.polynomial_degree()

    def value(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        v = self.inequality.value(points)
        return -v if self.negate else v

    def gradient(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        d = self.inequality.gradient(points)
        return -d if self.negate else d

    def hessian(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        h = self.inequality.hessian(points)
        return -h if self.negate else h


@dataclass(frozen=True, eq=False)
class AccessibleDomain:
    """A connected component of a species' feasible set.

    Attributes
    ----------
    name : str
        Readable and stable: the terrains it holds whole (``"ground+water"``), else the terrain
        components it holds (``"ground.2"``).
    species : str
    index : int
        Position in :attr:`terracover.world.World.domains`.
    atoms : tuple of int
        Indices of the terrain components (:attr:`World.atoms`) it is made of.
    geometry : shapely geometry
    constraints : tuple of Constraint or None
        A closed-form description ``{q : c(q) >= 0 for all c}`` (within the arena) used for the
        terrain barriers; ``()`` when the domain is the whole arena; ``None`` when no closed-form
        description is known (a union of several regions next to a 'rest' terrain).
    """

    name: str
    species: str
    index: int
    atoms: tuple[int, ...]
    geometry: BaseGeometry
    constraints: tuple[Constraint, ...] | None

    @property
    def area(self) -> float:
        return float(self.geometry.area)


def adjacency(atoms: Sequence[TerrainComponent], tol: float) -> NDArray[np.bool_]:
    """Which terrain components share a boundary longer than ``10 tol``.

    Independently traced boundaries can differ by up to the polylines' tolerance, so shared
    boundaries are found by buffering: the overlap of two ``tol``-buffers has area about
    ``2 tol L`` along a shared boundary of length ``L``, and about ``tol^2`` at a corner touch.
    """
    n = len(atoms)
    adj = np.zeros((n, n), dtype=bool)
    grown = [shapely.buffer(a.geometry, tol) for a in atoms]
    for i in range(n):
        for j in range(i + 1, n):
            if not shapely.intersects(grown[i], atoms[j].geometry):
                continue
            shared = shapely.intersection(grown[i], grown[j]).area / (2.0 * tol)
            adj[i, j] = adj[j, i] = shared > 10.0 * tol
    return adj


def _name(members: Sequence[int], atoms: Sequence[TerrainComponent]) -> str:
    by_terrain: dict[str, list[TerrainComponent]] = {}
    for k in members:
        by_terrain.setdefault(atoms[k].terrain, []).append(atoms[k])
    words = []
    for terrain, held in by_terrain.items():
        total = sum(1 for a in atoms if a.terrain == terrain)
        if len(held) == total:
            words.append(terrain)
        else:
            words.extend(a.name for a in held)
    return "+".join(words)


def _constraints(
    members: Sequence[int],
    geometry: BaseGeometry,
    species: Species,
    atoms: Sequence[TerrainComponent],
    terrains: Sequence[Terrain],
    arena: BaseGeometry,
    tol: float,
) -> tuple[Constraint, ...] | None:
    if _solid(shapely.difference(arena, geometry), tol).is_empty:
        return ()
    by_name = {t.name: t for t in terrains}
    region_index = atoms[members[0]].region if len(members) == 1 else None
    if region_index is not None:
        region = by_name[atoms[members[0]].terrain].regions[region_index]
        return tuple(Constraint(q) for q in region.inequalities)
    # Otherwise describe the domain by what it must avoid: the forbidden regions. Only regions of
    # one inequality have a smooth outside; anything else needs a synthesised barrier.
    forbidden = [t for t in terrains if t.name not in species.terrains]
    if any(t.kind != "inequalities" for t in forbidden):
        return None
    out = []
    for t in forbidden:
        for r in t.regions:
            if len(r.inequalities) != 1:
                return None
            out.append(Constraint(r.inequalities[0], negate=True))
    return tuple(out)


def build_domains(
    species: Sequence[Species],
    terrains: Sequence[Terrain],
    atoms: Sequence[TerrainComponent],
    adj: NDArray[np.bool_],
    arena: BaseGeometry,
    tol: float,
) -> tuple[AccessibleDomain, ...]:
    """Every accessible domain of every species, species by species."""
    known = {t.name for t in terrains}
    domains: list[AccessibleDomain] = []
    for sp in species:
        unknown = [t for t in sp.terrains if t not in known]
        if unknown:
            raise TerrainError(
                f"species {sp.name!r} names unknown terrain {unknown[0]!r}; "
                f"terrains are: {', '.join(sorted(known))}"
            )
        own = np.array([k for k, a in enumerate(atoms) if a.terrain in sp.terrains])
        _, labels = connected_components(csr_array(adj[np.ix_(own, own)]), directed=False)
        groups = [tuple(int(k) for k in own[labels == lab]) for lab in np.unique(labels)]
        groups.sort(key=lambda g: g[0])
        for members in groups:
            geom = shapely.unary_union([atoms[k].geometry for k in members])
            domains.append(
                AccessibleDomain(
                    name=_name(members, atoms),
                    species=sp.name,
                    index=len(domains),
                    atoms=members,
                    geometry=geom,
                    constraints=_constraints(members, geom, sp, atoms, terrains, arena, tol),
                )
            )
    return tuple(domains)
