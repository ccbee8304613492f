"""Make the built-in field site's map: ``src/terracover/scenario/builtin/maps/coast-site.geojson``.

A made-up stretch of coast about 1.2 km x 1 km, placed at 48.30 N, 4.50 W (a coast in
Brittany, but the shapes are the project's own): ground to the north and west, a wavy shore,
a band of shallow water 60-120 m wide along it (both species), deep water beyond (turtles
only), and an island of ground ringed by shallows in the deep water. The polygons are written
in WGS 84 lon/lat (RFC 7946), six decimals (about 0.1 m). Ground is the rest of the arena, so
the file holds the two water terrains; the sea polygons reach past the site, and the
scenario's arena clips them.

Run from the repository root (needs the geo extra: pyproj)::

    python tools/make_field_site.py
    python tools/make_field_site.py --figure docs/figures/field-coast-site.png

The second also draws the built-in ``field-coast`` scenario's world (terrains, density, the
team's start) into a PNG; it needs no barrier synthesis, so it works before the site can run.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import shapely

from terracover.geo import GeoFrame

ORIGIN = (-4.5, 48.3)
#: Terrain colours of the figure: land brown, shallow water light blue, deep water dark blue.
COLORS = {"ground": "#b8a47c", "shallow": "#9ecae1", "deep": "#3f7fbf"}
OUT = (
    Path(__file__).resolve().parents[1] / "src/terracover/scenario/builtin/maps/coast-site.geojson"
)


def _shore(offset: float) -> shapely.LineString:
    """The shoreline (and lines parallel to it, ``offset`` m out to sea), in frame metres."""
    x = np.linspace(-900.0, 900.0, 181)
    y = 120.0 - 0.35 * x + 45.0 * np.sin(x / 110.0) + 20.0 * np.sin(x / 37.0 + 1.0)
    return shapely.LineString(np.column_stack([x, y])).offset_curve(-offset)


def _sea_below(line: shapely.LineString) -> shapely.Polygon:
    """The part of a big box south-east of ``line`` (the sea side)."""
    box = shapely.box(-900.0, -900.0, 900.0, 900.0)
    pieces = shapely.get_parts(shapely.ops.split(box, line))
    return min(pieces, key=lambda p: p.centroid.y + p.centroid.x)


def site() -> dict[str, shapely.Geometry]:
    """The terrains in frame metres: shallow (with the island's ring) and deep water."""
    import shapely.ops

    sea = _sea_below(_shore(0.0))
    deep = _sea_below(_shore(90.0))
    island = shapely.Point(260.0, -230.0).buffer(70.0, quad_segs=16)
    island = shapely.affinity.scale(island, 1.4, 0.9)
    ring = island.buffer(35.0, quad_segs=16)
    deep = deep.difference(ring)
    shallow = sea.difference(deep).difference(island)
    return {"shallow": shallow, "deep": deep}


def figure(path: Path) -> None:
    """The field-coast world and its team's start, as a PNG."""
    import terracover as tc
    from terracover.viz.drawing import (
        draw_robots,
        draw_world,
        legend_above,
        map_figsize,
        new_figure,
        species_colors,
        species_handles,
    )

    scenario = tc.load_scenario("field-coast")
    world = scenario.world
    fig, ax = new_figure(map_figsize(world), dpi=120)
    handles = draw_world(ax, world, colors=COLORS)
    species = scenario.species_of_team
    palette = species_colors(list(dict.fromkeys(species)))
    draw_robots(ax, scenario.positions, species, palette)
    legend_above(ax, [*handles, *species_handles(list(dict.fromkeys(species)), palette)])
    ax.set_xlabel("x (m, east of 4.50 W)")
    ax.set_ylabel("y (m, north of 48.30 N)")
    fig.savefig(path)
    print(f"wrote {path}")


def lonlat_features() -> dict[str, object]:
    """The site as a GeoJSON FeatureCollection in lon/lat (six decimals)."""
    frame = GeoFrame(lon=ORIGIN[0], lat=ORIGIN[1])
    features = []
    for name, geom in site().items():
        lonlat = shapely.transform(shapely.segmentize(geom, 10.0), frame.to_lonlat)
        lonlat = shapely.set_precision(lonlat, 1e-6)
        features.append(
            {
                "type": "Feature",
                "properties": {"terrain": name},
                "geometry": lonlat.__geo_interface__,
            }
        )
    return {"type": "FeatureCollection", "features": features}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--figure", type=Path, help="also draw the scenario's world to this PNG")
    args = parser.parse_args()
    data = lonlat_features()
    OUT.write_text(json.dumps(data, separators=(",", ":")) + "\n", encoding="utf-8")
    print(f"wrote {OUT} ({OUT.stat().st_size} bytes)")
    if args.figure is not None:
        figure(args.figure)


if __name__ == "__main__":
    main()
