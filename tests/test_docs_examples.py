"""Every example error in the docs is the output of a command run here, not typed by hand.

Each case writes the files a reader would have (the docs' own example, with one edit), runs the
command in their folder, and requires its stderr line to appear verbatim in the docs. When the
messages change, this fails until the docs show the new line.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from terracover.cli import main

ROOT = Path(__file__).resolve().parents[1]


def block(doc: str, index: int = 0) -> str:
    """The ``index``-th ```yaml block of ``docs/<doc>``."""
    text = (ROOT / "docs" / doc).read_text("utf-8")
    return text.split("```yaml\n")[index + 1].split("```", 1)[0]


def edited(doc: str, old: str, new: str) -> str:
    text = block(doc)
    assert old in text, f"{doc}'s example no longer has {old!r}"
    return text.replace(old, new, 1)


Files = Callable[[], dict[str, str]]

CASES: list[tuple[str, str, Files, list[str]]] = [
    (
        "wrong-terrain",
        "scenarios.md",
        lambda: {
            "my.yaml": edited(
                "scenarios.md",
                "{species: rabbit, position: [1.3, 0.4]}",
                "{species: rabbit, position: [1.3, 0.7]}",
            )
        },
        ["check", "my.yaml"],
    ),
    (
        "unknown-key",
        "scenarios.md",
        lambda: {"my.yaml": edited("scenarios.md", "  speed_limit: 0.2", "  speed_limt: 0.2")},
        ["check", "my.yaml"],
    ),
    (
        "team-csv",
        "scenarios.md",
        lambda: {
            "my.yaml": block("scenarios.md"),
            "team.csv": "species,x,y\nrabbit,-1.2,-0.5\nturtle,abc,0.0\n",
        },
        ["check", "my.yaml", "--team", "team.csv"],
    ),
    (
        "study-choice",
        "studies.md",
        lambda: {
            "exp.yaml": edited(
                "studies.md", "partition: [capable, paper]", "partition: [capable, papper]"
            )
        },
        ["study", "exp.yaml", "--out", "out"],
    ),
    (
        "study-schedule",
        "studies.md",
        lambda: {
            "exp.yaml": block("studies.md", 1).replace(
                "{time: 5.0, fail: 8}]", "{time: 5.0, fail: 80}]", 1
            )
        },
        ["study", "exp.yaml", "--out", "out"],
    ),
]


@pytest.mark.parametrize(
    ("doc", "files", "argv"), [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_the_example_error_is_what_the_command_prints(
    doc: str,
    files: Files,
    argv: list[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    if argv[0] == "study":
        pytest.importorskip("pyarrow", reason="the study extra is not installed")
    for name, text in files().items():
        (tmp_path / name).write_text(text, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1
    docs = (ROOT / "docs" / doc).read_text("utf-8")
    assert err.rstrip("\n") in docs.splitlines() or f"    {err.rstrip()}" in docs.splitlines(), (
        f"docs/{doc} should show the line the command prints:\n{err}"
    )


def test_the_robotarium_export_example_prints_what_the_docs_show(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """docs/robotarium.md's first console example, run as written."""
    text = (ROOT / "docs" / "robotarium.md").read_text("utf-8")
    console = text.split("```console\n", 1)[1].split("```", 1)[0]
    command = console.splitlines()[0].removeprefix("$ terracover ").split()
    monkeypatch.chdir(tmp_path)
    assert main(command) == 0
    printed = capsys.readouterr()
    line = (printed.out + printed.err).strip().splitlines()[-1]
    assert line in console.splitlines(), line
    assert (tmp_path / "main.py").is_file()
