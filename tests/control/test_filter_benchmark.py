"""benchmarks/filter.py runs on a tiny team and reports its parts (no timing is checked)."""

from __future__ import annotations

import sys
from pathlib import Path

# benchmarks/ sits beside src/, outside the package: import it from the repository root.
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from benchmarks import filter as bench


def test_filter_benchmark_runs_on_a_tiny_team(capsys):
    (row,) = bench.main(["--sizes", "10", "--repeats", "3", "--warmup", "1", "--replay"])
    out = capsys.readouterr().out
    assert row["n"] == 10 and "load average at start" in out and "| 10 |" in out
    assert 0 < row["partition_ms"] < row["step_ms"]
    assert row["rest_ms"] > 0 and row["rest_cpu_ms"] >= 0 and row["replay_ms"] > 0
    assert "replay |" in out
