"""Runs per minute of a study: a plain loop, the sequential study mode, a local Dask cluster.

The study is 200 short runs on ``paper-exp2``'s world (10 robots, random valid starts, both cell
definitions, 40 steps). Three ways to execute the same runs are timed:

* ``plain loop``: ``simulate`` + ``summarize`` for each run in this process (no files, no Dask);
* ``study, sequential``: ``terracover study --workers 0`` (per-run files, then the table);
* ``study, local cluster``: ``terracover study --workers N`` (an embedded LocalCluster of N
  single-threaded processes; its start-up and shutdown are included in the time).

Each mode is timed ``--repeat`` times, the rounds alternating between modes, and the best
time is reported (the machine may be shared). Run:
``python -m benchmarks.study [--runs 200] [--steps 40] [--workers N] [--repeat 2]``
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path

from terracover.metrics import summarize
from terracover.study import dask_client, run_study, study_from_text
from terracover.study.runner import RunTask, simulate_run

STUDY = """\
name: bench
base: paper-exp2
seed: 1
replicates: {replicates}
fixed:
  team_size: 10
  steps: {steps}
grid:
  partition: [capable, paper]
"""


def _loop(study) -> None:
    base_data, base_hash = study.base_data, study.base_hash
    for run in study.runs():
        summarize(simulate_run(RunTask(run, base_hash, base_data, study.species, False)))


def _study(study, workers: int) -> None:
    tmp = Path(tempfile.mkdtemp(prefix="terracover-bench-"))
    try:
        outcome = run_study(study, tmp / "out", workers=workers)
        if outcome.failed or outcome.lost:
            raise SystemExit(f"benchmark runs failed: {outcome}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _startup(workers: int) -> None:
    with dask_client(None, workers) as client:
        client.nthreads()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200, help="runs (even; default 200)")
    ap.add_argument("--steps", type=int, default=40, help="steps per run (default 40)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="cluster size")
    ap.add_argument("--repeat", type=int, default=2, help="rounds; the best is reported")
    args = ap.parse_args()
    study = study_from_text(STUDY.format(replicates=args.runs // 2, steps=args.steps), "bench")
    n = len(study.runs())
    modes = [
        ("plain loop", 1, lambda: _loop(study)),
        ("study, sequential (`--workers 0`)", 1, lambda: _study(study, 0)),
        (
            f"study, local cluster (`--workers {args.workers}`)",
            args.workers,
            lambda: _study(study, args.workers),
        ),
    ]
    load = [os.getloadavg()[0]]
    best = {name: float("inf") for name, _, _ in modes}
    # Rounds alternate the modes, so that a burst of load elsewhere does not hit one mode only.
    for _ in range(args.repeat):
        for name, _, fn in modes:
            start = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - start)
    start = time.perf_counter()
    _startup(args.workers)
    startup = time.perf_counter() - start
    load.append(os.getloadavg()[0])

    loop = best["plain loop"]
    print(
        f"{n} runs of 10 robots x {args.steps} steps on paper-exp2; {os.cpu_count()} cores, "
        f"Python {platform.python_version()}; best of {args.repeat}; 1-min load average "
        f"{load[0]:.1f} before, {load[1]:.1f} after"
    )
    print()
    print("| mode | processes | wall time (s) | runs per minute | vs plain loop |")
    print("|---|---|---|---|---|")
    for name, procs, _ in modes:
        wall = best[name]
        print(f"| {name} | {procs} | {wall:.1f} | {60 * n / wall:.0f} | {loop / wall:.2f}x |")
    print()
    print(f"Starting and closing the {args.workers}-worker local cluster alone: {startup:.1f} s.")


if __name__ == "__main__":  # the guard matters: Dask's worker processes re-import this module
    main()
