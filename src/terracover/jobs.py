"""The command line's jobs as functions: run one scenario, reproduce the paper. Writes files."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from terracover.io.output import staged_folder
from terracover.io.results import summary_data, write_results
from terracover.metrics import RunSummary
from terracover.scenario.load import load_scenario
from terracover.simulate import Result, simulate

__all__ = ["PAPER_SCENARIOS", "reproduce", "write_run"]

PAPER_SCENARIOS = ("paper-exp1", "paper-exp2")
Progress = Callable[[str, int], Callable[[int, int], None] | None]


def _no_progress(label: str, total: int) -> None:
    return None


def write_run(
    result: Result,
    folder: Path,
    scenario: str,
    *,
    figures: bool = True,
    animation: bool = False,
) -> RunSummary:
    """Data files, and optionally figures and a GIF, of one run into an existing folder."""
    summary = write_results(result, folder, scenario)
    if figures:
        from terracover.viz import save_figures

        save_figures(result, folder)
    if animation:
        from terracover.viz import animate

        animate(result, folder / "animation.gif")
    return summary


def reproduce(
    out: Path,
    *,
    force: bool = False,
    steps: int | None = None,
    figures: bool = True,
    animation: bool = True,
    progress: Progress = _no_progress,
) -> Path:
    """Both paper experiments under both cell definitions, side by side in ``report.md``.

    Writes ``out/<experiment>/<definition>/`` with each run's data and figures, and
    ``out/report.md`` and ``out/report.json``. Everything appears at once, when all runs are done.
    """
    rows = []
    with staged_folder(out, force=force) as stage:
        for name in PAPER_SCENARIOS:
            scenario = load_scenario(name)
            for definition in ("capable", "paper"):
                total = steps if steps is not None else scenario.simulation.steps
                start = time.perf_counter()
                result = simulate(
                    scenario,
                    progress=progress(f"{name} {definition}", total),
                    partition=definition,
                    **({} if steps is None else {"steps": steps}),
                )
                wall = time.perf_counter() - start
                folder = stage / name / definition
                folder.mkdir(parents=True)
                write_run(result, folder, name, figures=figures, animation=animation)
                data = summary_data(result, name)
                data["wall_time_s"] = round(wall, 3)
                rows.append(data)
        (stage / "report.json").write_text(json.dumps(rows, indent=2) + "\n")
        (stage / "report.md").write_text(report_markdown(rows, figures))
    return out


def report_markdown(rows: list[dict[str, Any]], figures: bool) -> str:
    """The side-by-side report of :func:`reproduce`."""
    lines = [
        "# terracover: the paper's two experiments",
        "",
        "Each experiment is run with the robots driven by each cell definition (`capable`, the",
        "default, and `paper`, the paper's literal V_i); both costs are recorded at every sample.",
        "Uncovered mass is the density mass of the robots' accessible domains that no cell holds.",
        "",
        "| experiment | driven by | steps | converged | final H (capable) | final H (paper) "
        "| uncovered mass (paper cells) | every rabbit stayed on ground | min barrier (rabbits) "
        "| filter interventions | fallbacks |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        rabbits = [x for x in r["robots"] if x["species"] == "rabbit"]
        min_h = min(
            (x["min_barrier"] for x in rabbits if x["min_barrier"] is not None), default=None
        )
        cost = r["final_cost"]
        cells = [
            r["scenario"],
            r["partition"],
            str(r["steps"]),
            "yes" if r["converged"] else "no",
            f"{cost.get('capable', float('nan')):.6f}",
            f"{cost.get('paper', float('nan')):.6f}",
            f"{r['final_unassigned_mass'].get('paper', float('nan')):.4f}",
            "yes" if all(x["stayed"] for x in rabbits) else "NO",
            "n/a" if min_h is None else f"{min_h:.4f}",
            str(r["filter"]["interventions"]),
            str(r["filter"]["fallbacks"]),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    if figures:
        lines += ["", "## Figures", ""]
        for r in rows:
            base = f"{r['scenario']}/{r['partition']}"
            lines += [
                f"### {r['scenario']}, driven by `{r['partition']}`",
                "",
                "| initial | final | cost |",
                "|---|---|---|",
                f"| ![]({base}/initial.png) | ![]({base}/final.png) | ![]({base}/cost.png) |",
                "",
            ]
    lines += [
        "",
        "Columns: H is the mobility-constrained locational cost (paper eq. 1) at the last sample",
        "under each cell definition; the barrier is each rabbit's smallest terrain or wall barrier",
        "value over the run (it must stay >= 0).",
        "",
    ]
    return "\n".join(lines)
