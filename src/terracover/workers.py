"""A few jobs in worker processes, their progress shown by the parent, and none left running.

:func:`run_in_processes` runs ``job(task, progress)`` for each task in ``workers`` processes and
returns the results in the tasks' order. The workers' progress (the :data:`Progress` protocol of
:mod:`terracover.jobs`) is relayed to the parent's own ``progress``, so bars are drawn by one
process. Each worker has its own pipe to the parent, and the parent waits on the pipes and on
the workers' ends together: a worker that dies is noticed at once, never waited for.

Whatever ends the parent's wait early (a job's error, a worker's death, Ctrl-C) terminates every
worker and waits until they are gone before the exception goes on: a caller that then removes
the workers' output (a staged folder) finds no worker still writing into it. Workers ignore
SIGINT (a terminal's Ctrl-C reaches the whole process group; the parent alone decides); a
forked one (the default on Linux) from its first instruction on.
"""

from __future__ import annotations

import contextlib
import importlib
import multiprocessing as mp
import signal
import sys
import threading
import traceback
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from multiprocessing.connection import Connection, wait
from typing import Any, Protocol, TypeVar

__all__ = ["Progress", "Update", "run_in_processes"]

T = TypeVar("T")
R = TypeVar("R")
#: Called with (done, total) as a piece of work goes on; ``total`` may come down from the one
#: announced when the work ends early (a run that converges).
Update = Callable[[int, int], None]


class Progress(Protocol):
    """A progress factory: ``progress(label, total, unit)`` is called as a piece of work starts
    and returns its :data:`Update` callback (or None: nobody is watching)."""

    def __call__(self, label: str, total: int, unit: str = "step") -> Update | None: ...


def no_progress(label: str, total: int, unit: str = "step") -> Update | None:
    """The :class:`Progress` that shows nothing."""
    return None


def run_in_processes(
    job: Callable[[T, Progress], R],
    tasks: Sequence[T],
    *,
    workers: int,
    progress: Progress = no_progress,
    start_method: str | None = None,
) -> list[R]:
    """``[job(t, progress) for t in tasks]``, in ``workers`` processes (each takes the next task
    when it is free, in the tasks' order).

    ``job`` must be a module's function (the workers import it by name), the tasks and results
    picklable. ``start_method`` is multiprocessing's; by default ``fork`` on Linux when this
    process runs no other thread (nothing to import again; a fork is safe with one thread), and
    ``spawn`` otherwise.

    Raises
    ------
    Exception
        The first error of a job, as the job raised it (the other workers are ended).
    RuntimeError
        A worker ended without a result (killed, or a crash of the interpreter).
    """
    ctx: Any = mp.get_context(start_method or _start_method())
    name = f"{job.__module__}:{job.__qualname__}"  # imported by the worker, SIGINT ignored
    count = max(1, min(workers, len(tasks)))
    procs: list[Any] = []
    conns: list[Connection] = []
    results: dict[int, R] = {}
    try:
        for _ in range(count):
            parent, child = ctx.Pipe()
            proc = ctx.Process(target=_worker, args=(child, name), daemon=True)
            with _sigint_blocked():
                proc.start()
            child.close()
            procs.append(proc)
            conns.append(parent)
        relay = _Relay(progress)
        todo = iter(enumerate(tasks))
        busy: dict[int, int] = {}  # worker -> task
        for w in range(count):
            _give(w, todo, conns, busy)
        while busy:
            waiting = [conns[w] for w in busy] + [procs[w].sentinel for w in busy]
            for ready in wait(waiting):
                w = next((i for i in busy if ready in (conns[i], procs[i].sentinel)), -1)
                if w < 0:  # the end of a worker whose result came in this same wait
                    continue
                message = _receive(conns[w])
                if message is None:  # the worker's end, with nothing more to read
                    procs[w].join(timeout=5)  # its pipe closes a moment before it is gone
                    raise RuntimeError(
                        f"a worker process ended without finishing its job "
                        f"(exit code {procs[w].exitcode})"
                    )
                kind, *rest = message
                if kind == "done":
                    results[rest[0]] = rest[1]
                    del busy[w]
                    _give(w, todo, conns, busy)
                elif kind == "error":
                    raise rest[1]
                else:
                    relay(kind, rest)
        for conn in conns:
            with contextlib.suppress(OSError):  # a worker that died idle has no pipe left
                conn.send(None)  # no more tasks: the workers return
        for proc in procs:
            proc.join()
    finally:
        for proc in procs:
            if proc.is_alive():
                proc.terminate()
        for proc in procs:
            proc.join()
        for conn in conns:
            conn.close()
    return [results[i] for i in range(len(tasks))]


