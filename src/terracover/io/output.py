"""Writing output folders so that nothing is half-written and nothing is lost.

Everything goes into a hidden temporary folder beside the target; only when the job succeeds is
it moved into place (an atomic rename on one file system). An existing non-empty folder is
refused unless ``force``; with ``force`` it is replaced only after the new one is complete, so
Ctrl-C or an error at any point leaves the previous results as they were.

Folders and files get the permissions of the user's umask, as any other tool's output does
(``tempfile``'s 0700 and 0600 would hide results from the group on a shared disk); a replaced
folder keeps the mode it had.
"""

from __future__ import annotations

import os
import shutil
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from terracover.errors import ArgumentError, OutputError
from terracover.interrupt import commit, held

__all__ = ["check_target", "staged_folder", "write_text_atomic"]


def _unique_sibling(parent: Path, prefix: str) -> Path:
    """A new empty folder in ``parent``, made with the umask's permissions (unlike mkdtemp)."""
    for _ in range(100):
        path = parent / f"{prefix}{uuid.uuid4().hex[:12]}"
        try:
            path.mkdir(0o777)
        except FileExistsError:
            continue
        return path
    raise FileExistsError(f"no free temporary name {prefix}* in {parent}")  # pragma: no cover


def _path(target: object) -> Path:
    if not isinstance(target, str | Path):
        raise ArgumentError(f"an output folder must be a str or Path, got {target!r}")
    return Path(target)


def check_target(target: str | Path, force: bool) -> None:
    """Refuse a target that is a file, or a non-empty folder without ``force``.

    Raises
    ------
    OutputError
        As said, or the target cannot be inspected.
    ArgumentError
        ``target`` not a str or Path.
    """
    target = _path(target)
    try:
        _check_target(target, force)
    except OutputError:
        raise
    except OSError as exc:
        raise OutputError(f"{target}: cannot inspect: {exc.strerror or exc}") from None


def _check_target(target: Path, force: bool) -> None:
    if target.exists() and not target.is_dir():
        raise OutputError(f"{target}: exists and is not a folder")
    if target.is_dir() and any(target.iterdir()) and not force:
        raise OutputError(
            f"{target}: folder exists and is not empty; choose another --out or add --force"
        )


@contextmanager
def staged_folder(target: str | Path, *, force: bool = False) -> Iterator[Path]:
    """Yield a temporary folder that becomes ``target`` when the block ends without error.

    Raises
    ------
    OutputError
        ``target`` is a file, or a non-empty folder and ``force`` is false, or it cannot be
        written; if the finished folder cannot be moved into place, the previous one is kept.
    ArgumentError
        ``target`` not a str or Path.
    """
    target = _path(target)
    check_target(target, force)
    parent = target.resolve().parent
    stage: Path | None = None
    moving = False
    try:
        # One try from the stage's creation to its move, and the creation held from SIGINT:
        # an interrupt at any point finds the stage's name known, and removes the stage.
        with held():
            try:
                parent.mkdir(parents=True, exist_ok=True)
                stage = _unique_sibling(parent, f".{target.name}.partial-")
                if target.is_dir():  # a replaced folder keeps its mode
                    stage.chmod(target.stat().st_mode & 0o7777)
            except OSError as exc:
                raise OutputError(
                    f"{target}: cannot create output folder: {exc.strerror}"
                ) from None
        yield stage
        moving = True
        with commit():  # an interrupt, even one a library swallowed, stops the job here
            _move_into_place(stage, target, parent)
    except BaseException as exc:
        if stage is not None:
            shutil.rmtree(stage, ignore_errors=True)
        if moving and isinstance(exc, OSError) and not isinstance(exc, OutputError):
            raise OutputError(
                f"{target}: cannot move the results into place: {exc.strerror or exc}"
            ) from None
        raise


def _move_into_place(stage: Path, target: Path, parent: Path) -> None:
    """Replace ``target`` by ``stage``; if that fails, the previous ``target`` is put back."""
    old = None
    if target.exists():
        old = _unique_sibling(parent, f".{target.name}.old-")
        os.replace(target, old / "previous")
    try:
        os.replace(stage, target)
    except BaseException:
        if old is not None:
            os.replace(old / "previous", target)
            shutil.rmtree(old, ignore_errors=True)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write a file through a temporary sibling and a rename.

    Raises
    ------
    OutputError
        The file cannot be written (nothing is left behind then).
    ArgumentError
        ``path`` not a str or Path, or ``text`` not a string.
    """
    path = _path(path)
    if not isinstance(text, str):
        raise ArgumentError(f"text must be a string, got {type(text).__name__}")
    tmp = str(path.with_name(f".{path.name}.{os.getpid()}-{uuid.uuid4().hex[:12]}.tmp"))
    try:  # mode 0666 less the umask, as any other tool's files (mkstemp's would be 0600)
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    except OSError as exc:
        raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None
        raise
