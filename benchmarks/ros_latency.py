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
- ``step_ms``: the time spent in ``Controller.step`` that tick; ``pose_to_cmd_ms - step_ms``
  is the **bridge's own share** of the latency (``bridge`` in the table): waiting for the frame
  of poses, the pose callbacks, the safety loop and the publication of the commands.

Each run is made with ``--controllers real`` (the bridge as shipped) and/or ``fixed`` (the same
command line, with ``Controller.step`` answered from its first call: the bridge alone, at the
message traffic of a real run, without the controller's CPU time on the two cores).

The table gives the median and the 99th percentile over the ticks, the rate asked and the rate
sustained (ticks per second of the status clock). For ``bridge`` the p99 is that of the slowest
robot's latency minus the step.

Run: ``python -m benchmarks.ros_latency [--sizes 10 100 1000] [--runs 30:poses 1000:timer]
[--controllers real fixed] [--seconds 10] [--warmup 3] [--stale 0.5]`` (needs the ``ros``
extra). A size whose simulated team cannot keep every pose fresher than ``--stale`` never has
its whole team commanded, and the run stops with that error.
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
    "controller",
    "sustained_hz",
    "step_ms",
    "compute_ms",
    "compute_p99_ms",
    "pose_to_cmd_ms",
    "pose_to_cmd_p99_ms",
    "bridge_ms",
    "bridge_p99_ms",
    "ticks",
)
ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
#: ``--controller fixed`` starts the bridge through this: the real command line, with
#: ``Controller.step`` replaced by its first answer (see :func:`fixed_bridge`).
FIXED = "from benchmarks.ros_latency import fixed_bridge; fixed_bridge()"


def fixed_bridge(argv: Sequence[str] | None = None) -> None:
    """``terracover`` with ``Controller.step`` computed once and then returned as it is.

    What is left of a tick is the bridge's own work (poses in, the safety loop, commands out,
    the status), at the message traffic of a real run, with the controller's share near zero.
    """
    from terracover.cli import main as terracover_main
    from terracover.control.controller import Controller

    real = Controller.step
    first: dict[int, Any] = {}

    def step(self: Controller, poses: Any) -> Any:
        if id(self) not in first:
            first[id(self)] = real(self, poses)
        return first[id(self)]

    Controller.step = step  # type: ignore[method-assign]
    sys.exit(terracover_main(list(argv) if argv is not None else sys.argv[1:]))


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
    n: int,
    rate: float,
    sync: str,
    seconds: float,
    warmup: float,
    domain: int,
    stale: float = 0.5,
    controller: str = "real",
) -> dict[str, Any]:
    """One size at one asked rate: the row of the table."""
    import rclpy
    import rclpy.context
    import rclpy.executors
    from std_msgs.msg import String

    env = dict(os.environ)
    env.update(
        PYTHONPATH=os.pathsep.join([str(SRC), str(ROOT), env.get("PYTHONPATH", "")]),
        ROS_DOMAIN_ID=str(domain),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
    )
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    status: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        team = Path(tmp) / "team.csv"
        _write_team(n, 0, team)
        cli = [sys.executable, "-m", "terracover.cli"]
        bridge = cli if controller == "real" else [sys.executable, "-c", FIXED]
        args = ["paper-exp2", "--team", str(team)]
        procs = [
            subprocess.Popen(
                [*cli, "ros2-sim", *args, "--rate", "30"], env=env, stderr=subprocess.DEVNULL
            ),
            subprocess.Popen(
                [
                    *bridge,
                    "ros2",
                    *args,
                    *("--rate", str(rate), "--sync", sync, "--stale", str(stale)),
                ],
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
    # The controller's share of each tick; a bridge older than step_ms in the status: NaN.
    step = np.array([s.get("step_ms", np.nan) for s in ticks if s["pose_to_cmd_ms"] is not None])
    span = ticks[-1]["time"] - ticks[0]["time"] if len(ticks) > 1 else float("nan")
    return {
        "n": n,
        "rate_hz": rate,
        "sync": sync,
        "controller": controller,
        "sustained_hz": (len(ticks) - 1) / span,
        "step_ms": float(np.median(step)),
        "compute_ms": float(np.median(compute)),
        "compute_p99_ms": float(np.percentile(compute, 99)),
        "pose_to_cmd_ms": float(np.median(median_age)),
        "pose_to_cmd_p99_ms": float(np.percentile(max_age, 99)),
        "bridge_ms": float(np.median(median_age - step)),
        "bridge_p99_ms": float(np.percentile(max_age - step, 99)),
        "ticks": len(ticks),
    }


def table(rows: Sequence[dict[str, Any]]) -> str:
    head = (
        "| n | rate asked (Hz) | sync | controller | sustained (Hz) | step median (ms) | "
        "compute median (ms) | compute p99 | pose to cmd median (ms) | "
        "pose to cmd p99 (slowest robot) | bridge median (ms) | bridge p99 | ticks |"
    )
    lines = [head, "|" + "---|" * 13]
    for r in rows:
        lines.append(
            f"| {r['n']:,} | {r['rate_hz']:g} | {r['sync']} | {r['controller']} | "
            f"{r['sustained_hz']:.1f} | {r['step_ms']:.2f} | "
            f"{r['compute_ms']:.2f} | {r['compute_p99_ms']:.2f} | {r['pose_to_cmd_ms']:.2f} | "
            f"{r['pose_to_cmd_p99_ms']:.2f} | {r['bridge_ms']:.2f} | {r['bridge_p99_ms']:.2f} | "
            f"{r['ticks']} |"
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
    parser.add_argument(
        "--controllers",
        nargs="+",
        choices=("real", "fixed"),
        default=["real", "fixed"],
        help="real: the bridge as shipped; fixed: Controller.step answered from its first call, "
        "so that what is timed is the bridge alone",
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
    plan = [(n, r, c) for n in args.sizes for r in runs for c in args.controllers]
    for k, (n, (rate, sync), controller) in enumerate(plan):
        domain = args.domain + k % 10
        rows.append(
            run_one(n, rate, sync, args.seconds, args.warmup, domain, args.stale, controller)
        )
        print(table(rows[-1:]).splitlines()[-1], flush=True)
    print(table(rows))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))
    return rows


if __name__ == "__main__":
    main()
