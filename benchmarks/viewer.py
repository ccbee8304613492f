"""The viewer page's size and opening time: ``python -m benchmarks.viewer``.

For each team size, a run of ``paper-exp2`` with a random team (half rabbits, half turtles,
seed 0; see :func:`benchmarks.step.random_team`) is simulated, its page written, and the page
opened in headless Chromium (Playwright, ``/usr/bin/chromium``) from a file URL, ``--opens``
times: the time from navigation start until the page has drawn its first frame and made its
charts (``window.terracover.readyMs``), and the wall time of ``goto`` plus that wait.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.step import random_team
from terracover.scenario.load import load_scenario
from terracover.scenario.model import RobotSpec
from terracover.simulate import simulate
from terracover.viewer import page_data, render_page

CHROMIUM = "/usr/bin/chromium"


def make_page(robots: int, steps: int, seed: int, folder: Path) -> dict[str, Any]:
    base = load_scenario("paper-exp2")
    species, positions = random_team(base.world, robots, np.random.default_rng(seed))
    team = [
        RobotSpec(s, (float(x), float(y))) for s, (x, y) in zip(species, positions, strict=True)
    ]
    scenario = base.with_team(team)
    start = time.perf_counter()
    result = simulate(scenario, steps=steps, tolerance=0.0)
    sim = time.perf_counter() - start
    start = time.perf_counter()
    data = page_data(result, f"paper-exp2, {robots} robots")
    made = time.perf_counter() - start
    page = folder / f"view-{robots}-{steps}.html"
    page.write_text(render_page(data), encoding="utf-8")
    return {
        "robots": robots,
        "steps": result.steps,
        "simulate_s": round(sim, 2),
        "page_data_s": round(made, 2),
        "page_mb": round(page.stat().st_size / 1e6, 3),
        "frames_kept": len(data["frames"]["step"]),
        "frame_stride": data["frames"]["stride"],
        "cell_frames": len(data["cells"]["frames"]),
        "path": str(page),
    }


def open_times(page: Path, opens: int) -> tuple[list[float], list[float]]:
    from playwright.sync_api import sync_playwright

    ready, wall = [], []
    with sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=CHROMIUM,
            headless=True,
            args=["--no-sandbox", "--disable-background-networking"],
        )
        for _ in range(opens):
            tab = browser.new_page(viewport={"width": 1300, "height": 950})
            start = time.perf_counter()
            tab.goto(page.resolve().as_uri())
            tab.wait_for_function("() => window.terracover && window.terracover.ready")
            wall.append(time.perf_counter() - start)
            ready.append(tab.evaluate("window.terracover.readyMs") / 1000)
            tab.close()
        browser.close()
    return ready, wall


def main(argv: Sequence[str] | None = None) -> list[dict[str, Any]]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, nargs="+", default=[20, 1000])
    parser.add_argument(
        "--steps",
        type=int,
        nargs="+",
        default=[1000, 200],
        help="steps per team size (one value for all, or one each)",
    )
    parser.add_argument("--opens", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--keep", help="folder to keep the pages in")
    parser.add_argument("--json", help="write the rows here")
    args = parser.parse_args(argv)
    steps = args.steps * len(args.robots) if len(args.steps) == 1 else args.steps
    folder = Path(args.keep or tempfile.mkdtemp(prefix="terracover-viewer-bench-"))
    folder.mkdir(parents=True, exist_ok=True)
    rows = []
    for n, s in zip(args.robots, steps, strict=True):
        row = make_page(n, s, args.seed, folder)
        if args.opens:
            ready, wall = open_times(Path(row["path"]), args.opens)
            row["open_ready_s"] = round(statistics.median(ready), 3)
            row["open_wall_s"] = round(statistics.median(wall), 3)
            row["open_wall_max_s"] = round(max(wall), 3)
        rows.append(row)
        print(json.dumps(row), flush=True)
    print()
    print(
        "| robots | steps | page (MB) | frames kept (stride) | cell frames | page data (s) "
        "| ready (s, median) | open wall (s, median / max) |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['robots']} | {r['steps']} | {r['page_mb']} | {r['frames_kept']} "
            f"({r['frame_stride']}) | {r['cell_frames']} | {r['page_data_s']} | "
            f"{r.get('open_ready_s', '-')} | {r.get('open_wall_s', '-')} / "
            f"{r.get('open_wall_max_s', '-')} |"
        )
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2) + "\n")
    return rows


if __name__ == "__main__":
    main(sys.argv[1:])
