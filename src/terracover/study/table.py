"""Per-run records on disk and the combined Parquet table built from them.

Each finished run is one small file, ``runs/<key>.json``, written through a temporary file and
``os.replace``: it is either there, complete, or absent. The table ``results.parquet`` is
rebuilt from these files, in the study's run order, whenever a study ends.
"""

from __future__ import annotations

import contextlib
import json
import os
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from terracover.errors import OutputError
from terracover.study.parameters import PARAMETERS, param_label
from terracover.study.spec import RunSpec, Study, metric_columns

__all__ = [
    "RUNS",
    "TABLE",
    "atomic_target",
    "columns",
    "read_record",
    "stored_keys",
    "write_bytes_atomic",
    "write_record",
    "write_table",
]

RUNS = "runs"
TABLE = "results.parquet"


@contextlib.contextmanager
def atomic_target(path: Path) -> Iterator[Path]:
    """A temporary sibling of ``path`` to write; renamed onto ``path`` if the block succeeds.

    Unlike ``tempfile.mkstemp`` (mode 0600) the file gets the usual umask permissions, so that
    a study folder on a shared disk stays readable by the group.
    """
    tmp = path.with_name(f".{path.name}.{os.getpid()}-{uuid.uuid4().hex[:12]}.tmp")
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write a file through a temporary sibling and a rename (never half-written)."""
    with atomic_target(path) as tmp, open(tmp, "xb") as f:
        f.write(data)


def write_record(folder: Path, record: dict[str, Any], trajectory: bytes | None) -> None:
    """Store one run: its trajectory first, then its record (the record marks it done)."""
    runs = folder / RUNS
    key = record["key"]
    try:
        if trajectory is not None:
            write_bytes_atomic(runs / f"{key}.npz", trajectory)
            record = {**record, "trajectory": f"{RUNS}/{key}.npz"}
        text = json.dumps(record, indent=1, sort_keys=True, allow_nan=False) + "\n"
        write_bytes_atomic(runs / f"{key}.json", text.encode("utf-8"))
    except OSError as exc:
        raise OutputError(f"{runs}: cannot write run {key}: {exc.strerror}") from None


def read_record(folder: Path, key: str) -> dict[str, Any] | None:
    """A stored run's record, or None if there is none (or it cannot be read)."""
    try:
        data = json.loads((folder / RUNS / f"{key}.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and data.get("key") == key else None


def stored_keys(folder: Path) -> set[str]:
    """Keys of the runs stored in ``folder/runs`` (temporary files are not runs)."""
    runs = folder / RUNS
    if not runs.is_dir():
        return set()
    return {
        p.name[: -len(".json")]
        for p in runs.iterdir()
        if p.name.endswith(".json") and not p.name.startswith(".")
    }


_ARROW = {"int": "int64", "float": "float64", "str": "string", "bool": "bool_"}


def columns(study: Study) -> list[tuple[str, str]]:
    """The table's ``(column, type)`` pairs: identity, parameters, team, outcome, metrics."""
    out = [("run", "int"), ("key", "str"), ("replicate", "int"), ("seed", "int")]
    # checks return canonical values (floats as floats), so a parameter has one type
    out += [(name, PARAMETERS[name].column) for name in study.param_names]
    out += [(f"n_{s}", "int") for s in study.species]
    out += [("status", "str"), ("error", "str")]
    out += metric_columns(study.metrics, study.species)
    out += [("wall_time_s", "float"), ("terracover_version", "str"), ("trajectory", "str")]
    return out


def _row(run: RunSpec, record: dict[str, Any], study: Study) -> dict[str, Any]:
    row: dict[str, Any] = {
        "run": run.index,
        "key": run.key,
        "replicate": run.replicate,
        "seed": run.seed,
    }
    for name in study.param_names:
        row[name] = param_label(name, run.params[name])
    for s in study.species:
        row[f"n_{s}"] = run.counts.get(s, 0)
    row["status"] = record.get("status")
    row["error"] = record.get("error")
    metrics = record.get("metrics") or {}
    for col, _ in metric_columns(study.metrics, study.species):
        row[col] = metrics.get(col)
    row["wall_time_s"] = record.get("wall_time_s")
    row["terracover_version"] = record.get("terracover_version")
    row["trajectory"] = record.get("trajectory")
    return row


def write_table(study: Study, folder: Path, runs: list[RunSpec] | None = None) -> Path:
    """Build ``results.parquet`` from the stored records of the study's runs, in run order.

    Runs not stored yet are left out; records of runs no longer in the study are ignored.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    runs = runs if runs is not None else study.runs()
    cols = columns(study)
    rows = []
    for run in runs:
        record = read_record(folder, run.key)
        if record is not None:
            rows.append(_row(run, record, study))
    schema = pa.schema([(name, getattr(pa, _ARROW[kind])()) for name, kind in cols])
    table = pa.Table.from_pylist(rows, schema=schema)
    meta = {b"terracover.study": json.dumps(study.manifest(), sort_keys=True).encode()}
    table = table.replace_schema_metadata(meta)
    path = folder / TABLE
    with atomic_target(path) as tmp:
        pq.write_table(table, tmp)
    return path
