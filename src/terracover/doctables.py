"""The documentation's generated tables: every scenario key and every study parameter.

``docs/scenarios.md`` and ``docs/studies.md`` mark each table with ``<!-- table:NAME -->``; the
tables are made from the declarations (:mod:`terracover.settings`), and tests keep the docs
equal to them. After a setting changed, regenerate them::

    python -m terracover.doctables docs/scenarios.md docs/studies.md
"""

from __future__ import annotations

import sys
from pathlib import Path

from terracover.scenario.jsonschema import markdown_table
from terracover.study.parameters import parameter_table

__all__ = ["table", "update_tables"]


def table(name: str) -> str:
    """The table ``name``: a scenario section (``filter``) or ``study-parameters``."""
    return parameter_table() if name == "study-parameters" else markdown_table(name)


def update_tables(text: str) -> str:
    """``text`` with the table after every ``<!-- table:NAME -->`` marker made anew.

    Examples
    --------
    >>> out = update_tables("<!-- table:controller -->\\n| old |\\n\\nafter").splitlines()
    >>> print(out[3], out[-2:])
    | `gain` | number > 0 | 1/s | `1.0` | The gain k. | ['', 'after']
    """
    out, lines, i = [], text.split("\n"), 0
    while i < len(lines):
        line = lines[i]
        out.append(line)
        i += 1
        if line.startswith("<!-- table:") and line.endswith(" -->"):
            out.extend(table(line[len("<!-- table:") : -len(" -->")]).split("\n"))
            while i < len(lines) and lines[i].startswith("|"):
                i += 1  # the old table
    return "\n".join(out)


if __name__ == "__main__":  # pragma: no cover - a maintainer's command
    for name in sys.argv[1:]:
        doc = Path(name)
        doc.write_text(update_tables(doc.read_text(encoding="utf-8")), encoding="utf-8")