def _start_method() -> str:
    if (
        sys.platform.startswith("linux")
        and "fork" in mp.get_all_start_methods()
        and threading.active_count() == 1
    ):
        return "fork"
    return "spawn"


@contextmanager
def _sigint_blocked() -> Iterator[None]:
    """Block SIGINT while a worker starts: a forked worker inherits the mask, and ignores SIGINT
    before it unblocks it; here, one that arrives meanwhile is raised when the block ends.

    (A spawned interpreter inherits no mask: it ignores SIGINT from its first statement of
    ours on, and imports the job only then, so the moment a Ctrl-C could still interrupt it
    is its own start.)"""
    if threading.current_thread() is not threading.main_thread() or not hasattr(
        signal, "pthread_sigmask"
    ):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _give(
    w: int, todo: Iterator[tuple[int, Any]], conns: list[Connection], busy: dict[int, int]
) -> None:
    item = next(todo, None)
    if item is not None:
        conns[w].send(item)
        busy[w] = item[0]


def _receive(conn: Connection) -> tuple[Any, ...] | None:
    """The next message of a worker, or None if its pipe is closed (it ended)."""
    try:
        if not conn.poll():
            return None  # woken by the worker's end, not by a message
        message: tuple[Any, ...] = conn.recv()
    except (EOFError, OSError):
        return None
    return message


class _Relay:
    """The parent's end of the workers' progress: their bars opened and moved here."""

    def __init__(self, progress: Progress) -> None:
        self.progress = progress
        self.updates: dict[Any, Update | None] = {}

    def __call__(self, kind: str, rest: list[Any]) -> None:
        if kind == "open":
            key, label, total, unit = rest
            self.updates[key] = self.progress(label, total, unit)
        elif kind == "update":
            key, done, total = rest
            update = self.updates.get(key)
            if update is not None:
                update(done, total)


class _PipeProgress:
    """A worker's :class:`Progress`: every call becomes a message to the parent."""

    def __init__(self, conn: Connection, task: int) -> None:
        self.conn, self.task, self.opened = conn, task, 0

    def __call__(self, label: str, total: int, unit: str = "step") -> Update:
        key = (self.task, self.opened)
        self.opened += 1
        self.conn.send(("open", key, label, total, unit))

        def update(done: int, total: int) -> None:
            self.conn.send(("update", key, done, total))

        return update


def _worker(conn: Connection, name: str) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    module, qualname = name.split(":")
    job: Any = importlib.import_module(module)
    for part in qualname.split("."):
        job = getattr(job, part)
    while True:
        item = conn.recv()
        if item is None:
            return
        index, task = item
        try:
            result = job(task, _PipeProgress(conn, index))
        except Exception as exc:
            conn.send(("error", index, _sendable(exc)))
            return
        conn.send(("done", index, result))


def _sendable(exc: Exception) -> Exception:
    """``exc`` if it survives pickling, else a RuntimeError with its text and traceback."""
    import pickle

    try:
        pickle.loads(pickle.dumps(exc))
    except Exception:
        text = "".join(traceback.format_exception(exc))
        return RuntimeError(f"{type(exc).__name__}: {exc}\n{text}")
    return exc
