"""The world: arena, terrains, species, their accessible domains, and the density."""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from terracover.errors import ArgumentError, PlacementError, TerrainError
from terracover.world.arena import Arena, as_points
from terracover.world.density import Density
from terracover.world.polygonize import (
    DEFAULT_RESOLUTION,
    DEFAULT_TOLERANCE,
    check_geometry_settings,
)
from terracover.world.species import AccessibleDomain, Species, adjacency, build_domains

if TYPE_CHECKING:
    from terracover.geo.frame import GeoFrame
from terracover.world.terrain import (
    Terrain,
    TerrainComponent,
    TerrainSpec,
    build_terrains,
    component_table,
)

__all__ = ["World", "build_world"]


@dataclass(frozen=True, eq=False)
class World:
    """Everything about the domain that does not depend on where the robots are.

    Build it with :func:`build_world`. ``atoms`` are all terrain components (the pieces every
    accessible domain is made of); ``domains`` are all accessible domains of all species.
    """

    arena: Arena
    terrains: tuple[Terrain, ...]
    species: tuple[Species, ...]
    density: Density
    atoms: tuple[TerrainComponent, ...]
    domains: tuple[AccessibleDomain, ...]
    tolerance: float
    #: Where the world is on the Earth (a geographic site's metric frame), or ``None``.
    frame: GeoFrame | None = None

    @cached_property
    def species_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.species)

    @cached_property
    def domain_atoms(self) -> NDArray[np.bool_]:
        """``(n_domains, n_atoms)``: which atoms each accessible domain is made of."""
        table = np.zeros((len(self.domains), len(self.atoms)), dtype=bool)
        for d in self.domains:
            table[d.index, list(d.atoms)] = True
        return table

    @cached_property
    def locate_tolerance(self) -> float:
        """How far (m) outside a domain's polygon a point may be and still be located in it.

        The polygons are within ``tolerance`` of the true boundaries, so a robot exactly on a
        true boundary may be up to that far outside its polygon.
        """
        return 10.0 * self.tolerance + 1e-9

    def species_index(self, names: Sequence[str]) -> NDArray[np.intp]:
        """Map species names to indices into :attr:`species`, with a hint for a typo.

        Raises
        ------
        PlacementError
            Naming the robot (its row) whose species is unknown.
        """
        if isinstance(names, str) or not (
            isinstance(names, Sequence) or (isinstance(names, np.ndarray) and names.ndim == 1)
        ):
            raise ArgumentError(
                f"species must be a sequence of names, one per robot, got {names!r}"
            )
        lookup = {s: k for k, s in enumerate(self.species_names)}
        out = np.empty(len(names), dtype=np.intp)
        for i, name in enumerate(names):
            if not isinstance(name, str) or name not in lookup:
                hint = difflib.get_close_matches(str(name), self.species_names, n=1)
                extra = f"; did you mean {hint[0]!r}?" if hint else ""
                raise PlacementError(
                    f"robot {i} has unknown species {name!r} (species are: "
                    f"{', '.join(self.species_names)}){extra}",
                    robot=i,
                )
            out[i] = lookup[name]
        return out

    def atom_at(self, points: ArrayLike) -> NDArray[np.intp]:
        """Index of the terrain component holding each point (nearest one on a boundary)."""
        p = as_points(points)
        if len(p) == 0:
            return np.empty(0, dtype=np.intp)
        geoms = np.array([a.geometry for a in self.atoms], dtype=object)
        pts = shapely.points(p)
        dist = shapely.distance(geoms[:, None], pts[None, :])
        return np.argmin(dist, axis=0).astype(np.intp)

    def locate(self, species: Sequence[str], positions: ArrayLike) -> NDArray[np.intp]:
        """The accessible domain (index into :attr:`domains`) of each robot.

        ``A_{i,s(i)}(p_i)`` is the component of the species' feasible set that holds ``p_i``
        (paper, Section II).

        Raises
        ------
        PlacementError
            A robot outside the arena, or on a terrain its species cannot use (naming the robot,
            its species, its position and the terrain component it is on).
        """
        p = as_points(positions, "positions")
        if isinstance(species, str) or not (
            isinstance(species, Sequence) or (isinstance(species, np.ndarray) and species.ndim == 1)
        ):
            raise ArgumentError(
                f"species must be a sequence of names, one per robot, got {species!r}"
            )
        if len(species) != len(p):
            raise PlacementError(f"{len(species)} species for {len(p)} positions")
        sp = self.species_index(species)
        tol = self.locate_tolerance
        outside = ~self.arena.contains(p, tol=tol)
        if outside.any():
            i = int(np.flatnonzero(outside)[0])
            raise PlacementError(
                f"robot {i} ({species[i]}) at ({p[i, 0]:.6g}, {p[i, 1]:.6g}) is outside the arena "
                f"[{self.arena.xmin:g}, {self.arena.xmax:g}] x [{self.arena.ymin:g}, "
                f"{self.arena.ymax:g}]",
                robot=i,
            )
        out = np.full(len(p), -1, dtype=np.intp)
        best = np.full(len(p), np.inf)
        pts = shapely.points(p)
        for d in self.domains:
            mine = np.flatnonzero(sp == self.species_names.index(d.species))
            if len(mine) == 0:
                continue
            dist = shapely.distance(d.geometry, pts[mine])
            take = (dist <= tol) & (dist < best[mine])
            out[mine[take]] = d.index
            best[mine[take]] = dist[take]
        lost = np.flatnonzero(out < 0)
        if len(lost):
            i = int(lost[0])
            atom = self.atoms[int(self.atom_at(p[i])[0])]
            usable = ", ".join(self.species[sp[i]].terrains)
            raise PlacementError(
                f"robot {i} ({species[i]}) at ({p[i, 0]:.6g}, {p[i, 1]:.6g}) is on terrain "
                f"{atom.terrain!r} ({atom.name}), which species {species[i]!r} cannot use "
                f"(it can use: {usable})",
                robot=i,
            )
        return out


