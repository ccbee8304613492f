"""The world: the arena, the terrains and their components, the species and their accessible
domains, and the density (paper, Section II).

:func:`build_world` checks that the terrains tile the arena and finds every species' accessible
domains; :meth:`World.locate` gives each robot its own.
"""

from terracover.world.arena import ROBOTARIUM, Arena, as_points
from terracover.world.density import CallableDensity, Density, Gaussian, GaussianMixture, Uniform
from terracover.world.raster_density import RasterDensity
from terracover.world.species import AccessibleDomain, Species
from terracover.world.terrain import Region, Terrain, TerrainComponent, TerrainSpec
from terracover.world.world import World, build_world

__all__ = [
    "ROBOTARIUM",
    "AccessibleDomain",
    "Arena",
    "CallableDensity",
    "Density",
    "Gaussian",
    "GaussianMixture",
    "RasterDensity",
    "Region",
    "Species",
    "Terrain",
    "TerrainComponent",
    "TerrainSpec",
    "Uniform",
    "World",
    "as_points",
    "build_world",
]
