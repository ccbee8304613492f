"""``Controller.step`` without its partition: the coverage input, the safety filter, the overhead.

The online controller (:class:`terracover.Controller`) on ``paper-exp2`` with teams as in
``benchmarks.step`` (half rabbits, half turtles, seed 0), in closed loop with the caller's own
Euler step, as in ``benchmarks.user``. The controller's partitioner is wrapped by a timer, so
each step gives its whole time and its partition's; the rest -- the argument checks, the
coverage input ``u_hat = -k (p - c)``, the safety filter's rows and QPs, the ``Command`` -- is
their difference. Medians over ``--repeats`` steps after ``--warmup`` untimed ones, wall-clock
and, in parentheses, CPU time of the process (the machine is shared).

Run from the repository root::

    PYTHONPATH=src python -m benchmarks.filter [--sizes 100 1000 10000] [--repeats 60] [--replay]

``--replay`` then runs the same steps again with the partitions recorded in the first pass (the
loop is deterministic, so the poses are the same): the step is then the rest alone, on caches
the partition has not just emptied.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np

from benchmarks.step import random_team
from terracover import Controller, load_scenario
from terracover.scenario import RobotSpec

SCENARIO = "paper-exp2"
SIZES = (100, 1000, 10000)


class _Timed:
    """A callable that records the wall and CPU time of each call of ``inner``."""

    def __init__(self, inner: Callable[..., Any]) -> None:
        self.inner = inner
        self.wall: list[float] = []
        self.cpu: list[float] = []
        self.outputs: list[Any] = []

    def __call__(self, *args: Any) -> Any:
        t0, c0 = time.perf_counter(), time.process_time()
        out = self.inner(*args)
        self.wall.append(time.perf_counter() - t0)
        self.cpu.append(time.process_time() - c0)
        self.outputs.append(out)
        return out


def run(n: int, repeats: int, warmup: int, seed: int = 0, replay: bool = False) -> dict[str, Any]:
    """Median ms of the step, its partition and the rest, for ``n`` robots in closed loop.

    ``replay``: then the same steps again with the partitions recorded, so that the step is the
    rest alone, on warm caches (``replay_ms``, ``replay_cpu_ms``)."""
    base = load_scenario(SCENARIO)
    species, start = random_team(base.world, n, np.random.default_rng(seed))
    team = [RobotSpec(s, (x, y)) for s, (x, y) in zip(species, start.tolist(), strict=True)]
    scenario = base.with_team(team)
    ctrl = Controller(scenario)
    partition = ctrl.partitioner = _Timed(ctrl.partitioner)  # type: ignore[assignment]
    step = _Timed(ctrl.step)
    for _ in _closed_loop(step, scenario.start_poses, scenario.simulation.dt, warmup + repeats):
        pass
    wall, cpu = step.wall[warmup:], step.cpu[warmup:]
    part_wall, part_cpu = partition.wall[warmup:], partition.cpu[warmup:]

    def ms(values: Sequence[float]) -> float:
        return 1e3 * statistics.median(values)

    row: dict[str, Any] = {
        "n": n,
        "step_ms": ms(wall),
        "step_cpu_ms": ms(cpu),
        "partition_ms": ms(part_wall),
        "partition_cpu_ms": ms(part_cpu),
        "rest_ms": ms([s - q for s, q in zip(wall, part_wall, strict=True)]),
        "rest_cpu_ms": ms([s - q for s, q in zip(cpu, part_cpu, strict=True)]),
        "rest_p90_ms": 1e3
        * float(np.percentile([s - q for s, q in zip(wall, part_wall, strict=True)], 90)),
    }
    if replay:
        recorded = iter(partition.outputs)
        ctrl.partitioner = lambda points, access: next(recorded)  # type: ignore[assignment]
        again = _Timed(ctrl.step)
        steps = len(partition.outputs)
        for _ in _closed_loop(again, scenario.start_poses, scenario.simulation.dt, steps):
            pass
        row["replay_ms"] = ms(again.wall[warmup:])
        row["replay_cpu_ms"] = ms(again.cpu[warmup:])
    return row


def _closed_loop(step: _Timed, p: Any, dt: float, steps: int) -> Iterator[Any]:
    """``steps`` calls of ``step``, each from the poses the last one's velocities led to."""
    for _ in range(steps):
        p = p + dt * step(p).velocity
        yield p


def main(argv: Sequence[str] | None = None) -> list[dict[str, Any]]:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.filter", description=__doc__)
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    ap.add_argument("--repeats", type=int, default=60)
    ap.add_argument("--warmup", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--replay",
        action="store_true",
        help="also replay the steps with their recorded partitions: the rest alone, warm caches",
    )
    args = ap.parse_args(argv)
    print(
        f"Controller.step on {SCENARIO} without its partition; load average at start "
        f"{os.getloadavg()[0]:.2f}; median of {args.repeats} closed-loop steps"
    )
    extra = " replay |" if args.replay else ""
    print(
        "| n | step (ms) wall (CPU) | partition | rest: coverage, filter, overhead | p90 rest |"
        + extra
    )
    print("|---|---|---|---|---|" + ("---|" if args.replay else ""))
    rows = []
    for n in args.sizes:
        r = run(n, args.repeats, args.warmup, args.seed, args.replay)
        rows.append(r)
        replayed = f" {r['replay_ms']:.3f} ({r['replay_cpu_ms']:.3f}) |" if args.replay else ""
        print(
            f"| {n:,} | {r['step_ms']:.2f} ({r['step_cpu_ms']:.2f}) | {r['partition_ms']:.2f} "
            f"({r['partition_cpu_ms']:.2f}) | {r['rest_ms']:.3f} ({r['rest_cpu_ms']:.3f}) | "
            f"{r['rest_p90_ms']:.3f} |" + replayed
        )
    print(f"load average at end {os.getloadavg()[0]:.2f}")
    return rows


if __name__ == "__main__":
    main()
