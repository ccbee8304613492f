"""Output folders and files: what is refused, and that a failed write leaves nothing behind."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from terracover.errors import ArgumentError, OutputError
from terracover.io import output
from terracover.io.output import check_target, staged_folder, write_text_atomic


def test_write_text_atomic_into_a_missing_folder_is_an_output_error(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match="cannot write"):
        write_text_atomic(tmp_path / "missing" / "a.txt", "x")
    with pytest.raises(ArgumentError):
        write_text_atomic(tmp_path / "a.txt", b"x")  # type: ignore[arg-type]
    write_text_atomic(str(tmp_path / "a.txt"), "x")
    assert (tmp_path / "a.txt").read_text() == "x"
    assert os.listdir(tmp_path) == ["a.txt"]


def test_targets_of_the_wrong_type_are_argument_errors() -> None:
    with pytest.raises(ArgumentError):
        check_target(3, force=False)  # type: ignore[arg-type]
    with pytest.raises(ArgumentError), staged_folder(None):  # type: ignore[arg-type]
        pass


def test_a_failed_move_keeps_the_previous_results(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "out"
    target.mkdir()
    (target / "old.txt").write_text("previous")
    real = os.replace

    def replace(src: str | Path, dst: str | Path) -> None:
        if Path(src).name.startswith(".out.partial-"):
            raise PermissionError(13, "Permission denied")
        real(src, dst)

    monkeypatch.setattr(output.os, "replace", replace)
    moving = pytest.raises(OutputError, match="cannot move the results into place")
    with moving, staged_folder(target, force=True) as stage:
        (stage / "new.txt").write_text("new")
    assert sorted(os.listdir(tmp_path)) == ["out"]  # no stage and no '.old-' folder left
    assert sorted(os.listdir(target)) == ["old.txt"]


def test_an_error_in_the_block_leaves_the_target_alone(tmp_path: Path) -> None:
    target = tmp_path / "out"
    with pytest.raises(KeyError), staged_folder(target) as stage:
        (stage / "new.txt").write_text("new")
        raise KeyError("the job failed")
    assert os.listdir(tmp_path) == []


@pytest.fixture(params=[0o022, 0o027, 0o077])
def umask(request):
    old = os.umask(request.param)
    try:
        yield request.param
    finally:
        os.umask(old)


def test_folders_and_files_follow_the_umask(tmp_path, umask):
    target = tmp_path / "run"
    with staged_folder(target) as stage:
        (stage / "sub").mkdir()
        write_text_atomic(stage / "a.txt", "a\n")
    assert target.stat().st_mode & 0o777 == 0o777 & ~umask
    assert (target / "sub").stat().st_mode & 0o777 == 0o777 & ~umask
    assert (target / "a.txt").stat().st_mode & 0o777 == 0o666 & ~umask


def test_a_replaced_folder_keeps_its_mode(tmp_path, umask):
    target = tmp_path / "run"
    target.mkdir()
    target.chmod(0o750)
    (target / "old.txt").write_text("old")
    with staged_folder(target, force=True) as stage:
        (stage / "new.txt").write_text("new")
    assert target.stat().st_mode & 0o777 == 0o750
    assert [p.name for p in target.iterdir()] == ["new.txt"]
