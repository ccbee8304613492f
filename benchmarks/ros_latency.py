"""Time the ROS 2 bridge live: pose received to command published, and the rate it sustains.

For each team size a team is drawn on ``paper-exp2`` (half rabbits, half turtles, as in
``benchmarks.step``) and written to a team CSV; ``terracover ros2-sim`` plays it and
``terracover ros2`` drives it, each in its own process, on the loopback in a domain of their own.
After the bridge commands every robot and ``--warmup`` seconds, the bridge's
``/terracover/status`` is recorded for ``--seconds``. Each tick's status gives:

- ``compute_ms``: from the tick reading the latest poses to the last ``cmd_vel`` published (the
  safety loop, the controller's step, and ``n`` messages);
- ``pose_to_cmd_ms`` / ``pose_to_cmd_max_ms``: the median and the largest, over the robots
  whose pose arrived since the previous tick, of the time from that arrival in the bridge to the
  publication of the first command computed from it. This includes waiting for the tick: about
  half a period on average, since poses and ticks are not in phase.

The table gives the median and the 99th percentile over the ticks, the rate asked and the rate
sustained (ticks per second of the status clock), and the poses per second the bridge received
from the simulated team (which, in Python, is itself limited at 1,000 robots).

Run: ``python -m benchmarks.ros_latency [--sizes 10 100 1000] [--runs 30:poses 1000:timer]
[--seconds 10] [--warmup 3] [--stale 0.5]`` (needs the ``ros`` extra). A size whose
simulated team cannot keep every pose fresher than ``--stale`` never has its whole team
commanded, and the run stops with that error.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.step import machine, random_team

COLUMNS = (
    "n",
    "rate_hz",
    "sync",
    "sustained_hz",
    "compute_ms",
    "compute_p99_ms",
    "pose_to_cmd_ms",
    "pose_to_cmd_p99_ms",
    "ticks",
)
SRC = Path(__file__).resolve().parents[1] / "src"


def _write_team(n: int, seed: int, path: Path) -> None:
    import terracover as tc

    world = tc.load_scenario("paper-exp2").world
    species, positions = random_team(world, n, np.random.default_rng(seed), margin=0.01)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["species", "x", "y"])
        for s, (x, y) in zip(species, positions, strict=True):
            w.writerow([s, repr(float(x)), repr(float(y))])


def run_one(
    n: int, rate: float, sync: str, seconds: float, warmup: float, domain: int, stale: float = 0.5
) -> dict[str, Any]:
    """One size at one asked rate: the row of the table."""
    import rclpy
    import rclpy.context
    import rclpy.executors
    from std_msgs.msg import String

    env = dict(os.environ)
    env.update(
        PYTHONPATH=str(SRC) + os.pathsep + env.get("PYTHONPATH", ""),
        ROS_DOMAIN_ID=str(domain),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
    )
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    status: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        team = Path(tmp) / "team.csv"
        _write_team(n, 0, team)
        cli = [sys.executable, "-m", "terracover.cli"]
        args = ["paper-exp2", "--team", str(team)]
        procs = [
            subprocess.Popen(
                [*cli, "ros2-sim", *args, "--rate", "30"], env=env, stderr=subprocess.DEVNULL
            ),
            subprocess.Popen(
                [*cli, "ros2", *args, "--rate", str(rate), "--sync", sync, "--stale", str(stale)],
                env=env,
                stderr=subprocess.DEVNULL,
            ),
        ]
        context = rclpy.context.Context()
        rclpy.init(context=context, domain_id=domain)
        node = rclpy.create_node("bench", context=context)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        node.create_subscription(
            String, "/terracover/status", lambda m: status.append(json.loads(m.data)), 100
        )
        try:
            end = time.monotonic() + 120
            while time.monotonic() < end and not (status and not status[-1]["held"]):
                executor.spin_once(timeout_sec=0.05)
            if not status or status[-1]["held"]:
                raise RuntimeError(f"n={n}: the bridge never commanded every robot")
            t_start = status[-1]["time"] + warmup
            end = time.monotonic() + warmup + seconds + 30
            while time.monotonic() < end and status[-1]["time"] < t_start + seconds:
                executor.spin_once(timeout_sec=0.05)
        finally:
            for p in procs:
                p.send_signal(signal.SIGINT)
            for p in procs:
                try:
                    p.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    p.kill()
            executor.shutdown()
            node.destroy_node()
            context.shutdown()
    ticks = [s for s in status if t_start <= s["time"] <= t_start + seconds]
    compute = np.array([s["compute_ms"] for s in ticks])
    median_age = np.array([s["pose_to_cmd_ms"] for s in ticks if s["pose_to_cmd_ms"] is not None])
    max_age = np.array([s["pose_to_cmd_max_ms"] for s in ticks if s["pose_to_cmd_ms"] is not None])
    span = ticks[-1]["time"] - ticks[0]["time"] if len(ticks) > 1 else float("nan")
    return {
        "n": n,
        "rate_hz": rate,
        "sync": sync,
        "sustained_hz": (len(ticks) - 1) / span,
        "compute_ms": float(np.median(compute)),
        "compute_p99_ms": float(np.percentile(compute, 99)),
        "pose_to_cmd_ms": float(np.median(median_age)),
        "pose_to_cmd_p99_ms": float(np.percentile(max_age, 99)),
        "ticks": len(ticks),
    }


def table(rows: Sequence[dict[str, Any]]) -> str:
    head = (
        "| n | rate asked (Hz) | sync | sustained (Hz) | compute median (ms) | compute p99 | "
        "pose to cmd median (ms) | pose to cmd p99 (slowest robot) | ticks |"
    )
    lines = [head, "|" + "---|" * 9]
    for r in rows:
        lines.append(
            f"| {r['n']:,} | {r['rate_hz']:g} | {r['sync']} | {r['sustained_hz']:.1f} | "
            f"{r['compute_ms']:.2f} | {r['compute_p99_ms']:.2f} | {r['pose_to_cmd_ms']:.2f} | "
            f"{r['pose_to_cmd_p99_ms']:.2f} | {r['ticks']} |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> list[dict[str, Any]]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 100, 1000])
    parser.add_argument(
        "--runs",
        nargs="+",
        default=["30:poses", "1000:timer"],
        help="RATE:SYNC per size: 30:poses is the default bridge; 1000:timer its top rate",
    )
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument(
        "--stale",
        type=float,
        default=0.5,
        help="the bridge's --stale: raise it where the simulated team cannot publish at 2 Hz",
    )
    parser.add_argument("--warmup", type=float, default=3.0)
    parser.add_argument("--domain", type=int, default=90, help="first ROS_DOMAIN_ID used")
    parser.add_argument("--json", help="also write the rows to this file")
    args = parser.parse_args(argv)
    print(f"terracover ROS 2 bridge on paper-exp2: {machine()}")
    rows = []
    runs = [(float(r.split(":")[0]), r.split(":")[1]) for r in args.runs]
    for k, (n, (rate, sync)) in enumerate((n, r) for n in args.sizes for r in runs):
        domain = args.domain + k % 10
        rows.append(run_one(n, rate, sync, args.seconds, args.warmup, domain, args.stale))
        print(table(rows[-1:]).splitlines()[-1], flush=True)
    print(table(rows))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))
    return rows


if __name__ == "__main__":
    main()
