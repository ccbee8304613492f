"""Reading a ``density: {kind: raster, ...}`` section: a density image placed in the arena.

Part of :func:`terracover.scenario.parse.parse_scenario`. The file is relative to the scenario
file, as map files are; every error (missing file, not a 2-D raster, a negative or NaN pixel)
is located at ``density.file`` (or ``density.extent``).
"""

from __future__ import annotations

from pathlib import Path as FsPath
from typing import Any

from terracover.errors import ArgumentError, ScenarioError
from terracover.scenario.reader import Reader
from terracover.scenario.terrains import _map_file, raster_extent
from terracover.scenario.yamlsource import Path
from terracover.world.arena import Arena
from terracover.world.raster_density import RasterDensity

__all__ = ["raster_density"]


def raster_density(
    r: Reader,
    path: Path,
    t: dict[str, Any],
    arena: Arena,
    base: FsPath | None,
    sources: dict[str, Any],
) -> RasterDensity:
    """The raster density of section ``t`` (already checked against ``density.raster``).

    The extent is the section's, else the file's own (GeoTIFF), else the arena.
    """
    from terracover.io.density_maps import read_density_raster

    fp: Path = (*path, "file")
    file = _map_file(r, fp, t["file"], base)
    try:
        image = read_density_raster(file)
    except ScenarioError as exc:
        raise r.fail(fp, exc.message) from None
    default = image.extent if image.extent is not None else arena
    extent = raster_extent(r, path, t, default)
    try:
        density = RasterDensity(image.values, extent, crs=image.crs)
    except ArgumentError as exc:
        raise r.fail(fp, f"{file.name}: {exc.message}") from None
    sources["density"] = dict(t)
    return density
