"""Team files: CSV with the header ``species,x,y`` (optional ``gain``, ``heading``), a robot a row.

Positions are in metres, gains in 1/s (an empty ``gain`` cell means the scenario's
``controller.gain``), headings in radians counter-clockwise from +x, from -10 to 10, for
unicycles (an empty ``heading`` cell means 0; single integrators ignore it), as a scenario's
``team[i].heading``. The columns may come in any order. Blank lines are skipped. Every error
names the file and the line (``team.csv:4``) and says what was expected and what was found.
Species names are checked against a scenario by :meth:`terracover.scenario.Scenario.with_team`.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from pathlib import Path

from terracover.errors import ArgumentError, ScenarioError
from terracover.scenario import LIMITS, RobotSpec

__all__ = ["read_team_csv", "team_to_csv"]

_REQUIRED = ("species", "x", "y")
_OPTIONAL = ("gain", "heading")
#: The range of ``team[i].heading`` in a scenario file (rad).
_HEADING = (-10.0, 10.0)
_MAX_BYTES = 50_000_000


def _number(text: str, where: str, column: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ScenarioError(
            f"column {column!r}: expected a number, found {text[:40]!r}", where
        ) from None
    if not math.isfinite(value):
        raise ScenarioError(
            f"column {column!r}: expected a finite number, found {text[:40]!r}", where
        )
    return value


def read_team_csv(path: str | Path) -> list[RobotSpec]:
    """Read a team CSV; errors name the file and line.

    Raises
    ------
    ArgumentError
        ``path`` not a str or Path.
    ScenarioError
        A missing file, an empty file, a header other than ``species,x,y[,gain][,heading]``
        (any order, each once), a row with the wrong number of fields, an empty species, a
        value that is not a finite number, a gain that is not positive, a heading outside
        [-10, 10], no robots, or more than ``LIMITS["robots"]`` robots.

    Examples
    --------
    >>> import tempfile, os
    >>> with tempfile.NamedTemporaryFile("w", suffix=".csv", delete=False) as f:
    ...     _ = f.write("species,x,y\\nrabbit,1.0,0.5\\n")
    >>> read_team_csv(f.name)
    [RobotSpec(species='rabbit', position=(1.0, 0.5), gain=None, heading=None)]
    >>> os.unlink(f.name)
    """
    if not isinstance(path, str | Path):
        raise ArgumentError(f"a team file's path must be a str or Path, got {path!r}")
    path = Path(path)
    name = str(path)
    try:
        if path.stat().st_size > _MAX_BYTES:
            raise ScenarioError(f"team file is larger than {_MAX_BYTES} bytes", name)
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise ScenarioError("team file does not exist", name) from None
    except UnicodeDecodeError:
        raise ScenarioError("team file is not UTF-8 text", name) from None
    except OSError as exc:
        raise ScenarioError(f"team file cannot be read: {exc.strerror}", name) from None
    if "\x00" in text:
        raise ScenarioError("team file is not text (it contains NUL characters)", name)
    reader = csv.reader(io.StringIO(text))
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise ScenarioError("team file is empty; expected the header species,x,y", name) from None
    except csv.Error as exc:
        raise ScenarioError(f"malformed CSV: {exc}", f"{name}:1") from None
    missing = [c for c in _REQUIRED if c not in header]
    unknown = [c for c in header if c not in (*_REQUIRED, *_OPTIONAL)]
    repeated = sorted({c for c in header if header.count(c) > 1})
    if missing or unknown or repeated:
        raise ScenarioError(
            "expected the header species,x,y (optionally gain, heading), found "
            f"{','.join(header)[:80]!r}",
            f"{name}:1",
        )
    col = {c: header.index(c) for c in header}
    robots: list[RobotSpec] = []
    line = 1
    while True:
        try:
            row = next(reader)
        except StopIteration:
            break
        except csv.Error as exc:
            raise ScenarioError(f"malformed CSV: {exc}", f"{name}:{reader.line_num}") from None
        line = reader.line_num
        where = f"{name}:{line}"
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise ScenarioError(
                f"expected {len(header)} fields ({','.join(header)}), found {len(row)}", where
            )
        if len(robots) >= LIMITS["robots"]:
            raise ScenarioError(f"expected at most {LIMITS['robots']} robots, found more", where)
        species = row[col["species"]].strip()
        if not species:
            raise ScenarioError("column 'species': expected a species name, found nothing", where)
        x = _number(row[col["x"]].strip(), where, "x")
        y = _number(row[col["y"]].strip(), where, "y")
        gain = None
        if "gain" in col and row[col["gain"]].strip():
            text = row[col["gain"]].strip()
            gain = _number(text, where, "gain")
            if gain <= 0:
                raise ScenarioError(
                    f"column 'gain': expected a number > 0, found {text[:40]!r}", where
                )
        heading = None
        if "heading" in col and row[col["heading"]].strip():
            text = row[col["heading"]].strip()
            heading = _number(text, where, "heading")
            if not _HEADING[0] <= heading <= _HEADING[1]:
                raise ScenarioError(
                    f"column 'heading': expected radians from {_HEADING[0]:g} to {_HEADING[1]:g}, "
                    f"found {text[:40]!r}",
                    where,
                )
        robots.append(RobotSpec(species, (x, y), gain, heading, where=where))
    if not robots:
        raise ScenarioError("team file has no robots (only a header)", name)
    return robots


def team_to_csv(robots: Sequence[RobotSpec]) -> str:
    """The CSV text of a team (``gain``, ``heading`` columns only when some robot has one).

    :func:`read_team_csv` reads it back as the same robots.

    Raises
    ------
    ArgumentError
        ``robots`` not a sequence of :class:`~terracover.scenario.RobotSpec`.
    """
    if isinstance(robots, str) or not isinstance(robots, Sequence):
        raise ArgumentError(f"robots must be a list of RobotSpec, got {robots!r}")
    for i, r in enumerate(robots):
        if not isinstance(r, RobotSpec):
            raise ArgumentError(f"robots[{i}] must be a RobotSpec, got {r!r}")
    with_gain = any(r.gain is not None for r in robots)
    with_heading = any(r.heading is not None for r in robots)
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    optional = [*(["gain"] if with_gain else []), *(["heading"] if with_heading else [])]
    w.writerow(["species", "x", "y", *optional])
    for r in robots:
        extra = [("" if r.gain is None else repr(r.gain))] if with_gain else []
        if with_heading:
            extra.append("" if r.heading is None else repr(r.heading))
        w.writerow([r.species, repr(r.position[0]), repr(r.position[1]), *extra])
    return out.getvalue()
