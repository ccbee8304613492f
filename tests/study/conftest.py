"""Fixtures of the study tests: the tiny study, and its sequential run as the reference."""

from __future__ import annotations

from pathlib import Path

import pytest
from study_helpers import make_study, records

from terracover.study import Study


@pytest.fixture(scope="session")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Study:
    return make_study(tmp_path_factory.mktemp("tiny"))


@pytest.fixture(scope="session")
def sequential(tiny: Study, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tiny study run sequentially (no Dask): the reference of the comparisons."""
    pytest.importorskip("pyarrow")
    from terracover.study import run_study

    out = tmp_path_factory.mktemp("seq") / "out"
    outcome = run_study(tiny, out, workers=0)
    errors = {r["error"] for r in records(out).values() if r["error"]}
    assert outcome.complete and outcome.ran == 12 and outcome.failed == 0, errors
    return out
