"""Draw the example maps shipped with terracover (run once; the outputs are committed).

- ``river.png``: a 320 x 200 label image (1 cm pixels) of a river crossing the arena from top to
  bottom, two banks of ground and an island of ground in the river.
- ``lake.geojson``: a lake with a peninsula of ground reaching into it and a narrow harbour
  inlet of water cut into the east shore; ground is the rest of the arena.

Run: ``python examples/make_maps.py src/terracover/scenario/builtin/maps``
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import shapely
from PIL import Image

GROUND = (156, 204, 101)
WATER = (30, 90, 168)


def river(path: Path) -> None:
    nx, ny = 320, 200
    xs = -1.6 + 0.01 * (np.arange(nx) + 0.5)
    ys = 1.0 - 0.01 * (np.arange(ny) + 0.5)  # row 0 at the top
    X, Y = np.meshgrid(xs, ys)
    centre = 0.25 * np.sin(2.2 * Y) - 0.1
    water = np.abs(X - centre) < 0.28 + 0.06 * Y
    island = ((X - 0.0) / 0.14) ** 2 + ((Y - 0.15) / 0.3) ** 2 <= 1.0
    water &= ~island
    rgb = np.where(water[..., None], WATER, GROUND).astype(np.uint8)
    Image.fromarray(rgb, "RGB").save(path)


def lake(path: Path) -> None:
    t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    r = 0.75 + 0.08 * np.sin(3 * t) + 0.05 * np.cos(5 * t)
    body = shapely.Polygon(np.column_stack([-0.2 + 1.1 * r * np.cos(t), 0.75 * r * np.sin(t)]))
    peninsula = shapely.Polygon(
        [(-0.55, 1.0), (-0.35, 1.0), (-0.3, 0.1), (-0.42, -0.05), (-0.55, 0.1)]
    )
    harbour = shapely.box(0.6, -0.12, 1.35, 0.04)
    water = shapely.union(shapely.difference(body, peninsula), harbour).normalize()
    feature = {
        "type": "Feature",
        "properties": {"terrain": "water"},
        "geometry": shapely.geometry.mapping(water),
    }
    data = {"type": "FeatureCollection", "features": [feature]}
    path.write_text(json.dumps(data, separators=(",", ":"), default=list) + "\n")


if __name__ == "__main__":
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    river(out / "river.png")
    lake(out / "lake.geojson")
