"""The speed a user sees: the online controller, a whole ``terracover run``, and ``reproduce``.

``benchmarks.step`` times the parts of one control step; this times what a user runs:

* ``Controller.step`` (the online controller, :class:`terracover.Controller`) at each size, in
  closed loop with the caller's own Euler step: the median over ``--repeats`` steps after
  ``--warmup`` untimed ones;
* ``terracover run`` end to end, black-box, as a user would: a team of ``--run-robots`` (half
  rabbits, half turtles, as in ``benchmarks.step``) written as a team CSV, run for
  ``--long`` and ``--short`` steps with ``--no-figures --quiet``; the time per step is the
  difference of the two wall times over the difference of the steps (so the start-up and the
  world's construction cancel), and the peak RSS is the longer run's (``wait4`` of it,
  from a small launcher: :mod:`benchmarks.peak`);
* ``terracover reproduce`` (with its figures and GIFs) as one process: wall time and peak RSS;
* peak memory of ``terracover run`` with each of ``--memory-robots`` (10,000) for each of
  ``--memory-steps`` (200 and 1,000), ``--no-figures --quiet``: the peak RSS of each process
  (as above; median of ``--memory-rounds``, default 1), to show it flat in the number of steps;
* the writing share of a run: ``terracover run`` of ``--writing-robots`` (1,000) for each of
  ``--writing-steps`` (200 and 1,000), ``--no-figures --quiet``, in a child process whose
  writers are timed (the data files streamed during the run, the page's data kept during it,
  and what is written at the end: ``viewer.json``, ``scenario.yaml``), against the command's
  wall time (from ``terracover.cli.main``, after the imports) and against the whole process's,
  for the Parquet trajectory (the default) and for ``--trajectory csv``; and per sample, the
  writers' time against the rest of the step (what the writing adds to every step).

Every process-level measurement is repeated ``--rounds`` times and the median is given.

Run from the repository root: ``PYTHONPATH=src python -m benchmarks.user``.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.peak import run_peak
from benchmarks.step import random_team, team_scenario
from terracover import Controller, load_scenario
from terracover.io.team import team_to_csv
from terracover.scenario import RobotSpec

SCENARIO = "paper-exp2"
SIZES = (100, 1000, 10000)


def controller_step(n: int, repeats: int, warmup: int, seed: int = 0) -> dict[str, Any]:
    """Median wall and CPU time (ms) of ``Controller.step`` for ``n`` robots in closed loop."""
    scenario = team_scenario(n, seed, SCENARIO)
    ctrl = Controller(scenario)
    dt = scenario.simulation.dt
    p = scenario.start_poses
    walls, cpus = [], []
    for k in range(warmup + repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        cmd = ctrl.step(p)
        t1, c1 = time.perf_counter(), time.process_time()
        p = p + dt * cmd.velocity
        if k >= warmup:
            walls.append(t1 - t0)
            cpus.append(c1 - c0)
    return {
        "n": n,
        "step_ms": 1e3 * statistics.median(walls),
        "step_cpu_ms": 1e3 * statistics.median(cpus),
        "p90_ms": 1e3 * float(np.percentile(walls, 90)),
    }


def _timed(cmd: list[str]) -> tuple[float, float]:
    """Wall seconds and peak RSS (MB) of one child process, which must succeed (the peak of
    the child, not of this process: :func:`benchmarks.peak.run_peak`)."""
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1] / "src")}
    wall, peak, code, err = run_peak(cmd, env)
    if code != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {err.strip()}")
    return wall, peak


def run_per_step(robots: int, short: int, long: int, rounds: int, seed: int = 0) -> dict[str, Any]:
    """``terracover run`` of ``robots`` robots: ms per step (long minus short run) and peak RSS."""
    base = load_scenario(SCENARIO)
    species, start = random_team(base.world, robots, np.random.default_rng(seed))
    team = [RobotSpec(s, (x, y)) for s, (x, y) in zip(species, start.tolist(), strict=True)]
    per_step, rss = [], []
    with tempfile.TemporaryDirectory() as tmp:
        csv = Path(tmp) / "team.csv"
        csv.write_text(team_to_csv(team), encoding="utf-8")
        for r in range(rounds):
            walls = {}
            for steps in (short, long):
                out = Path(tmp) / f"run-{r}-{steps}"
                cmd = [sys.executable, "-m", "terracover.cli", "run", SCENARIO, "--team", str(csv)]
                cmd += ["--steps", str(steps), "--out", str(out), "--no-figures", "--quiet"]
                walls[steps], peak = _timed(cmd)
            per_step.append((walls[long] - walls[short]) / (long - short))
            rss.append(peak)
    return {
        "robots": robots,
        "steps": f"{long} - {short}",
        "per_step_ms": 1e3 * statistics.median(per_step),
        "range_ms": (1e3 * min(per_step), 1e3 * max(per_step)),
        "peak_rss_mb": statistics.median(rss),
    }


def _team_csv(folder: Path, robots: int, seed: int = 0) -> Path:
    base = load_scenario(SCENARIO)
    species, start = random_team(base.world, robots, np.random.default_rng(seed))
    team = [RobotSpec(s, (x, y)) for s, (x, y) in zip(species, start.tolist(), strict=True)]
    csv = folder / f"team-{robots}.csv"
    csv.write_text(team_to_csv(team), encoding="utf-8")
    return csv


def run_memory(robots: int, steps: list[int], rounds: int) -> list[dict[str, Any]]:
    """Peak RSS (MB) and wall time (s) of ``terracover run`` of ``robots`` for each of ``steps``."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        csv = _team_csv(Path(tmp), robots)
        for n_steps in steps:
            walls, rss = [], []
            for r in range(rounds):
                out = Path(tmp) / f"mem-{n_steps}-{r}"
                cmd = [sys.executable, "-m", "terracover.cli", "run", SCENARIO, "--team", str(csv)]
                cmd += ["--steps", str(n_steps), "--out", str(out), "--no-figures", "--quiet"]
                wall, peak = _timed(cmd)
                walls.append(wall)
                rss.append(peak)
            rows.append(
                {
                    "robots": robots,
                    "steps": n_steps,
                    "peak_rss_mb": statistics.median(rss),
                    "rss_range_mb": (min(rss), max(rss)),
                    "wall_s": statistics.median(walls),
                }
            )
    return rows


