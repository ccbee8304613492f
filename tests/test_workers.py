"""Jobs in worker processes: results in order, progress relayed, and no worker left running."""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from terracover.errors import ScenarioError
from terracover.workers import run_in_processes

ROOT = Path(__file__).resolve().parents[1]
METHODS = ["spawn", *(["fork"] if "fork" in mp.get_all_start_methods() else [])]


# The jobs: module functions, so that a spawned worker can import them.
def square(x, progress):
    update = progress(f"square {x}", 2, "part")
    update(1, 2)
    update(2, 2)
    return x * x, os.getpid()


def fail(x, progress):
    if x == 1:
        raise ScenarioError("no such key", where="team[3].position")
    return x


def die(x, progress):
    if x == 1:
        os._exit(7)
    time.sleep(30)


def sleep(x, progress):
    progress("sleeping", 1)
    time.sleep(30)


def _no_children() -> bool:
    return mp.active_children() == []


@pytest.mark.parametrize("method", METHODS)
def test_results_come_back_in_the_tasks_order_and_progress_is_relayed(method):
    seen: list[tuple] = []

    def progress(label, total, unit="step"):
        seen.append(("open", label, total, unit))
        return lambda done, total: seen.append((label, done, total))

    tasks = [3, 1, 4, 1, 5]
    out = run_in_processes(square, tasks, workers=2, progress=progress, start_method=method)
    assert [r for r, _ in out] == [9, 1, 16, 1, 25]
    assert len({pid for _, pid in out}) == 2 and os.getpid() not in {pid for _, pid in out}
    for x in (3, 4, 5):
        label = f"square {x}"
        mine = [m for m in seen if label in m]
        assert mine == [("open", label, 2, "part"), (label, 1, 2), (label, 2, 2)]
    assert _no_children()


@pytest.mark.parametrize("method", METHODS)
def test_a_job_error_is_raised_as_it_was_and_every_worker_is_ended(method):
    with pytest.raises(ScenarioError) as info:
        run_in_processes(fail, [0, 1, 2, 3], workers=2, start_method=method)
    assert info.value.where == "team[3].position" and info.value.message == "no such key"
    assert _no_children()


def test_a_worker_that_dies_is_an_error_not_a_hang():
    start = time.monotonic()
    with pytest.raises(RuntimeError, match=r"ended without finishing its job \(exit code 7\)"):
        run_in_processes(die, [0, 1], workers=2, start_method="spawn")
    assert time.monotonic() - start < 25  # the sleeping worker was ended, not waited for
    assert _no_children()


