"""Running a study: sequentially, on an embedded local Dask cluster, or on a remote one.

The client owns the output folder. It skips runs already stored, hands the others to the
workers a window at a time, and writes each result the moment it arrives (one small file per
run, atomically). So Ctrl-C or a lost worker loses at most the runs in flight, a rerun resumes,
and the table is the same whichever way the runs were executed.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from terracover.errors import OutputError, StudyError
from terracover.study.runner import RunTask, execute_run
from terracover.study.spec import RunSpec, Study
from terracover.study.table import (
    RUNS,
    read_record,
    stored_keys,
    write_bytes_atomic,
    write_record,
    write_table,
)

__all__ = ["StudyOutcome", "dask_client", "prepare_folder", "require_study_extra", "run_study"]

MANIFEST = "study.json"
STUDY_COPY = "study.yaml"

#: Called with each record as it is stored (a hook for progress displays and tests).
OnResult = Callable[[dict[str, Any]], None]


@dataclass(frozen=True)
class StudyOutcome:
    """What a call of :func:`run_study` did.

    Attributes
    ----------
    folder : Path
    total : int
        Runs in the study.
    skipped : int
        Already stored, not run again.
    ran, failed : int
        Runs stored now; ``failed`` of them recorded an error.
    lost : tuple of str
        Keys of runs that did not come back (their worker failed too often); a rerun retries
        them.
    table : Path
    """

    folder: Path
    total: int
    skipped: int
    ran: int
    failed: int
    lost: tuple[str, ...] = field(default=())
    table: Path | None = None

    @property
    def complete(self) -> bool:
        return not self.lost


def prepare_folder(out: str | Path, study: Study) -> Path:
    """Create (or reopen) a study folder and record the study in it.

    Raises
    ------
    OutputError
        ``out`` is a file, or a non-empty folder that is not a study folder.
    """
    folder = Path(out)
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"{folder}: exists and is not a folder")
    if folder.is_dir() and any(folder.iterdir()) and not (folder / MANIFEST).is_file():
        raise OutputError(
            f"{folder}: folder is not empty and holds no study ({MANIFEST}); choose another --out"
        )
    try:
        (folder / RUNS).mkdir(parents=True, exist_ok=True)
        manifest = json.dumps(study.manifest(), indent=2) + "\n"
        write_bytes_atomic(folder / MANIFEST, manifest.encode("utf-8"))
        if study.text:
            write_bytes_atomic(folder / STUDY_COPY, study.text.encode("utf-8"))
    except OSError as exc:
        raise OutputError(f"{folder}: cannot write the study folder: {exc.strerror}") from None
    return folder


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None) -> Iterator[Any]:
    """A Dask client: connected to ``scheduler``, or to a new local cluster that it closes.

    ``scheduler`` is an address (``tcp://host:8786``) or a scheduler file (``*.json``, as
    written by ``dask scheduler --scheduler-file`` or dask-jobqueue). Without one, a local
    cluster of ``workers`` processes (default: one per core) of one thread each is started.

    Raises
    ------
    StudyError
        The scheduler cannot be reached.
    """
    from dask.distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            if scheduler.endswith(".json") and Path(scheduler).is_file():
                client = Client(scheduler_file=scheduler, timeout="20s")
            else:
                client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise StudyError(f"cannot connect to the Dask scheduler {scheduler!r}: {exc}") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = workers if workers is not None else (os.cpu_count() or 1)
    # One single-threaded process per core: runs are CPU-bound Python, the GIL would serialise
    # threads. No dashboard (it needs bokeh), and the HTTP server on any free port (not 8787).
    cluster = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        scheduler_kwargs={"dashboard": False, "dashboard_address": ":0"},
        silence_logs=logging.ERROR,
    )
    try:
        client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


class _Sink:
    """Stores records as they arrive, counts them, drives the progress bar."""

    def __init__(self, folder: Path, todo: int, progress: bool, on_result: OnResult | None):
        self.folder = folder
        self.todo = todo
        self.done = 0
        self.failed = 0
        self.on_result = on_result
        self.bar: Any = None
        if progress:
            from tqdm import tqdm

            self.bar = tqdm(
                total=todo, unit="run", file=sys.stderr, desc="study", postfix=self._postfix()
            )

    def _postfix(self) -> str:
        rem = self.todo - self.done - self.failed
        return f"done {self.done}, failed {self.failed}, remaining {rem}"

    def store(self, record: dict[str, Any], trajectory: bytes | None) -> None:
        write_record(self.folder, record, trajectory)
        if record["status"] == "ok":
            self.done += 1
        else:
            self.failed += 1
        if self.bar is not None:
            self.bar.set_postfix_str(self._postfix(), refresh=False)
            self.bar.update(1)
        if self.on_result is not None:
            self.on_result(record)

    def note(self, message: str) -> None:
        """A line on stderr that does not break the progress bar."""
        if self.bar is not None:
            self.bar.write(message, file=sys.stderr)
        else:
            print(message, file=sys.stderr)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _run_sequential(tasks: list[RunTask], sink: _Sink) -> list[str]:
    for task in tasks:
        sink.store(*execute_run(task))
    return []


def _run_dask(client: Any, tasks: list[RunTask], sink: _Sink) -> list[str]:
    from dask.distributed import as_completed

    pending = iter(tasks)
    live: dict[str, tuple[Any, RunTask]] = {}
    queue = as_completed()

    def refill() -> None:
        # A bounded window, resized to the cluster as it grows or shrinks: the scheduler never
        # holds the whole study, and Ctrl-C has little to cancel.
        window = max(8, 4 * sum(client.nthreads().values()))
        while len(live) < window:
            task = next(pending, None)
            if task is None:
                return
            key = f"terracover-run-{task.spec.key}"
            fut = client.submit(execute_run, task, key=key, pure=False)
            live[key] = (fut, task)
            queue.add(fut)

    lost: list[str] = []
    try:
        refill()
        for fut in queue:
            _, task = live.pop(fut.key)
            if fut.status == "finished":
                sink.store(*fut.result())
            else:  # e.g. KilledWorker: not the run's fault, so not recorded; a rerun retries it
                lost.append(task.spec.key)
                sink.note(f"terracover: run {task.spec.key} lost: {fut.exception()!r}")
            fut.release()
            refill()
    finally:
        if live:  # interrupted: the runs in flight are dropped, the stored ones stay
            client.cancel([f for f, _ in live.values()])
    return lost


def require_study_extra(*, dask: bool = True) -> None:
    """Refuse, before anything is written, when a package of the study extra is missing.

    Parameters
    ----------
    dask : bool
        Whether Dask is needed too (not for sequential runs, ``workers=0``); pyarrow always is,
        for the results table.

    Raises
    ------
    StudyError
        A missing package, with the command that installs it.
    """
    from importlib.util import find_spec

    needed = ("pyarrow", "dask", "distributed") if dask else ("pyarrow",)
    missing = [name for name in needed if find_spec(name) is None]
    if missing:
        raise StudyError(
            f"studies need the study extra ({', '.join(missing)} not installed): "
            "install terracover[study], e.g. pip install 'terracover[study]'"
        )


def run_study(
    study: Study,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    client: Any = None,
    retry_failed: bool = False,
    progress: bool = False,
    on_result: OnResult | None = None,
) -> StudyOutcome:
    """Run every run of ``study`` not yet stored in ``out``, then build ``results.parquet``.

    Parameters
    ----------
    study : Study
    out : path
        The study folder; created if needed, resumed if it holds this (or an earlier) study.
    workers : int, optional
        ``0``: run sequentially in this process (no Dask). Otherwise the size of the embedded
        local cluster (default: one worker per core). Ignored with ``scheduler`` or ``client``.
    scheduler : str, optional
        Address or scheduler file of a running Dask cluster to use.
    client : dask.distributed.Client, optional
        An existing client (e.g. of a dask-jobqueue or dask-kubernetes cluster); not closed.
    retry_failed : bool
        Also rerun the runs stored with an error.
    progress : bool
        Show a progress bar (runs done, failed, remaining) on stderr.
    on_result : callable, optional
        Called with each record once it is stored.

    Raises
    ------
    OutputError, StudyError
        ``StudyError`` also when the study extra (``pip install terracover[study]``) is
        missing; then nothing is written.
    """
    require_study_extra(dask=not (scheduler is None and workers == 0 and client is None))
    folder = prepare_folder(out, study)
    runs = study.runs()
    stored = stored_keys(folder)
    if retry_failed:
        stored = {k for k in stored if (read_record(folder, k) or {}).get("status") == "ok"}
    todo: list[RunSpec] = [r for r in runs if r.key not in stored]
    base_data, base_hash = study.base_data, study.base_hash
    tasks = [
        RunTask(r, base_hash, base_data, study.species, study.trajectories, study.base_source)
        for r in todo
    ]
    sink = _Sink(folder, len(tasks), progress, on_result)
    lost: list[str] = []
    try:
        if not tasks:
            pass
        elif scheduler is None and workers == 0 and client is None:
            lost = _run_sequential(tasks, sink)
        else:
            try:
                if client is not None:
                    lost = _run_dask(client, tasks, sink)
                else:
                    with dask_client(scheduler, workers) as c:
                        lost = _run_dask(c, tasks, sink)
            except OutputError:
                raise
            except OSError as exc:  # distributed's CommClosedError & co: the scheduler is gone
                raise StudyError(
                    f"lost the Dask scheduler ({exc}); the {sink.done + sink.failed} runs "
                    f"finished so far are stored in {folder}; rerun to resume"
                ) from None
    finally:
        sink.close()
    table = write_table(study, folder, runs)
    return StudyOutcome(
        folder=folder,
        total=len(runs),
        skipped=len(runs) - len(tasks),
        ran=sink.done + sink.failed,
        failed=sink.failed,
        lost=tuple(lost),
        table=table,
    )
