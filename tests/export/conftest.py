"""Helpers of the export tests: import a generated Robotarium script without running it."""

from __future__ import annotations

import importlib.util
import sys
import types
from pathlib import Path

import pytest

RPS_MODULES = (
    "rps",
    "rps.robotarium",
    "rps.utilities",
    "rps.utilities.barrier_certificates",
    "rps.utilities.transformations",
)


@pytest.fixture
def load_script(monkeypatch: pytest.MonkeyPatch, tmp_path: Path):  # type: ignore[no-untyped-def]
    """``load_script(source)``: the generated file as a module, with stand-ins for ``rps``.

    The stand-ins are empty modules, so only the script's data, partition and filters can be
    used (its ``main`` needs the real simulator); the real ``rps`` is put back afterwards.
    """
    for name in RPS_MODULES:
        monkeypatch.setitem(sys.modules, name, types.ModuleType(name))
    counter = iter(range(1_000_000))

    def load(source: str) -> types.ModuleType:
        path = tmp_path / f"generated_{next(counter)}.py"
        path.write_text(source, encoding="utf-8")
        spec = importlib.util.spec_from_file_location(path.stem, path)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module

    return load
