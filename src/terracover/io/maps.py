"""Terrain from maps: label images (PNG, ``.npy``) and polygons (GeoJSON, WKT).

Raster maps are placed in the arena by their extent; each pixel is a square of terrain. Pixels
of one terrain are joined into polygons exactly along pixel edges, and the terrain's connected
components come from ``scipy.ndimage.label`` with 4-connectivity (pixels sharing an edge, the
default: it matches what a robot can drive through) or 8-connectivity (also pixels touching at a
corner). Vector maps are shapely (multi)polygons with holes; invalid polygons (self-intersecting
rings, ...) are refused with GEOS's reason.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from numbers import Integral
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy import ndimage
from shapely.geometry import shape
from shapely.geometry.base import BaseGeometry

from terracover.errors import ArgumentError, ScenarioError
from terracover.world.arena import Arena
from terracover.world.terrain import TerrainSpec

__all__ = [
    "load_label_image",
    "raster_terrains",
    "read_vector_map",
    "rgb_to_labels",
    "value_labels",
]


def _hex(color: str, source: str | None = None) -> tuple[int, int, int]:
    text = color.strip().lstrip("#") if isinstance(color, str) else ""
    if len(text) != 6 or any(c not in "0123456789abcdefABCDEF" for c in text):
        raise ScenarioError(f"colour must be '#rrggbb', found {color!r}", source)
    return (int(text[0:2], 16), int(text[2:4], 16), int(text[4:6], 16))


def rgb_to_labels(
    rgb: NDArray[np.uint8], colors: Mapping[str, str], source: str
) -> tuple[NDArray[np.intp], list[str]]:
    """Label each pixel of an ``(h, w, 3)`` image by the terrain whose colour it has.

    Raises
    ------
    ScenarioError
        A pixel whose colour is in no terrain's entry (naming the colour and a pixel), or a
        colour that is not ``#rrggbb``.
    ArgumentError
        ``rgb`` not an ``(h, w, 3)`` array (or ``(h, w, 4)``, whose alpha is ignored), or
        ``colors`` not a mapping.
    """
    arr = _array(rgb, "rgb")
    if arr.ndim != 3 or arr.shape[2] not in (3, 4) or not np.issubdtype(arr.dtype, np.integer):
        raise ArgumentError(
            f"rgb must be an (h, w, 3) integer array, got {arr.dtype} of shape {arr.shape}"
        )
    rgb = arr
    _check_mapping(colors, "colors")
    names = list(colors)
    labels = np.full(rgb.shape[:2], -1, dtype=np.intp)
    for k, name in enumerate(names):
        r, g, b = _hex(colors[name], source)
        labels[(rgb[..., 0] == r) & (rgb[..., 1] == g) & (rgb[..., 2] == b)] = k
    bad = np.argwhere(labels < 0)
    if len(bad):
        row, col = (int(v) for v in bad[0])
        c = "#{:02x}{:02x}{:02x}".format(*(int(v) for v in rgb[row, col, :3]))
        raise ScenarioError(
            f"{len(bad)} pixel(s) have a colour of no terrain, e.g. {c} at row {row}, "
            f"column {col}; terrain colours: " + ", ".join(f"{n} {colors[n]}" for n in names),
            source,
        )
    return labels, names


def load_label_image(
    path: str | Path,
    *,
    colors: Mapping[str, str] | None = None,
    values: Mapping[str, int] | None = None,
) -> tuple[NDArray[np.intp], list[str]]:
    """Read a label image: a PNG with ``colors`` (terrain -> ``#rrggbb``) or an ``.npy`` integer
    array with ``values`` (terrain -> integer). Row 0 is the top of the map (image convention).

    Raises
    ------
    ScenarioError
        The file is missing or unreadable, or its pixels do not match the terrains.
    ArgumentError
        ``path`` not a path, or ``colors`` / ``values`` not mappings.
    """
    path = _path(path)
    if colors is not None:
        _check_mapping(colors, "colors")
    if values is not None:
        _check_mapping(values, "values")
    source = str(path)
    if not path.exists():
        raise ScenarioError("map file does not exist", source)
    if path.suffix.lower() == ".npy":
        try:
            arr = np.load(path, allow_pickle=False)
        except (ValueError, OSError) as exc:
            raise ScenarioError(f"not a readable .npy array: {exc}", source) from None
        if arr.ndim != 2 or not np.issubdtype(arr.dtype, np.integer):
            raise ScenarioError(
                f"expected a 2-D integer array, found {arr.dtype} {arr.shape}", source
            )
        if not values:
            raise ScenarioError("an .npy map needs 'values' (terrain: integer)", source)
        return value_labels(arr, values, source)
    if not colors:
        raise ScenarioError("an image map needs 'colors' (terrain: '#rrggbb')", source)
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as img:
            rgb = np.asarray(img.convert("RGB"))
    except (UnidentifiedImageError, OSError) as exc:
        raise ScenarioError(f"image does not load: {exc}", source) from None
    return rgb_to_labels(rgb, colors, source)


def value_labels(
    arr: NDArray[np.generic], values: Mapping[str, int], source: str
) -> tuple[NDArray[np.intp], list[str]]:
    """Label each cell of a 2-D integer array by the terrain whose value it holds.

    Raises
    ------
    ScenarioError
        A cell whose value is in no terrain's entry (naming the value and a cell).
    """
    labels = np.full(arr.shape, -1, dtype=np.intp)
    names = list(values)
    for k, name in enumerate(names):
        labels[arr == values[name]] = k
    bad = np.argwhere(labels < 0)
    if len(bad):
        row, col = (int(v) for v in bad[0])
        raise ScenarioError(
            f"{len(bad)} cell(s) have a value of no terrain, e.g. {arr[row, col]} at row "
            f"{row}, column {col}",
            source,
        )
    return labels, names


def _mask_polygon(mask: NDArray[np.bool_], extent: Arena) -> BaseGeometry:
    """The union of the pixel squares of ``mask`` (row 0 at the top), exact along pixel edges."""
    ny, nx = mask.shape
    # One array of edge coordinates, so that neighbouring pixels share their edges exactly
    # (recomputing y0 and y1 per row differs by an ulp and leaves slivers between the rows).
    xe = np.linspace(extent.xmin, extent.xmax, nx + 1)
    ye = np.linspace(extent.ymax, extent.ymin, ny + 1)
    boxes: list[shapely.Polygon] = []
    for row in range(ny):
        line = np.concatenate([[False], mask[row], [False]])
        edges = np.flatnonzero(line[1:] != line[:-1])
        starts, stops = edges[0::2], edges[1::2]
        boxes.extend(
            shapely.box(xe[a], ye[row + 1], xe[b], ye[row])
            for a, b in zip(starts, stops, strict=True)
        )
    if not boxes:
        return shapely.Polygon()
    return shapely.unary_union(boxes)


def raster_terrains(
    labels: NDArray[np.intp],
    names: list[str],
    extent: Arena,
    *,
    connectivity: int = 4,
    source: str = "<map>",
) -> list[TerrainSpec]:
    """One :class:`TerrainSpec` per terrain of a label image, with its components fixed.

    Raises
    ------
    ScenarioError
        A terrain with no pixel in the map.
    ArgumentError
        An unknown connectivity; ``labels`` not a 2-D integer array; ``names`` not one name
        per label; ``extent`` not an :class:`Arena`.
    """
    if (
        isinstance(connectivity, bool)
        or not isinstance(connectivity, Integral)
        or connectivity not in (4, 8)
    ):
        raise ArgumentError(f"connectivity must be 4 or 8, found {connectivity!r}")
    labels = _array(labels, "labels")
    if labels.ndim != 2 or not np.issubdtype(labels.dtype, np.integer) or labels.size == 0:
        raise ArgumentError(
            f"labels must be a non-empty 2-D integer array, got {labels.dtype} {labels.shape}"
        )
    if isinstance(names, str) or not isinstance(names, Sequence):
        raise ArgumentError(f"names must be a list of terrain names, got {names!r}")
    if not all(isinstance(n, str) for n in names):
        raise ArgumentError(f"names must be strings, got {names!r}")
    if not isinstance(extent, Arena):
        raise ArgumentError(f"extent must be an Arena, got {extent!r}")
    if labels.min() < 0 or labels.max() >= len(names):
        raise ArgumentError(
            f"labels must be indices into names (0..{len(names) - 1}), found "
            f"{labels.min()}..{labels.max()}"
        )
    structure = ndimage.generate_binary_structure(2, 1 if connectivity == 4 else 2)
    out = []
    for k, name in enumerate(names):
        mask = labels == k
        if not mask.any():
            raise ScenarioError(f"terrain {name!r} has no pixel in the map", source)
        comp, count = ndimage.label(mask, structure=structure)
        parts = tuple(_mask_polygon(comp == c, extent) for c in range(1, count + 1))
        geom = shapely.unary_union(parts)
        out.append(TerrainSpec(name, geometry=geom, components=parts))
    return out


def read_vector_map(path: str | Path, *, property_name: str = "terrain") -> dict[str, BaseGeometry]:
    """Polygons by terrain name from a GeoJSON FeatureCollection or a WKT file.

    GeoJSON: each feature's ``properties[property_name]`` names its terrain. WKT: the file holds
    one geometry, returned under the name ``""`` (the scenario says which terrain it is).

    Raises
    ------
    ScenarioError
        The file is missing, unreadable, not UTF-8, or not a valid map (located at the feature).
    ArgumentError
        ``path`` not a path, or ``property_name`` not a string.
    """
    path = _path(path)
    if not isinstance(property_name, str):
        raise ArgumentError(f"property_name must be a string, got {property_name!r}")
    source = str(path)
    if not path.exists():
        raise ScenarioError("map file does not exist", source)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ScenarioError("map file is not UTF-8 text", source) from None
    except OSError as exc:
        raise ScenarioError(f"map file cannot be read: {exc.strerror or exc}", source) from None
    if path.suffix.lower() == ".wkt":
        try:
            geom = shapely.from_wkt(text.strip())
        except shapely.errors.ShapelyError as exc:
            raise ScenarioError(f"not valid WKT: {exc}", source) from None
        return {"": _checked(geom, source)}
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ScenarioError(f"not valid JSON: {exc.msg} at line {exc.lineno}", source) from None
    except RecursionError:
        raise ScenarioError("not valid GeoJSON: nested too deeply", source) from None
    if not isinstance(data, dict) or data.get("type") != "FeatureCollection":
        raise ScenarioError("expected a GeoJSON FeatureCollection", source)
    features = data.get("features", [])
    if not isinstance(features, list):
        raise ScenarioError(
            f"expected 'features' to be a list, found {type(features).__name__}", source
        )
    out: dict[str, list[BaseGeometry]] = {}
    for i, feat in enumerate(features):
        where = f"{source}: features[{i}]"
        props = feat.get("properties") or {} if isinstance(feat, dict) else {}
        name = props.get(property_name) if isinstance(props, dict) else None
        if not isinstance(name, str):
            raise ScenarioError(f"feature has no string property {property_name!r}", where)
        try:
            geom = shape(feat["geometry"])
        except (
            KeyError,
            TypeError,
            ValueError,
            AttributeError,
            RecursionError,
            shapely.errors.ShapelyError,
        ) as exc:
            raise ScenarioError(f"bad geometry: {exc}", where) from None
        out.setdefault(name, []).append(_checked(geom, where))
    return {k: shapely.unary_union(v) for k, v in out.items()}


def _array(value: object, name: str) -> NDArray[Any]:
    try:
        return np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise ArgumentError(f"{name} must be an array: {exc}") from None


def _path(path: object) -> Path:
    if not isinstance(path, str | Path):
        raise ArgumentError(f"a map file's path must be a str or Path, got {path!r}")
    return Path(path)


def _check_mapping(value: object, name: str) -> None:
    if not isinstance(value, Mapping):
        raise ArgumentError(f"{name} must be a mapping of terrain name to value, got {value!r}")


def _checked(geom: BaseGeometry | None, where: str) -> BaseGeometry:
    if geom is None:
        raise ScenarioError("the file holds no geometry", where)
    if geom.geom_type not in ("Polygon", "MultiPolygon"):
        raise ScenarioError(f"expected a Polygon or MultiPolygon, found {geom.geom_type}", where)
    if not shapely.is_valid(geom):
        raise ScenarioError(f"invalid polygon: {shapely.is_valid_reason(geom)}", where)
    if geom.is_empty or geom.area <= 0:
        raise ScenarioError("polygon has no area", where)
    return geom
