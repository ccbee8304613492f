"""A small run with its page, and a real headless Chromium to open it (Playwright)."""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from terracover.cli import main

CHROMIUM = "/usr/bin/chromium"
#: Steps of the test run (paper-exp2); few enough to be quick, enough to move.
STEPS = 40


@pytest.fixture(scope="session")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("viewer") / "run"
    code = main(
        [
            "run",
            "paper-exp2",
            "--out",
            str(out),
            "--steps",
            str(STEPS),
            "--html",
            "--no-figures",
            "--quiet",
            "--trajectory",
            "csv",  # read below as a reader of trajectory.csv would
        ]
    )
    assert code == 0
    return out


@pytest.fixture(scope="session")
def trajectory(run_dir: Path) -> dict[str, np.ndarray]:
    """trajectory.csv as arrays of shape (samples, n)."""
    rows = np.genfromtxt(
        run_dir / "trajectory.csv",
        delimiter=",",
        names=True,
        dtype=None,
        encoding="utf-8",
        missing_values="",
        filling_values=np.nan,
    )
    n = int(rows["robot"].max()) + 1
    out = {k: np.asarray(rows[k]).reshape(-1, n) for k in ("x", "y", "ux", "uy", "h")}
    out["species"] = np.asarray(rows["species"]).reshape(-1, n)
    return out


@pytest.fixture(scope="session")
def browser() -> Iterator[Any]:
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("playwright is not installed (pip install playwright)")
    if shutil.which(CHROMIUM) is None:
        pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)")
    with sync_playwright() as p:
        b = p.chromium.launch(
            executable_path=CHROMIUM,
            headless=True,
            args=["--no-sandbox", "--disable-background-networking"],
        )
        yield b
        b.close()


class Opened:
    """A page opened from a file URL, with what it logged and requested."""

    def __init__(self, browser: Any, path: Path) -> None:
        self.url = path.resolve().as_uri()
        self.errors: list[str] = []
        self.requests: list[str] = []
        self.page = browser.new_page(viewport={"width": 1300, "height": 950})
        self.page.on(
            "console",
            lambda m: m.type in ("error", "warning") and self.errors.append(f"{m.type}: {m.text}"),
        )
        self.page.on("pageerror", lambda e: self.errors.append(f"pageerror: {e}"))
        self.page.on("requestfailed", lambda r: self.errors.append(f"failed: {r.url}"))
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.page.goto(self.url)
        self.page.wait_for_function("() => window.terracover && window.terracover.ready")


@pytest.fixture()
def opened(browser: Any, run_dir: Path) -> Iterator[Opened]:
    o = Opened(browser, run_dir / "view.html")
    yield o
    o.page.close()
