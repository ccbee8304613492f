"""The run viewer: one self-contained HTML page per run (see ``docs/viewer.md``).

:func:`page_data` thins a run into the page's data (``viewer.json`` in a run folder);
:func:`render_page` / :func:`write_page` make the page; :func:`view_run` does both for a folder.
"""

from __future__ import annotations

from pathlib import Path

from terracover.viewer.data import page_data
from terracover.viewer.files import INDEX_FILE, write_index, write_viewer_files
from terracover.viewer.page import (
    BUNDLED,
    DATA_FILE,
    PAGE_FILE,
    read_page_data,
    render_page,
    write_page,
)

__all__ = [
    "BUNDLED",
    "DATA_FILE",
    "INDEX_FILE",
    "PAGE_FILE",
    "page_data",
    "read_page_data",
    "render_page",
    "view_run",
    "write_index",
    "write_page",
    "write_viewer_files",
]


def view_run(run_dir: str | Path, out: str | Path | None = None) -> Path:
    """Write the viewer page of a run folder: ``out``, or ``RUN_DIR/view.html``.

    Raises
    ------
    OutputError
        The folder holds no viewer data, or the page cannot be written.
    """
    data = read_page_data(run_dir)
    target = Path(out) if out is not None else Path(run_dir) / PAGE_FILE
    return write_page(data, target)
