"""Studies on Dask: the same table as sequentially, and no run lost when a worker dies."""

from __future__ import annotations

import logging
import os
import signal

import pytest
from study_helpers import records, table_without_wall_time

from terracover.study import run_study

pytest.importorskip("pyarrow")
distributed = pytest.importorskip("distributed")
dask = pytest.importorskip("dask")
psutil = pytest.importorskip("psutil")


def _children() -> list:
    # multiprocessing's resource tracker is one per interpreter, started on first use and
    # kept until exit: it is not a worker left behind.
    out = []
    for p in psutil.Process().children(recursive=True):
        try:
            if p.is_running() and "resource_tracker" not in " ".join(p.cmdline()):
                out.append(p)
        except psutil.NoSuchProcess:
            pass
    return out


@pytest.fixture
def no_stray_processes():
    """Fail a test that leaves worker processes behind.

    The grace period bounds a hang, it is not a speed limit: it returns as soon as the workers
    have gone, and is long enough for a loaded machine.
    """
    before = {p.pid for p in _children()}
    yield
    stray = [p for p in _children() if p.pid not in before]
    _gone, stray = psutil.wait_procs(stray, timeout=120)
    names = [(p.pid, " ".join(p.cmdline()[:3])) for p in stray if p.is_running()]
    assert not names, f"processes left behind: {names}"


@pytest.fixture
def cluster(no_stray_processes, request):
    """A local cluster of 2 single-threaded worker processes, always closed.

    ``@pytest.mark.parametrize("cluster", [n], indirect=True)`` sets the scheduler's allowed
    failures (how many dying workers a run survives; Dask's default is 3).
    """
    allowed = getattr(request, "param", 3)
    with (
        dask.config.set({"distributed.scheduler.allowed-failures": allowed}),
        distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            scheduler_kwargs={"dashboard": False, "dashboard_address": ":0"},
            silence_logs=logging.CRITICAL,
        ) as c,
        distributed.Client(c) as client,
    ):
        yield client


def test_local_cluster_gives_the_same_table_as_sequential(
    tiny, sequential, tmp_path, no_stray_processes
):
    out = tmp_path / "dask"
    outcome = run_study(tiny, out, workers=2)  # the embedded cluster, as the CLI starts it
    assert outcome.complete and (outcome.ran, outcome.failed) == (12, 0)
    assert table_without_wall_time(out).equals(table_without_wall_time(sequential))
    assert records(out) == records(sequential)


def test_killing_a_worker_mid_study_loses_and_duplicates_nothing(
    tiny, sequential, tmp_path, cluster
):
    pids = cluster.run(os.getpid)
    assert len(pids) == 2
    address, victim = next(iter(pids.items()))
    seen: list[str] = []
    in_flight: list[int] = []

    def kill_once(record):
        seen.append(record["key"])
        if len(seen) == 1:  # the other runs are queued or running on both workers
            in_flight.append(len(cluster.processing()[address]))
            os.kill(victim, signal.SIGKILL)

    out = tmp_path / "killed"
    outcome = run_study(tiny, out, client=cluster, on_result=kill_once)
    assert not psutil.pid_exists(victim) or psutil.Process(victim).status() == "zombie"
    assert in_flight[0] >= 1  # the kill did take runs with it
    assert outcome.complete and outcome.ran == 12
    assert sorted(seen) == sorted({r.key for r in tiny.runs()})  # each run stored exactly once
    assert len(list((out / "runs").glob("*.json"))) == 12
    assert table_without_wall_time(out).equals(table_without_wall_time(sequential))
    # The client is still usable, and a rerun on it runs nothing.
    assert run_study(tiny, out, client=cluster).ran == 0


def test_connecting_to_a_running_scheduler(tiny, sequential, tmp_path, cluster):
    out = tmp_path / "remote"
    outcome = run_study(tiny, out, scheduler=cluster.scheduler.address)
    assert outcome.complete and outcome.ran == 12
    assert table_without_wall_time(out).equals(table_without_wall_time(sequential))
    assert cluster.status == "running"  # our client closed, the cluster's own untouched


@pytest.mark.parametrize("cluster", [0], indirect=True)
def test_runs_lost_with_their_worker_are_reported_and_a_rerun_finishes_them(
    tiny, sequential, tmp_path, cluster
):
    address, victim = next(iter(cluster.run(os.getpid).items()))
    in_flight: list[int] = []

    def kill_once(record):
        if not in_flight:
            in_flight.append(len(cluster.processing()[address]))
            os.kill(victim, signal.SIGKILL)

    out = tmp_path / "lost"
    first = run_study(tiny, out, client=cluster, on_result=kill_once)
    assert in_flight[0] >= 1
    assert not first.complete and 1 <= len(first.lost) <= in_flight[0]
    assert first.ran == 12 - len(first.lost)
    assert set(first.lost).isdisjoint(records(out))  # lost runs are not stored as results
    second = run_study(tiny, out, client=cluster)
    assert second.complete and second.ran == len(first.lost)
    assert table_without_wall_time(out).equals(table_without_wall_time(sequential))
