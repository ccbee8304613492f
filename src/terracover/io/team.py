"""Team files: CSV with the header ``species,x,y`` (and an optional ``gain``), one robot a row."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

from terracover.errors import ScenarioError
from terracover.scenario.schema import LIMITS, RobotSpec

__all__ = ["read_team_csv", "team_to_csv"]

_REQUIRED = ("species", "x", "y")
_OPTIONAL = ("gain",)


def _number(text: str, where: str, column: str) -> float:
    try:
        value = float(text)
    except ValueError:
        message = f"column {column!r}: expected a number, found {text!r}"
        raise ScenarioError(message, where) from None
    if not math.isfinite(value):
        raise ScenarioError(f"column {column!r}: expected a finite number, found {text!r}", where)
    return value


def read_team_csv(path: str | Path) -> list[RobotSpec]:
    """Read a team CSV; errors name the file and line.

    Examples
    --------
    >>> import tempfile, os
    >>> with tempfile.NamedTemporaryFile("w", suffix=".csv", delete=False) as f:
    ...     _ = f.write("species,x,y\\nrabbit,1.0,0.5\\n")
    >>> read_team_csv(f.name)
    [RobotSpec(species='rabbit', position=(1.0, 0.5), gain=None)]
    >>> os.unlink(f.name)
    """
    path = Path(path)
    name = str(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise ScenarioError("team file does not exist", name) from None
    except UnicodeDecodeError:
        raise ScenarioError("team file is not UTF-8 text", name) from None
    except OSError as exc:
        raise ScenarioError(f"team file cannot be read: {exc.strerror}", name) from None
    reader = csv.reader(io.StringIO(text))
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise ScenarioError("team file is empty; expected the header species,x,y", name) from None
    missing = [c for c in _REQUIRED if c not in header]
    unknown = [c for c in header if c not in (*_REQUIRED, *_OPTIONAL)]
    if missing or unknown:
        raise ScenarioError(
            f"header must be species,x,y (optionally gain); found {','.join(header)}",
            f"{name}:1",
        )
    col = {c: header.index(c) for c in header}
    robots: list[RobotSpec] = []
    for line, row in enumerate(reader, start=2):
        where = f"{name}:{line}"
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise ScenarioError(f"expected {len(header)} fields, found {len(row)}", where)
        if len(robots) >= LIMITS["robots"]:
            raise ScenarioError(f"more than {LIMITS['robots']} robots", where)
        species = row[col["species"]].strip()
        if not species:
            raise ScenarioError("column 'species' is empty", where)
        x = _number(row[col["x"]].strip(), where, "x")
        y = _number(row[col["y"]].strip(), where, "y")
        gain = None
        if "gain" in col and row[col["gain"]].strip():
            gain = _number(row[col["gain"]].strip(), where, "gain")
            if gain < 0:
                raise ScenarioError(f"column 'gain' must be >= 0, found {gain!r}", where)
        robots.append(RobotSpec(species, (x, y), gain, where=where))
    if not robots:
        raise ScenarioError("team file has no robots", name)
    return robots


def team_to_csv(robots: list[RobotSpec]) -> str:
    """The CSV text of a team (``gain`` column only when some robot has its own gain)."""
    with_gain = any(r.gain is not None for r in robots)
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["species", "x", "y", *(["gain"] if with_gain else [])])
    for r in robots:
        extra = [("" if r.gain is None else repr(r.gain))] if with_gain else []
        w.writerow([r.species, repr(r.position[0]), repr(r.position[1]), *extra])
    return out.getvalue()
