"""benchmarks/events.py runs on tiny sizes and prints what it promises (no timing checked)."""

from __future__ import annotations

import sys
from pathlib import Path

# benchmarks/ sits beside src/, outside the package: import it from the repository root.
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from benchmarks import events


def test_events_benchmark_runs_tiny(capsys):
    events.main(["--repeats", "2", "--warmup", "0", "--rounds", "1", "--busy", "2"])
    out = capsys.readouterr().out
    for head in ("| domain | vertices |", "ground+water", "| 2 robots on events |", "load average"):
        assert head in out
