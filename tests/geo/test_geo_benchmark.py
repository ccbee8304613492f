"""benchmarks/geo.py runs on tiny sizes and reports what it promises (no timing is checked)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

# benchmarks/ sits beside src/, outside the package: import it from the repository root.
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from benchmarks import geo

pytest.importorskip("pyproj")


def test_geo_benchmark_runs_and_its_accuracy_holds(capsys: pytest.CaptureFixture[str]) -> None:
    out = geo.main(["--points", "200", "--robots", "10", "--repeats", "1"])
    text = capsys.readouterr().out
    assert "load average at start" in text and "| build the world |" in text
    bows = [b for _, _, b in out["bows"]]
    assert bows[0] > bows[1] > bows[2] and bows[2] < 1e-4  # shorter edges bow less
    assert max(out["round_trips"].values()) < 1e-3
    assert out["read_ms"] > 0 and out["lonlat_ms"] > 0
