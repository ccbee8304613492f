"""``benchmarks.field`` runs (on a short run: its timings are not checked, only its output)."""

from __future__ import annotations

import sys
from pathlib import Path

# benchmarks/ sits beside src/, outside the package: import it from the repository root.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import field


def test_field_benchmark_runs_on_a_short_run(capsys):
    field.main(["--scenarios", "paper-exp1", "--steps", "2", "--rounds", "1"])
    out = capsys.readouterr().out
    assert out.count("load average") == 2 and "paper-exp1    |" in out
