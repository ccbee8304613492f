"""benchmarks.communication runs (its timings are for benchmarks/README.md, not for tests)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

# benchmarks/ sits beside src/, outside the package: import it from the repository root.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import communication


def test_communication_benchmark_runs_on_a_tiny_team(capsys: pytest.CaptureFixture[str]) -> None:
    communication.main(
        ["--sizes", "20", "--radii", "0.5", "--repeats", "1", "--warmup", "1", "--rounds", "1"]
    )
    out = capsys.readouterr().out
    assert "| 20 | centralised |" in out and "| 20 | 0.5 |" in out and "load average" in out
