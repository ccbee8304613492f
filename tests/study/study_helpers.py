"""Helpers of the study tests: a tiny study, and its results without wall times."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

from terracover.study import Study

#: 2 mixes x 2 cell definitions x 3 replicates = 12 runs of 4 robots and 20 steps.
TINY = """\
name: tiny
description: A tiny study for the tests.
base: paper-exp2
seed: 11
replicates: 3
fixed:
  team_size: 4
  steps: 20
grid:
  mix:
    - {rabbit: 1, turtle: 1}
    - {rabbit: 1, turtle: 3}
  partition: [capable, paper]
"""


def make_study(tmp_path: Path, text: str = TINY, name: str = "study.yaml") -> Study:
    """Write ``text`` to a file and load it (so that errors name that file)."""
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    from terracover.study import load_study

    return load_study(path)


def table_without_wall_time(folder: Path):  # type: ignore[no-untyped-def]
    """The results table minus the one column that may differ between executions."""
    import pyarrow.parquet as pq

    return pq.read_table(folder / "results.parquet").drop(["wall_time_s"])


def records(folder: Path) -> dict[str, dict]:
    """The stored run records, without the fields that may differ between executions."""
    out = {}
    for p in sorted((folder / "runs").glob("*.json")):
        data = json.loads(p.read_text())
        data.pop("wall_time_s")
        data.pop("traceback", None)
        out[data["key"]] = data
    return out
