"""The viewer's files in a run folder, and the index page of ``terracover reproduce``."""

from __future__ import annotations

import html
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from terracover.errors import OutputError
from terracover.simulate import Result
from terracover.viewer.data import page_data
from terracover.viewer.page import DATA_FILE, PAGE_FILE, render_page

if TYPE_CHECKING:
    from terracover.scenario.model import Scenario

__all__ = ["INDEX_FILE", "SCENARIO_FILE", "write_index", "write_viewer_files"]

INDEX_FILE = "index.html"
#: The scenario as run, in a run folder.
SCENARIO_FILE = "scenario.yaml"


def write_viewer_files(
    result: Result,
    folder: str | Path,
    scenario: str,
    *,
    viewer: bool = True,
    html: bool = False,
    source: Scenario | None = None,
    data: dict[str, Any] | None = None,
) -> dict[str, Any] | None:
    """Write ``viewer.json`` (and with ``html`` ``view.html``) of a run into ``folder``.

    ``source``, the scenario as run, is written as ``scenario.yaml``. ``data`` is the page
    data if already made (by a :class:`~terracover.viewer.data.PageRecorder` during the run),
    else it is made from ``result``. Returns the page data (``None`` with neither ``viewer``
    nor ``html``).

    Raises
    ------
    OutputError
        A file cannot be written.
    """
    folder = Path(folder)
    if source is not None:
        from terracover.scenario.load import dump_scenario

        _write(folder / SCENARIO_FILE, dump_scenario(source))
    if not (viewer or html):
        return None
    if data is None:
        data = page_data(result, scenario)
    _write(folder / DATA_FILE, json.dumps(data, separators=(",", ":")) + "\n")
    if html:
        _write(folder / PAGE_FILE, render_page(data))
    return data


def _write(path: Path, text: str) -> None:
    """Write one file of a staged output folder (the folder as a whole appears atomically)."""
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None


def write_index(folder: str | Path, rows: list[dict[str, Any]]) -> Path:
    """``index.html`` of a reproduce folder: a link to every run's page and to the report.

    ``rows`` are the runs' summaries (``report.json``'s entries: ``scenario``, ``partition``,
    ``steps``, ``converged``, ``final_cost``).

    Raises
    ------
    OutputError
        The file cannot be written, or a row lacks its scenario or partition.
    """
    folder = Path(folder)
    items = []
    for r in rows:
        try:
            base = f"{r['scenario']}/{r['partition']}"
        except (KeyError, TypeError):
            raise OutputError("index.html: a run's row has no scenario or partition") from None
        cost = r.get("final_cost", {})
        costs = ", ".join(f"{k} {v:.6f}" for k, v in cost.items() if isinstance(v, float))
        items.append(
            f"<tr><td><a href='{html.escape(base)}/{PAGE_FILE}'>{html.escape(r['scenario'])}"
            f"</a></td><td>{html.escape(str(r['partition']))}</td>"
            f"<td>{html.escape(str(r.get('steps', '')))}</td>"
            f"<td>{'yes' if r.get('converged') else 'no'}</td>"
            f"<td>{html.escape(costs)}</td></tr>"
        )
    page = (
        "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
        "<meta http-equiv='Content-Security-Policy' content=\"default-src 'none'; "
        "style-src 'unsafe-inline'\">"
        "<title>terracover: the paper's two experiments</title><style>"
        "body{font:15px/1.4 system-ui,sans-serif;margin:2em;color:#222}"
        "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:4px 10px}"
        "</style></head><body><h1>terracover: the paper's two experiments</h1>"
        "<p>Each run's page opens offline in any browser. The side-by-side numbers are in "
        "<a href='report.md'>report.md</a> (and <a href='report.json'>report.json</a>).</p>"
        "<table><tr><th>experiment (page)</th><th>driven by</th><th>steps</th>"
        "<th>converged</th><th>final cost</th></tr>" + "".join(items) + "</table></body></html>\n"
    )
    target = folder / INDEX_FILE
    _write(target, page)
    return target
