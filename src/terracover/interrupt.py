"""Ctrl-C that is never lost: a sticky interrupt flag, and a commit point that honours it.

The command line calls :func:`install` first thing, before any slow import. From then on the
first SIGINT raises :class:`KeyboardInterrupt` as usual *and* is remembered: if some library
swallows the exception (a broad ``except`` around an import, a callback, a thread), the job still
stops at :func:`commit`, the one point where results replace what was there, so an interrupted
run never exits 0 and never replaces a previous output folder. Later SIGINTs only set the flag,
so that the cleanup of the first one is not cut short.

Without :func:`install` (the library used from Python), nothing here changes any behaviour.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

__all__ = ["commit", "committed", "held", "install", "interrupted", "uninstall"]

_state = {"installed": False, "interrupted": False, "committed": False}
_previous: list[object] = []


def _on_sigint(signum: int, frame: FrameType | None) -> None:
    first = not _state["interrupted"]
    _state["interrupted"] = True
    if first and not _state["committed"]:
        raise KeyboardInterrupt


def install() -> None:
    """Take over SIGINT (main thread only): remember it, and raise KeyboardInterrupt once."""
    if threading.current_thread() is not threading.main_thread():
        return
    _state.update(interrupted=False, committed=False)
    _previous[:] = [signal.signal(signal.SIGINT, _on_sigint)]
    _state["installed"] = True


def uninstall() -> None:
    """Give SIGINT back to the handler :func:`install` replaced (a no-op if none)."""
    if _state["installed"] and _previous:
        signal.signal(signal.SIGINT, _previous.pop())  # type: ignore[arg-type]
    _state["installed"] = False


def interrupted() -> bool:
    """Whether a SIGINT arrived since :func:`install`."""
    return bool(_state["interrupted"])


def committed() -> bool:
    """Whether a :func:`commit` block has run since :func:`install`."""
    return bool(_state["committed"])


@contextmanager
def held() -> Iterator[None]:
    """Hold SIGINT while the block runs; one that arrived meanwhile is raised after it.

    For the few statements that must not be cut in two, e.g. creating a temporary folder and
    recording its name for the cleanup: the KeyboardInterrupt then comes after the name is
    known, never between. Without :func:`install`, a no-op.
    """
    if not _state["installed"] or threading.current_thread() is not threading.main_thread():
        yield
        return
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


@contextmanager
def commit() -> Iterator[None]:
    """The block that makes a job's results final; raises KeyboardInterrupt if interrupted.

    SIGINT is held while the block runs. If one arrived before (even one a library swallowed),
    the block does not run. Once it has run the job is done: a SIGINT held during it, or any
    later one, is ignored, so the exit code says what happened to the results (0: in place;
    130: the previous ones untouched).
    """
    if not _state["installed"]:
        yield
        return
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        if _state["interrupted"]:
            raise KeyboardInterrupt
        yield
        _state["committed"] = True
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a held SIGINT is discarded
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
