"""Every phase of ``run`` and ``reproduce`` shows progress: the drawing and animation too."""

from __future__ import annotations

import io
import re
import sys

import pytest

from terracover.cli import main
from terracover.viz import video_available


class _Terminal(io.StringIO):
    """A stderr that says it is a terminal, as a user's is, and keeps what was written."""

    def isatty(self) -> bool:
        return True


def _bars(text: str) -> dict[str, str]:
    """The last state of each bar, by its label (the text before the colon of its counter)."""
    out = {}
    for piece in re.split(r"[\r\n]", text):
        m = re.match(r"\s*(.+?): +\d+%\|.*\| (\d+/\d+)", piece)
        if m:
            out[m.group(1)] = m.group(2) + (" converged" if "converged" in piece else "")
    return out


def test_run_shows_the_figures_and_every_frame(tmp_path, monkeypatch):
    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    out = tmp_path / "o"
    argv = ["run", "paper-exp2", "--out", str(out), "--steps", "6", "--animation"]
    code = main([*argv, "--animation-format", "gif"])
    text = term.getvalue()
    assert code == 0, text
    assert _bars(text) == {
        "compiled kernels (once per machine)": "1/1",  # ten robots: the quadrature's stage
        "paper-exp2": "6/6",
        "paper-exp2: figures": "3/3",
        "paper-exp2: animation": "7/7",  # 6 steps: 7 samples, one frame each
    }
    assert text.splitlines()[-1].startswith("paper-exp2: 6 steps, not converged")
    assert (out / "animation.gif").is_file() and (out / "final.png").is_file()


def test_reproduce_shows_every_phase_of_every_run(tmp_path, monkeypatch):
    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    out = tmp_path / "r"
    argv = ["reproduce", "--out", str(out), "--steps", "3", "--jobs", "2"]
    code = main([*argv, "--animation-format", "gif", "--no-html"])
    text = term.getvalue()
    assert code == 0, text
    bars = _bars(text)
    runs = [f"{e} {d}" for e in ("paper-exp1", "paper-exp2") for d in ("capable", "paper")]
    for run in [*runs, "paper-exp2-water capable"]:
        assert bars[run] == "3/3"
        assert bars[f"{run}: data"] == "1/1"
        assert bars[f"{run}: figures"] == "3/3"
        assert bars[f"{run}: animation"] == "4/4"
    assert len(bars) == 20
    assert text.rstrip().endswith(f"report: {out / 'report.md'}")


def test_mp4_without_the_video_extra_is_refused_before_the_run(tmp_path, capsys, monkeypatch):
    import importlib

    module = importlib.import_module("terracover.viz.animate")  # not the function animate
    monkeypatch.setattr(module, "video_available", lambda: False)
    argv = ["run", "paper-exp2", "--out", str(tmp_path / "o"), "--animation"]
    assert main([*argv, "--animation-format", "mp4", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "pip install 'terracover[video]'" in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()
    argv = ["reproduce", "--out", str(tmp_path / "r"), "--animation-format", "mp4", "--quiet"]
    assert main(argv) == 2
    assert "pip install 'terracover[video]'" in capsys.readouterr().err


@pytest.mark.skipif(not video_available(), reason="the video extra (imageio-ffmpeg) is absent")
def test_the_video_extra_makes_mp4_the_default(tmp_path):
    out = tmp_path / "o"
    argv = ["run", "paper-exp2", "--out", str(out), "--steps", "3", "--animation", "--quiet"]
    assert main(argv) == 0
    assert (out / "animation.mp4").stat().st_size > 1000 and not (out / "animation.gif").exists()
