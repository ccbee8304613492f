"""Time the compilation of the partition's kernels on an empty numba cache, and its reuse.

Each reading is a new process with ``NUMBA_CACHE_DIR`` set to a folder of its own (empty for
the first, filled by the first for the second): it calls
:func:`terracover.partition.warmup.compile_kernels` (what ``terracover run`` shows as the
"compiled kernels" phase), then drives a 100-robot team of paper-exp2 for ``--steps`` steps of
``Controller.step``, centralised and with a communication radius of 0.3 m, while listening to
numba's compile events, and reports the wall and CPU time of the compilation and which
kernels, if any, the steps still had to compile (none: the warm-up compiled them all with the
argument types the partition uses).

Run: ``python -m benchmarks.compile [--rounds 1] [--steps 4]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

_CHILD = """
import json, sys, time
from numba.core import event

from terracover.partition.warmup import compile_kernels

t, c = time.perf_counter(), time.process_time()
compile_kernels()
wall, cpu = time.perf_counter() - t, time.process_time() - c
heard = event.RecordingListener()
event.register("numba:compile", heard)
from benchmarks.step import team_scenario
from terracover import Controller

scenario = team_scenario(100)
for sc in (scenario, scenario.with_settings(communication_radius=0.3)):  # and r-limited cells
    controller = Controller(sc)
    p = sc.start_poses
    for _ in range(int(sys.argv[1])):
        p = p + sc.simulation.dt * controller.step(p).velocity
late = sorted(
    {e.data["dispatcher"].py_func.__qualname__ for _, e in heard.buffer
     if e.is_start and "dispatcher" in e.data}
)
print(json.dumps({"wall_s": wall, "cpu_s": cpu, "compiled_in_steps": late}))
"""


def reading(cache: Path, steps: int) -> dict[str, Any]:
    """One process's compilation (or loading) with numba's cache in ``cache``."""
    root = Path(__file__).resolve().parents[1]
    env = {
        **os.environ,
        "NUMBA_CACHE_DIR": str(cache),
        "PYTHONPATH": os.pathsep.join([str(root / "src"), str(root)]),
    }
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, str(steps)],
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"the compile reading failed: {proc.stderr.strip()}")
    out: dict[str, Any] = json.loads(proc.stdout.strip().splitlines()[-1])
    return out


def measure(rounds: int, steps: int) -> dict[str, Any]:
    cold, warm = [], []
    for _ in range(rounds):
        with tempfile.TemporaryDirectory() as tmp:
            cold.append(reading(Path(tmp), steps))
            warm.append(reading(Path(tmp), steps))
    return {
        "cold_wall_s": statistics.median(r["wall_s"] for r in cold),
        "cold_cpu_s": statistics.median(r["cpu_s"] for r in cold),
        "warm_wall_s": statistics.median(r["wall_s"] for r in warm),
        "warm_cpu_s": statistics.median(r["cpu_s"] for r in warm),
        "compiled_in_steps": sorted({k for r in cold + warm for k in r["compiled_in_steps"]}),
    }


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--steps", type=int, default=4)
    args = parser.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.2f}")
    r = measure(args.rounds, args.steps)
    print("| numba cache | compile_kernels wall (s) | CPU (s) |")
    print("|---|---|---|")
    print(f"| empty (first run on a machine) | {r['cold_wall_s']:.2f} | {r['cold_cpu_s']:.2f} |")
    print(f"| filled (every later run) | {r['warm_wall_s']:.2f} | {r['warm_cpu_s']:.2f} |")
    print(f"kernels the steps still compiled: {r['compiled_in_steps'] or 'none'}")
    print(f"load average {os.getloadavg()[0]:.2f}")
    return r


if __name__ == "__main__":
    main()