#: Which timers a writing share adds up (the rest is the simulation, start-up and imports).
WRITING = ("data files", "page data", "end files")


def time_writing(argv: list[str]) -> dict[str, float]:
    """Run ``terracover`` with ``argv`` in this process, timing its writers (seconds).

    ``data files`` is the :class:`~terracover.io.results.ResultsWriter` (trajectory, cost.csv,
    summary.json) during and at the end of the run, ``page data`` the
    :class:`~terracover.viewer.data.PageRecorder` (its frames and cells), ``end files`` what
    is written after the loop (``viewer.json``, ``scenario.yaml``), ``simulate``
    the loop with its recorders, ``record`` the writers' time per sample (``samples`` of them),
    of which ``page cells`` is the page's cells (a few frames, whatever the length: so the part
    that grows with the steps is ``record - page cells``), ``command`` the whole command; each
    also as CPU time of the run's thread (``cpu <name>``), which other jobs on the machine
    disturb less. ``other threads`` is the CPU time of the process's other threads during the
    command: the trajectory's writer thread (:mod:`terracover.io.trajectory`), whose work
    overlaps the run's on a second core.
    """
    start, start_cpu = time.perf_counter(), time.thread_time()
    start_process = time.process_time()
    import terracover.jobs as jobs
    import terracover.viewer as viewer
    from terracover.cli import main
    from terracover.io.results import ResultsWriter
    from terracover.viewer.data import PageRecorder

    keys = (*WRITING, "simulate", "record", "page cells")
    spent: dict[str, float] = dict.fromkeys((*keys, *(f"cpu {k}" for k in keys)), 0.0)
    spent["samples"] = 0

    def timed(owner: Any, name: str, key: str) -> None:
        real = getattr(owner, name)

        @functools.wraps(real)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            t, c = time.perf_counter(), time.thread_time()
            try:
                return real(*args, **kwargs)
            finally:
                wall, cpu = time.perf_counter() - t, time.thread_time() - c
                spent[key] += wall
                spent[f"cpu {key}"] += cpu
                if name == "record":  # the part of the writing that grows with the steps
                    spent["record"] += wall
                    spent["cpu record"] += cpu
                    spent["samples"] += owner is ResultsWriter

        setattr(owner, name, wrapper)

    for method in ("begin", "record", "end", "close"):
        timed(ResultsWriter, method, "data files")
        timed(PageRecorder, method, "page data")
    timed(PageRecorder, "_cells_of", "page cells")  # within page data's record(): fixed
    timed(viewer, "write_viewer_files", "end files")  # viewer.json, view.html, scenario.yaml
    timed(jobs, "simulate_to", "simulate")
    code = main(argv)
    if code != 0:
        raise RuntimeError(f"terracover {' '.join(argv)} exited {code}")
    spent["command"] = time.perf_counter() - start
    spent["cpu command"] = time.thread_time() - start_cpu
    spent["other threads"] = time.process_time() - start_process - spent["cpu command"]
    return spent


