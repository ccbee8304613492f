"""benchmarks/figures.py runs on a tiny run and reports what it promises (no timing is checked)."""

from __future__ import annotations

import sys
from pathlib import Path

# benchmarks/ sits beside src/, outside the package: import it from the repository root.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import figures


def test_figures_benchmark_runs_on_a_short_run(capsys):
    rows = figures.main(["--runs", "paper-exp2:capable", "--steps", "3", "--repeats", "1"])
    out = capsys.readouterr().out
    (row,) = rows
    assert row["run"] == "paper-exp2 capable" and row["samples"] == 4
    kinds = [k for k in (*figures.PHASES, *figures.KINDS) if k in row]
    assert kinds[:5] == ["simulate", "data", "page", "figures", "gif"]
    for kind in kinds:
        wall, cpu = row[kind]
        assert wall > 0 and cpu >= 0  # CPU time ticks in 10 ms: a tiny phase may read 0
    assert "load average at start" in out and "| total |" in out