def build_world(
    terrains: Sequence[TerrainSpec],
    species: Sequence[Species],
    density: Density,
    arena: Arena | None = None,
    *,
    tolerance: float = DEFAULT_TOLERANCE,
    resolution: int = DEFAULT_RESOLUTION,
    frame: GeoFrame | None = None,
) -> World:
    """Build and check a world (``frame``: where it is on the Earth, if anywhere).

    Raises
    ------
    TerrainError
        Terrains that overlap, leave a hole or have no area; species with unknown terrains or
        repeated names. Its fields name the terrain (and region) at fault where there is one.
    ArgumentError
        An argument of the wrong type, or a tolerance or resolution out of range.
    """
    arena = arena if arena is not None else Arena()
    if not isinstance(arena, Arena):
        raise ArgumentError(f"arena must be an Arena, got {arena!r}")
    check_geometry_settings(tolerance, resolution, arena)
    if isinstance(species, str) or not isinstance(species, Sequence):
        raise ArgumentError(f"species must be a sequence of Species, got {species!r}")
    for k, sp in enumerate(species):
        if not isinstance(sp, Species):
            raise ArgumentError(f"species[{k}] must be a Species, got {sp!r}")
    if not isinstance(density, Density):
        raise ArgumentError(
            f"density must be a Density (Gaussian, GaussianMixture, Uniform, CallableDensity), "
            f"got {density!r}"
        )
    if not species:
        raise TerrainError("at least one species is needed")
    names = [s.name for s in species]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise TerrainError(f"species names must be unique; repeated: {', '.join(dupes)}")
    built = build_terrains(terrains, arena, tolerance=tolerance, resolution=resolution)
    atoms = component_table(built)
    sliver = 10.0 * tolerance + 1e-9
    adj = adjacency(atoms, sliver)
    domains = build_domains(species, built, atoms, adj, arena.polygon, sliver)
    return World(arena, built, tuple(species), density, atoms, domains, tolerance, frame)