def writing_share(robots: int, steps: int, rounds: int) -> list[dict[str, Any]]:
    """The writing share of ``terracover run`` (``--no-figures``), Parquet and CSV trajectory."""
    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root / "src"), str(root)])}
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        csv = _team_csv(Path(tmp), robots)
        for fmt in ("parquet", "csv"):
            measured = []
            for r in range(rounds):
                argv = ["run", SCENARIO, "--team", str(csv), "--steps", str(steps)]
                argv += ["--out", str(Path(tmp) / f"w-{fmt}-{r}"), "--no-figures", "--quiet"]
                argv += ["--trajectory", fmt]
                code = (
                    "import json, sys; from benchmarks.user import time_writing; "
                    "print(json.dumps(time_writing(sys.argv[1:])))"
                )
                t = time.perf_counter()
                proc = subprocess.run(
                    [sys.executable, "-c", code, *argv],
                    env=env,
                    capture_output=True,
                    text=True,
                    check=False,
                )
                process = time.perf_counter() - t
                if proc.returncode != 0:
                    raise RuntimeError(f"writing share ({fmt}) failed: {proc.stderr.strip()}")
                measured.append(json.loads(proc.stdout.strip().splitlines()[-1]))
                measured[-1]["process"] = process
            share = [sum(m[k] for k in WRITING) / m["command"] for m in measured]
            cpu = [sum(m[f"cpu {k}"] for k in WRITING) / m["cpu command"] for m in measured]
            whole = [sum(m[k] for k in WRITING) / m["process"] for m in measured]
            mid = sorted(range(rounds), key=lambda i: share[i])[rounds // 2]
            rows.append(
                {
                    "robots": robots,
                    "steps": steps,
                    "format": fmt,
                    "share": share[mid],
                    "share_range": (min(share), max(share)),
                    "cpu_share": statistics.median(cpu),
                    "process_share": statistics.median(whole),
                    # per sample: the writers' record() against the rest of the loop's step
                    "per_sample_ms": 1e3
                    * (measured[mid]["record"] - measured[mid]["page cells"])
                    / measured[mid]["samples"],
                    "step_ms": 1e3
                    * (measured[mid]["simulate"] - measured[mid]["record"])
                    / measured[mid]["samples"],
                    **measured[mid],
                }
            )
    return rows


def reproduce_wall(rounds: int) -> dict[str, Any]:
    """Wall time (s) and peak RSS (MB) of ``terracover reproduce`` with figures and GIFs."""
    walls, rss = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(rounds):
            cmd = [sys.executable, "-m", "terracover.cli", "reproduce", "--quiet"]
            wall, peak = _timed([*cmd, "--out", str(Path(tmp) / f"repro-{r}")])
            walls.append(wall)
            rss.append(peak)
    return {
        "wall_s": statistics.median(walls),
        "runs": walls,
        "peak_rss_mb": statistics.median(rss),
    }


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.user", description=__doc__)
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--warmup", type=int, default=3)
    ap.add_argument("--run-robots", type=int, default=1000)
    ap.add_argument("--short", type=int, default=10)
    ap.add_argument("--long", type=int, default=70)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--memory-robots", type=int, nargs="+", default=[10000])
    ap.add_argument("--memory-steps", type=int, nargs="+", default=[200, 1000])
    ap.add_argument("--memory-rounds", type=int, default=1)
    ap.add_argument("--writing-robots", type=int, default=1000)
    ap.add_argument("--writing-steps", type=int, nargs="+", default=[200, 1000])
    ap.add_argument("--no-run", action="store_true", help="skip the terracover run timing")
    ap.add_argument("--no-reproduce", action="store_true", help="skip the reproduce timing")
    ap.add_argument("--no-memory", action="store_true", help="skip the peak memory of run")
    ap.add_argument("--no-writing", action="store_true", help="skip the writing share of run")
    args = ap.parse_args(argv)
    load = os.getloadavg()[0]
    print(f"terracover, what a user sees ({SCENARIO}); load average at start {load:.2f}")
    out: dict[str, Any] = {
        "load": load,
        "controller": [],
        "run": None,
        "reproduce": None,
        "memory": None,
        "writing": None,
    }
    print("| Controller.step, n | median (ms) wall (CPU) | p90 (ms) |\n|---|---|---|")
    for n in args.sizes:
        row = controller_step(n, args.repeats, args.warmup)
        out["controller"].append(row)
        print(f"| {n:,} | {row['step_ms']:.2f} ({row['step_cpu_ms']:.2f}) | {row['p90_ms']:.2f} |")
    if not args.no_run:
        run = run_per_step(args.run_robots, args.short, args.long, args.rounds)
        out["run"] = run
        lo, hi = run["range_ms"]
        print(
            f"terracover run, {run['robots']:,} robots, steps {run['steps']}: "
            f"{run['per_step_ms']:.1f} ms per step (range {lo:.1f}-{hi:.1f} over "
            f"{args.rounds} rounds), peak RSS {run['peak_rss_mb']:.0f} MB"
        )
    if not args.no_reproduce:
        rep = reproduce_wall(args.rounds)
        out["reproduce"] = rep
        runs = ", ".join(f"{w:.1f}" for w in rep["runs"])
        print(
            f"terracover reproduce: {rep['wall_s']:.1f} s wall (runs: {runs}), "
            f"peak RSS {rep['peak_rss_mb']:.0f} MB"
        )
    if not args.no_memory:
        rows = [
            row
            for robots in args.memory_robots
            for row in run_memory(robots, args.memory_steps, args.memory_rounds)
        ]
        out["memory"] = rows
        print("| terracover run, robots | steps | peak RSS (MB) (range) | wall (s) |")
        print("|---|---|---|---|")
        for m in rows:
            lo, hi = m["rss_range_mb"]
            print(
                f"| {m['robots']:,} | {m['steps']:,} | {m['peak_rss_mb']:.0f} ({lo:.0f}-{hi:.0f}) "
                f"| {m['wall_s']:.1f} |"
            )
    if not args.no_writing:
        rows = [
            row
            for steps in args.writing_steps
            for row in writing_share(args.writing_robots, steps, args.rounds)
        ]
        out["writing"] = rows
        print(
            "| terracover run, robots x steps | trajectory | writing share of the command, wall "
            "(range) | CPU | of the process | per sample: writing / rest of the step (ms) "
            "| data files (s) | page data (s) | viewer.json + scenario.yaml (s) | simulate (s) "
            "| command (s) | process (s) | other threads, CPU (s) |"
        )
        print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
        for w in rows:
            lo, hi = w["share_range"]
            print(
                f"| {w['robots']:,} x {w['steps']:,} | {w['format']} | {100 * w['share']:.1f}% "
                f"({100 * lo:.1f}-{100 * hi:.1f}) | {100 * w['cpu_share']:.1f}% "
                f"| {100 * w['process_share']:.1f}% "
                f"| {w['per_sample_ms']:.2f} / {w['step_ms']:.2f} "
                f"| {w['data files']:.2f} | {w['page data']:.2f} | {w['end files']:.2f} "
                f"| {w['simulate']:.2f} | {w['command']:.2f} | {w['process']:.2f} "
                f"| {w['other threads']:.2f} |"
            )
    return out


if __name__ == "__main__":
    main()
