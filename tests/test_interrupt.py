"""Ctrl-C is never lost: exit 130 and the previous output folder untouched, whenever it comes."""

from __future__ import annotations

import contextlib
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from terracover import interrupt
from terracover.cli import main

ROOT = Path(__file__).resolve().parents[1]


def old_folder(tmp_path: Path) -> Path:
    out = tmp_path / "run"
    out.mkdir()
    (out / "precious.txt").write_text("the previous results\n")
    return out


def short_run(out: Path) -> int:
    """``terracover run`` of two steps of paper-exp2 into ``out``, from Python."""
    return main(["run", "paper-exp2", "--out", str(out), "--steps", "2", "--quiet", "--force"])


def assert_untouched(out: Path) -> None:
    assert [p.name for p in out.iterdir()] == ["precious.txt"]
    assert (out / "precious.txt").read_text() == "the previous results\n"
    assert [p.name for p in out.parent.iterdir() if p.name.startswith(".")] == []


def test_an_interrupt_a_library_swallows_still_stops_the_job(tmp_path, capsys, monkeypatch):
    """The flag is sticky: the run goes on, but nothing replaces the old folder, and exit 130."""
    import terracover.jobs as jobs

    class Swallowing(jobs.ResultsWriter):
        def end(self, run):
            # what a broad `except BaseException` in a library does
            with contextlib.suppress(KeyboardInterrupt):
                os.kill(os.getpid(), signal.SIGINT)
            return super().end(run)

    monkeypatch.setattr(jobs, "ResultsWriter", Swallowing)
    out = old_folder(tmp_path)
    code = short_run(out)
    assert code == 130
    assert "interrupted" in capsys.readouterr().err
    assert_untouched(out)


def test_main_gives_sigint_back(capsys):
    before = signal.getsignal(signal.SIGINT)
    assert main(["check", "paper-exp2"]) == 0
    capsys.readouterr()
    assert signal.getsignal(signal.SIGINT) is before


def test_commit_without_install_changes_nothing():
    interrupt.uninstall()
    with interrupt.commit():
        pass
    assert not interrupt.committed()


#: The command as the console script runs it, once the interpreter is up (an interrupt during
#: Python's own start-up, before any code of ours, is Python's: "Fatal Python error", exit 1).
COMMAND = "import sys; print('up', flush=True); from terracover.cli import main; sys.exit(main())"


def run_and_interrupt(out: Path, delay: float | None, env: dict[str, str]) -> tuple[int, str]:
    argv = [sys.executable, "-c", COMMAND, "run", "paper-exp2", "--out", str(out)]
    proc = subprocess.Popen(
        [*argv, "--steps", "3", "--force", "--quiet"],
        stderr=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        env=env,
    )
    assert proc.stdout is not None
    assert proc.stdout.readline() == "up\n"
    if delay is not None:
        try:
            proc.wait(timeout=delay)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGINT)
    _, err = proc.communicate()
    return proc.returncode, err


def test_interrupted_at_random_moments(tmp_path):
    """SIGINT at random moments of a real run (imports, world, simulation, figures, writing).

    Whatever the moment: exit 130 with the old folder untouched, or, if the run had already
    put its results in place, exit 0 with the new folder complete. (In the moment before
    ``main`` installs its handling, Python's own ends the process by SIGINT: -2 here, 130 in a
    shell, nothing written.) The delays are random, not the outcome being timed: the test makes
    no assumption on how long anything takes.
    """
    env = {
        "PYTHONPATH": str(ROOT / "src"),
        "PATH": os.environ.get("PATH", ""),
        "MPLBACKEND": "Agg",
        "MPLCONFIGDIR": str(tmp_path / "mpl"),  # a fresh clone: matplotlib builds its cache
        "HOME": str(tmp_path),
    }
    probe = tmp_path / "probe"
    start = time.monotonic()
    code, err = run_and_interrupt(probe, None, env)
    span = time.monotonic() - start  # only to spread the delays over a run, never asserted
    assert code == 0, err
    rng = random.Random(17)
    outcomes = []
    for k in range(int(os.environ.get("TERRACOVER_INTERRUPT_TRIES", "14"))):
        (tmp_path / f"try{k}").mkdir()
        out = old_folder(tmp_path / f"try{k}")
        delay = rng.uniform(0.0, 1.1 * span)
        code, err = run_and_interrupt(out, delay, env)
        outcomes.append(code)
        if code == 0:
            assert (out / "summary.json").is_file() and (out / "final.png").is_file()
            assert not (out / "precious.txt").exists()
        else:
            assert code in (130, -signal.SIGINT), f"delay {delay:.3f} s: exit {code}: {err}"
            if code == 130:
                assert err.strip().endswith("interrupted; no output was written"), err
            else:
                assert "KeyboardInterrupt" in err, err
            assert_untouched(out)
    assert set(outcomes) <= {0, 130, -signal.SIGINT}


@pytest.mark.parametrize("moment", ["figures", "data"])
def test_interrupt_at_a_named_moment(tmp_path, capsys, monkeypatch, moment):
    """Interrupted while the figures (and matplotlib) or the data files are being written."""
    import terracover.jobs as jobs

    def interrupted(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGINT)
        raise AssertionError("the SIGINT did not interrupt")

    class Interrupted(jobs.ResultsWriter):
        def record(self, sample):  # in the middle of the run, while the data files stream
            super().record(sample)
            if sample.index == 1:
                interrupted()

    if moment == "figures":
        import terracover.viz

        monkeypatch.setattr(terracover.viz, "save_figures", interrupted)
    else:
        monkeypatch.setattr(jobs, "ResultsWriter", Interrupted)
    out = old_folder(tmp_path)
    code = short_run(out)
    assert code == 130, capsys.readouterr().err
    assert_untouched(out)


@pytest.mark.parametrize("where", ["command", "parser"])
def test_an_interrupt_an_import_turns_into_another_error_is_still_one(
    tmp_path, capsys, monkeypatch, where
):
    """SIGINT inside a C extension's initialisation comes out as ``ImportError`` (pybind11 says
    "initialization failed", as CI saw from matplotlib): exit 130, the old folder untouched."""
    import terracover.cli as cli
    import terracover.viz

    def import_interrupted(*args, **kwargs):
        try:
            os.kill(os.getpid(), signal.SIGINT)
        except KeyboardInterrupt as exc:  # what pybind11's module init does with it
            raise ImportError("initialization failed") from exc
        raise AssertionError("the SIGINT did not interrupt")

    if where == "command":
        monkeypatch.setattr(terracover.viz, "save_figures", import_interrupted)
    else:
        monkeypatch.setattr(cli, "build_parser", import_interrupted)
    out = old_folder(tmp_path)
    code = short_run(out)
    err = capsys.readouterr().err
    assert code == 130, err
    assert err.strip().endswith("interrupted; no output was written"), err
    assert "internal error" not in err
    assert_untouched(out)


def test_an_internal_error_without_an_interrupt_is_still_reported(tmp_path, capsys, monkeypatch):
    """The other side: an ImportError with no SIGINT is an internal error, exit 1."""
    import terracover.viz

    def broken(*args, **kwargs):
        raise ImportError("initialization failed")

    monkeypatch.setattr(terracover.viz, "save_figures", broken)
    out = old_folder(tmp_path)
    code = short_run(out)
    assert code == 1
    assert "internal error: ImportError: initialization failed" in capsys.readouterr().err
    assert_untouched(out)
