"""The viewer page: one self-contained HTML file (data, scripts and styles inline).

The page bundles uPlot (MIT, :data:`BUNDLED`) for its charts; the arena is drawn by the page's
own canvas code. Its Content-Security-Policy forbids every network request.
"""

from __future__ import annotations

import html
import json
import math
import os
from importlib import resources
from pathlib import Path
from typing import Any

from terracover.errors import ArgumentError, OutputError
from terracover.io.output import write_text_atomic

__all__ = ["BUNDLED", "DATA_FILE", "PAGE_FILE", "read_page_data", "render_page", "write_page"]

#: The bundled third-party files, their licence and version.
BUNDLED = {"uPlot": {"version": "1.6.32", "licence": "MIT", "files": ["uPlot.iife.min.js"]}}
#: The page's data in a run folder, and the page's name there.
DATA_FILE = "viewer.json"
PAGE_FILE = "view.html"
#: The keys every page data has (those the page cannot do without).
REQUIRED = (
    "scenario",
    "definition",
    "backend",
    "dt",
    "steps",
    "converged",
    "arena",
    "terrains",
    "species",
    "robots",
    "density",
    "frames",
    "positions",
    "h",
    "speed",
    "flags",
    "cost",
    "min_h",
    "cells",
)


def _asset(name: str) -> str:
    return (resources.files("terracover.viewer") / "assets" / name).read_text(encoding="utf-8")


def _script_json(data: dict[str, Any]) -> str:
    """JSON safe inside ``<script>``: no ``</``, no HTML comment openers, no NaN."""
    text = json.dumps(data, separators=(",", ":"), allow_nan=False)
    return text.replace("</", "<\\/").replace("<!--", "<\\!--")


def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_clean(v) for v in value]
    return value


def render_page(data: dict[str, Any], title: str | None = None) -> str:
    """The HTML text of the viewer page for ``data`` (of :func:`~terracover.viewer.page_data`).

    Raises
    ------
    ArgumentError
        ``data`` not a dict of the viewer's format.
    """
    from terracover.viewer.data import FORMAT

    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ArgumentError(f"viewer data must be a dict of format {FORMAT}")
    missing = [k for k in REQUIRED if k not in data]
    if missing:
        raise ArgumentError(f"viewer data lacks {', '.join(missing)}")
    title = title if title is not None else f"terracover: {data.get('scenario', 'run')}"
    frames = data["frames"]
    meta = (
        f"{data['robots']['n']} robots · {data['steps']} steps · driven by "
        f"{data['definition']} ({data['backend']}) · dt {data['dt']:g} s · "
        f"{'converged' if data['converged'] else 'not converged'} · "
        f"terracover {data.get('terracover_version', '?')}"
    )
    thinning = (
        f"Frames: every {frames['stride']} step(s), {len(frames['step'])} kept; cells "
        f"recomputed at {len(data['cells']['frames'])} frames."
    )
    parts = {
        "title": html.escape(title),
        "meta": html.escape(meta),
        "thinning": html.escape(thinning),
        "uplot_css": _asset("uPlot.min.css"),
        "viewer_css": _asset("viewer.css"),
        "uplot_js": "/*! uPlot 1.6.32, bundled by terracover.\n"
        + _asset("LICENSE.uPlot.txt").replace("*/", "* /")
        + "*/\n"
        + _asset("uPlot.iife.min.js"),
        "viewer_js": _asset("viewer.js"),
        "data": _script_json(_clean(data)),
    }
    page = _asset("page.html")
    out = []
    rest = page
    # one pass over the template, so that no inserted text is scanned for placeholders
    while "{{" in rest:
        head, _, tail = rest.partition("{{")
        key, _, rest = tail.partition("}}")
        out += [head, parts[key]]
    out.append(rest)
    return "".join(out)


def write_page(data: dict[str, Any], path: str | Path, title: str | None = None) -> Path:
    """Write the viewer page of ``data`` to ``path`` (atomically); returns the path.

    Raises
    ------
    OutputError
        The file cannot be written.
    """
    path = Path(path)
    write_text_atomic(path, render_page(data, title))
    _share(path)
    return path


def _share(path: Path) -> None:
    """Give a written file the usual permissions (the atomic writer's temporary is private)."""
    umask = os.umask(0)
    os.umask(umask)
    try:
        os.chmod(path, 0o666 & ~umask)
    except OSError as exc:
        raise OutputError(f"{path}: cannot set permissions: {exc.strerror or exc}") from None


def read_page_data(run_dir: str | Path) -> dict[str, Any]:
    """The page data a run folder holds (its ``viewer.json``).

    Raises
    ------
    OutputError
        ``run_dir`` is not a folder, or has no readable ``viewer.json`` of the viewer's format
        (runs written by ``terracover run`` / ``reproduce`` of this version have one).
    """
    from terracover.viewer.data import FORMAT

    if not isinstance(run_dir, str | Path):
        raise ArgumentError(f"a run folder must be a str or Path, got {run_dir!r}")
    folder = Path(run_dir)
    if not folder.is_dir():
        raise OutputError(f"{folder}: not a run folder (no such folder)")
    file = folder / DATA_FILE
    try:
        data = json.loads(file.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise OutputError(
            f"{file}: missing; the run folder was written without viewer data "
            "(rerun it with this terracover's `run`)"
        ) from None
    except OSError as exc:
        raise OutputError(f"{file}: cannot read: {exc.strerror or exc}") from None
    except ValueError as exc:
        raise OutputError(f"{file}: not valid JSON: {exc}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise OutputError(f"{file}: not viewer data of format {FORMAT}")
    missing = [k for k in REQUIRED if k not in data]
    if missing:
        raise OutputError(f"{file}: viewer data lacks {', '.join(missing)}")
    return data