@pytest.mark.skipif(threading.current_thread() is not threading.main_thread(), reason="signals")
def test_ctrl_c_in_the_parent_ends_every_worker_before_it_goes_on():
    timer = threading.Timer(3.0, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            run_in_processes(sleep, [0, 1, 2], workers=2, start_method="spawn")
    finally:
        timer.cancel()
    assert _no_children()


@pytest.mark.parametrize("method", METHODS)
def test_a_terminals_ctrl_c_is_the_parents_alone(method):
    """Ctrl-C reaches the whole process group; at any moment, starting workers included, it
    interrupts the parent, which ends the workers. A forked worker (the default on Linux)
    never prints a KeyboardInterrupt of its own."""
    script = (
        "import sys; sys.path.insert(0, 'tests'); from test_workers import sleep\n"
        "from terracover.workers import run_in_processes\n"
        "if __name__ == '__main__':\n"
        "    try:\n"  # before 'up': the signal may come the moment 'up' is written
        "        print('up', flush=True)\n"
        f"        run_in_processes(sleep, [1, 2, 3], workers=2, start_method={method!r})\n"
        "    except KeyboardInterrupt:\n"
        "        print('interrupted', flush=True)\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    for delay in (0.0, 0.05, 0.2, 0.6):
        proc = subprocess.Popen(
            [sys.executable, "-c", script],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
            cwd=ROOT,
            start_new_session=True,
        )
        assert proc.stdout is not None and proc.stdout.readline() == "up\n"
        time.sleep(delay)
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=60)
        assert (proc.returncode, out) == (0, "interrupted\n"), (delay, err)
        if method == "fork":  # a spawned interpreter can be interrupted while it starts
            assert err == "", (delay, err)


# ----------------------------------------------------------------------------------------------
# reproduce in worker processes


def _reproduce(out: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    argv = [sys.executable, "-m", "terracover.cli", "reproduce", "--out", str(out), "--quiet"]
    argv += ["--steps", "4", "--no-html", *extra]
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "MPLBACKEND": "Agg"}
    return subprocess.run(argv, capture_output=True, text=True, env=env, check=False, cwd=ROOT)


def test_reproduce_in_processes_writes_the_same_report_as_one_after_the_other(tmp_path):
    one = _reproduce(tmp_path / "one", "--jobs", "1", "--no-figures", "--no-animation")
    two = _reproduce(tmp_path / "two", "--jobs", "2", "--no-figures", "--no-animation")
    assert one.returncode == 0 and two.returncode == 0, one.stderr + two.stderr
    report = [(tmp_path / d / "report.md").read_bytes() for d in ("one", "two")]
    assert report[0] == report[1]
    rows = [json.loads((tmp_path / d / "report.json").read_text()) for d in ("one", "two")]
    for row in (*rows[0], *rows[1]):
        del row["wall_time_s"]  # the simulations' own time
    assert rows[0] == rows[1]
    runs = {str(p.relative_to(tmp_path / "two")) for p in (tmp_path / "two").glob("*/*")}
    assert runs == {
        "paper-exp1/capable",
        "paper-exp1/paper",
        "paper-exp2/capable",
        "paper-exp2/paper",
        "paper-exp2-water/capable",
    }


def test_ctrl_c_on_a_parallel_reproduce_leaves_nothing(tmp_path):
    """Ctrl-C reaches the whole process group (a terminal's): exit 130, the old folder as it
    was, no staged folder, and no worker left running, wherever it lands. (The delays are
    spread over an uninterrupted run's span; nothing here times anything.)"""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "MPLBACKEND": "Agg"}
    command = "import sys; print('up', flush=True); from terracover.cli import main; "
    command += "sys.exit(main())"

    def reproduce(out: Path, delay: float | None) -> tuple[int, str]:
        argv = [sys.executable, "-c", command, "reproduce", "--out", str(out), "--force"]
        proc = subprocess.Popen(
            [*argv, "--steps", "10", "--jobs", "2", "--quiet", "--no-html"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
            cwd=ROOT,
            start_new_session=True,  # its own process group, as a terminal's job is
        )
        assert proc.stdout is not None and proc.stdout.readline() == "up\n"
        try:
            proc.wait(timeout=delay)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=120)
        deadline = time.monotonic() + 10
        while True:  # every process of the group is gone (a worker would still be in it)
            try:
                os.killpg(proc.pid, 0)
            except ProcessLookupError:
                break
            assert time.monotonic() < deadline, "a worker outlived the command"
            time.sleep(0.1)
        return proc.returncode, err

    start = time.monotonic()
    code0, err = reproduce(tmp_path / "probe", None)
    span = time.monotonic() - start
    assert code0 == 0, err
    outcomes = []
    for k, share in enumerate((0.15, 0.45, 0.75)):
        out = tmp_path / f"try{k}" / "results"
        out.mkdir(parents=True)
        (out / "precious.txt").write_text("the previous results\n")
        code, err = reproduce(out, share * span)
        outcomes.append(code)
        if code == 0:  # it finished first: then it is complete
            assert (out / "report.md").is_file() and not (out / "precious.txt").exists()
            continue
        assert code == 130, err
        assert err.strip().endswith("interrupted; no output was written"), err
        assert [p.name for p in out.iterdir()] == ["precious.txt"]
        assert [p.name for p in out.parent.iterdir()] == ["results"]
    assert 130 in outcomes
