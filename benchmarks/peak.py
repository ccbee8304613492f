"""Peak memory of a child process, and not of the process that starts it.

On Linux a process's peak RSS (``ru_maxrss``) keeps the high-water mark of the memory it was
started from: Python's :mod:`subprocess` starts a child by ``vfork`` (or ``fork``) and ``exec``,
and ``exec`` keeps the peak of the memory it replaces, which is the parent's. So ``wait4``'s
``ru_maxrss`` of a child, or the child's own ``getrusage``, is at least the parent's peak (a
child that runs ``pass`` from a 1.2 GB benchmark process reads 1.2 GB). :func:`run_peak` starts
the command from a small launcher (a fresh interpreter, about 10 MB) that forks and executes it
and reads ``wait4`` of it: the peak of the command and of the processes it waited for, never
less, and at most the launcher's own few megabytes more.

Examples
--------
>>> import sys
>>> wall, peak, code, err = run_peak([sys.executable, "-c", "x = bytearray(200_000_000)"])
>>> code, 190 < peak < 300
(0, True)
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

__all__ = ["run_peak"]

_LAUNCHER = """
import os, sys
pid = os.fork()
if pid == 0:
    try:
        os.execvp(sys.argv[2], sys.argv[2:])
    except OSError as exc:
        sys.stderr.write(f"{sys.argv[2]}: {exc}\\n")
    finally:
        os._exit(127)
_, status, usage = os.wait4(pid, 0)
with open(sys.argv[1], "w") as f:
    f.write(f"{usage.ru_maxrss} {os.waitstatus_to_exitcode(status)}")
"""


def run_peak(
    cmd: Sequence[str], env: Mapping[str, str] | None = None
) -> tuple[float, float, int, str]:
    """Run ``cmd`` (stdout discarded): wall seconds, peak RSS (MB), exit code, stderr.

    The wall time includes starting the launcher (about 30 ms on the benchmarks' machine).
    """
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "peak"
        start = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-c", _LAUNCHER, str(report), *cmd],
            env=None if env is None else dict(env),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            check=False,
        )
        wall = time.perf_counter() - start
        if proc.returncode != 0 or not report.exists():
            return wall, float("nan"), proc.returncode or 1, proc.stderr
        kb, code = (int(v) for v in report.read_text().split())
    return wall, kb / 1024.0, code, proc.stderr
