"""benchmarks/ros_latency runs on a tiny team and reports what it promises (no timing checked)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

# benchmarks/ sits beside src/, outside the package: import it from the repository root.
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))


def test_ros_latency_runs_on_ten_robots(capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("rclpy", reason="the ros extra (rclpy) is not installed")
    from benchmarks import ros_latency

    argv = ["--sizes", "10", "--runs", "30:poses", "--seconds", "1", "--warmup", "0.5"]
    real, fixed = ros_latency.main([*argv, "--domain", "37"])
    for row in (real, fixed):
        assert tuple(row) == ros_latency.COLUMNS
        assert row["n"] == 10 and row["sync"] == "poses" and row["ticks"] > 5
        assert 0 < row["compute_ms"] <= row["compute_p99_ms"]
        assert row["sustained_hz"] > 0 and row["pose_to_cmd_ms"] > 0
    assert (real["controller"], fixed["controller"]) == ("real", "fixed")
    # the real step is timed; the fixed one answers from memory, and the bridge is what is left
    assert real["step_ms"] > 0.5 and fixed["step_ms"] < 0.2
    assert real["bridge_ms"] < real["pose_to_cmd_ms"]
    assert fixed["bridge_ms"] == pytest.approx(fixed["pose_to_cmd_ms"], abs=0.2)
    assert "bridge median (ms)" in capsys.readouterr().out
