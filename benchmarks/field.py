"""Field scale (issue 18): peak memory and time of ``check`` and a 1,000-step ``run``.

For each scenario of ``--scenarios`` (default: the 500 m x 300 m ``field-lake`` against the
Robotarium-sized ``paper-exp2`` and ``lake``), black-box, as a user would run them:

* ``terracover check NAME``: wall time and peak RSS (of the child alone:
  :mod:`benchmarks.peak`);
* ``terracover run NAME --steps STEPS --no-figures --no-viewer --quiet``: wall time and peak RSS.

Each process is run ``--rounds`` times; the median is given. Run from the repository root:
``PYTHONPATH=src python -m benchmarks.field``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

from benchmarks.peak import run_peak


def measure(argv: list[str]) -> tuple[float, float]:
    """Wall time (s) and peak RSS (MB) of ``python -m terracover ARGV`` as a child process."""
    code = "import sys; from terracover.cli import main; sys.exit(main(sys.argv[1:]))"
    wall, peak, status, err = run_peak([sys.executable, "-c", code, *argv])
    if status != 0:
        raise SystemExit(f"terracover {' '.join(argv)} failed: {err.strip()}")
    return wall, peak


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", default=["field-lake", "paper-exp2", "lake"])
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(argv)
    print(f"load average: {Path('/proc/loadavg').read_text().split()[:3]}")
    print("scenario      | check s | check MB | run s | run MB")
    for name in args.scenarios:
        checks, runs = [], []
        for _ in range(args.rounds):
            checks.append(measure(["check", name]))
            with tempfile.TemporaryDirectory() as tmp:
                out = str(Path(tmp) / "out")
                quiet = ["--no-figures", "--no-viewer", "--quiet"]
                runs.append(
                    measure(["run", name, "--out", out, "--steps", str(args.steps), *quiet])
                )
        cw, cm = (statistics.median(v) for v in zip(*checks, strict=True))
        rw, rm = (statistics.median(v) for v in zip(*runs, strict=True))
        print(f"{name:13s} | {cw:7.1f} | {cm:8.0f} | {rw:5.1f} | {rm:6.0f}")
    print(f"load average: {Path('/proc/loadavg').read_text().split()[:3]}")


if __name__ == "__main__":
    main()
