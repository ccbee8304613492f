"""``study-report``: the metrics' distributions against each varied parameter, and report.md.

It reads only the study folder (``results.parquet`` and ``study.json``), so a report can be
redrawn anywhere from a copied folder. matplotlib and pyarrow are imported when it runs.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from terracover.errors import OutputError, StudyError
from terracover.study.spec import METRICS
from terracover.study.table import TABLE, atomic_target, write_bytes_atomic

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["load_results", "write_report"]

#: Distinct numeric values beyond which a parameter is drawn as a scatter, not as boxes.
_CATEGORIES = 12
_HUE_MAX = 5
_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd")
_TITLES = {
    "final_cost": "final cost H (driving cells)",
    "steps_run": "steps run",
    "steps_to_converge": "steps to converge",
    "interventions": "filter interventions (robot-steps)",
    "speed_limited": "filter's speed limit active (robot-steps)",
    "barrier_active": "a barrier row active (robot-steps)",
    "fallbacks": "filter fallbacks (robot-steps)",
    "corrected": "discrete-time corrections",
    "terrain_violations": "robots out of their domain",
    "terrain_excursion_m": "largest excursion out of domain (m)",
    "arena_violations": "robots out of the arena",
    "arena_excursion_m": "largest excursion out of arena (m)",
    "max_centroid_distance": "final max |p - c| (m)",
}


def _title(col: str) -> str:
    if col in _TITLES:
        return _TITLES[col]
    for prefix, text in (
        ("final_cost_", "final cost H under {} cells"),
        ("unassigned_mass_", "unowned mass under {} cells"),
        ("min_barrier_", "min barrier value, {}s"),
    ):
        if col.startswith(prefix):
            return text.format(col[len(prefix) :])
    return col


def load_results(folder: str | Path) -> tuple[dict[str, list[Any]], dict[str, Any]]:
    """The table (column name -> values) and the manifest of a study folder.

    Raises
    ------
    StudyError
        The folder holds no finished study table.
    """
    folder = Path(folder)
    path = folder / TABLE
    if not path.is_file():
        raise StudyError(f"{folder}: no {TABLE}; run `terracover study` into this folder first")
    from terracover.study.engine import require_study_extra

    require_study_extra(dask=False)
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except (OSError, ValueError) as exc:
        raise StudyError(f"{path}: cannot be read: {exc}") from None
    meta = (table.schema.metadata or {}).get(b"terracover.study")
    if meta is None:
        raise StudyError(f"{path}: is not a terracover study table")
    return table.to_pydict(), json.loads(meta)


def _order(values: Sequence[Any], preferred: Sequence[Any] | None) -> list[Any]:
    seen = [v for v in dict.fromkeys(values) if v is not None]
    if preferred:
        first = [v for v in preferred if v in seen]
        return first + [v for v in seen if v not in first]
    try:
        return sorted(seen)
    except TypeError:
        return seen


def _is_continuous(values: Sequence[Any]) -> bool:
    distinct = {v for v in values if v is not None}
    return len(distinct) > _CATEGORIES and all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in distinct
    )


def _plot_columns(
    data: dict[str, list[Any]], manifest: dict[str, Any], ok: np.ndarray
) -> tuple[list[str], dict[str, Any]]:
    """Metric columns worth a panel, and the constant ones (reported in words instead)."""
    wanted = [c for c in manifest["metric_columns"] if c in data and c != "converged"]
    plot, constant = [], {}
    for c in wanted:
        vals = [v for v, k in zip(data[c], ok, strict=True) if k and v is not None]
        if not vals:
            continue
        lo, hi = min(vals), max(vals)
        if hi - lo <= 1e-12 * (1.0 + abs(hi)):  # round-off (e.g. 1e-16 unowned mass) is not data
            constant[c] = vals[0] if len(set(vals)) == 1 else f"{lo:.3g} to {hi:.3g}"
        else:
            plot.append(c)
    return plot, constant


def _panel(
    ax: Axes,
    x: list[Any],
    y: list[Any],
    hue: list[Any] | None,
    order: list[Any],
    hue_order: list[Any],
    continuous: bool,
) -> None:
    rng = np.random.default_rng(0)  # fixed jitter: the same data give the same figure
    groups = hue_order if hue is not None else [None]
    m = len(groups)
    for j, h in enumerate(groups):
        sel = [i for i in range(len(x)) if y[i] is not None and (hue is None or hue[i] == h)]
        color = _COLORS[j % len(_COLORS)]
        label = None if h is None else str(h)
        if continuous:
            ax.scatter(
                [x[i] for i in sel], [y[i] for i in sel], s=10, alpha=0.7, color=color, label=label
            )
            continue
        width = 0.8 / m
        pos, boxes = [], []
        for k, v in enumerate(order):
            vals = [float(y[i]) for i in sel if x[i] == v]
            if vals:
                pos.append(k + (j - (m - 1) / 2) * width)
                boxes.append(vals)
        if not boxes:
            continue
        bp = ax.boxplot(
            boxes,
            positions=pos,
            widths=0.85 * width,
            patch_artist=True,
            showfliers=False,
            manage_ticks=False,
        )
        for patch in bp["boxes"]:
            patch.set(facecolor=color, alpha=0.3, edgecolor=color)
        for line in bp["medians"]:
            line.set(color=color, linewidth=1.5)
        for line in (*bp["whiskers"], *bp["caps"]):
            line.set(color=color, alpha=0.8)
        for p, vals in zip(pos, boxes, strict=True):
            jitter = rng.uniform(-0.3, 0.3, len(vals)) * width
            ax.scatter(
                p + jitter,
                vals,
                s=6,
                color=color,
                alpha=0.6,
                linewidths=0,
                label=label if p == pos[0] else None,
            )
    if not continuous:
        ax.set_xticks(
            range(len(order)),
            [str(v) for v in order],
            rotation=30 if max(len(str(v)) for v in order) > 8 else 0,
            ha="right" if max(len(str(v)) for v in order) > 8 else "center",
        )
        ax.set_xlim(-0.6, len(order) - 0.4)


def _figure(
    data: dict[str, list[Any]],
    ok: np.ndarray,
    param: str,
    hue: str | None,
    cols: list[str],
    orders: dict[str, list[Any]],
    path: Path,
) -> None:
    from matplotlib.figure import Figure

    x = [v for v, k in zip(data[param], ok, strict=True) if k]
    hues = [v for v, k in zip(data[hue], ok, strict=True) if k] if hue else None
    continuous = _is_continuous(x)
    ncols = min(3, len(cols))
    nrows = math.ceil(len(cols) / ncols)
    fig = Figure(figsize=(4.3 * ncols, 3.1 * nrows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel()
    for ax, col in zip(axes, cols, strict=False):
        y = [v for v, k in zip(data[col], ok, strict=True) if k]
        _panel(ax, x, y, hues, orders[param], orders[hue] if hue else [], continuous)
        ax.set_title(_title(col), fontsize=10)
        ax.set_xlabel(param)
        ax.grid(axis="y", alpha=0.3)
        if col.startswith("min_barrier_"):
            ax.axhline(0.0, color="k", linewidth=0.8, linestyle="--")
    for ax in axes[len(cols) :]:
        ax.set_visible(False)
    if hue is not None:
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, title=hue, loc="outside right upper", markerscale=2)
    fig.suptitle(f"metrics against {param}" + (f" (colour: {hue})" if hue else ""))
    try:
        with atomic_target(path) as tmp:
            fig.savefig(tmp, dpi=110, format="png")
    except OSError as exc:
        raise OutputError(f"{path}: cannot write the figure: {exc.strerror or exc}") from exc


def _fmt(x: Any) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    if isinstance(x, str):
        return x
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    return f"{x:.4g}"


def _cell(text: str) -> str:
    """Text safe inside a Markdown table cell."""
    return " ".join(str(text).split()).replace("|", "\\|")


def _stats(vals: list[Any]) -> str:
    v = np.array([float(x) for x in vals if x is not None])
    if not len(v):
        return "–"
    q1, med, q3 = np.quantile(v, [0.25, 0.5, 0.75])
    return f"{med:.4g} [{q1:.4g}, {q3:.4g}]" if len(v) > 1 else f"{med:.4g}"


def _summary_table(
    data: dict[str, list[Any]],
    varied: list[str],
    orders: dict[str, list[Any]],
    manifest: dict[str, Any],
) -> list[str]:
    n = len(data["run"])
    cols = set(manifest["metric_columns"]) & set(data)
    groups: dict[tuple[Any, ...], list[int]] = {}
    for i in range(n):
        groups.setdefault(tuple(data[p][i] for p in varied), []).append(i)
    keys = sorted(
        groups,
        key=lambda g: tuple(
            orders[p].index(v) if v in orders[p] else 1 << 30
            for p, v in zip(varied, g, strict=True)
        ),
    )
    spec: list[tuple[str, str, Any]] = [("runs", "", None), ("failed", "", None)]
    if "converged" in cols:
        spec.append(("converged", "converged", "frac"))
    for c in ("final_cost", *sorted(c for c in cols if c.startswith("final_cost_"))):
        if c in cols:
            label = "H (driving cells)" if c == "final_cost" else f"H ({c[11:]} cells)"
            spec.append((label, c, "stats"))
    if "steps_run" in cols:
        spec.append(("steps", "steps_run", "stats"))
    for c in sorted(c for c in cols if c.startswith("min_barrier_")):
        spec.append((f"min h ({c[len('min_barrier_') :]}s)", c, "min"))
    for label, c in (
        ("robots out of domain", "terrain_violations"),
        ("robots out of arena", "arena_violations"),
        ("fallbacks", "fallbacks"),
    ):
        if c in cols:
            spec.append((label, c, "sum"))
    for c in ("interventions", "speed_limited", "barrier_active"):
        if c in cols:
            spec.append((c.replace("_", " "), c, "stats"))
    spec += _event_spec(cols)
    for label, c, how in (
        ("unowned mass", "unowned_mass_max", "stats"),
        ("owned again after (s)", "reowned_after_max_s", "stats"),
        ("never owned again", "never_reowned", "sum"),
        ("cost recovered after (s)", "cost_recovered_after_max_s", "stats"),
        ("never recovered", "never_recovered", "sum"),
        ("H / reference, max", "tracking_max_ratio", "stats"),
        ("H / reference, mean", "tracking_mean_ratio", "stats"),
    ):
        if c in cols:
            spec.append((label, c, how))
    head = [*varied, *(s[0] for s in spec)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g in keys:
        rows = groups[g]
        ok = [i for i in rows if data["status"][i] == "ok"]
        cells = [_cell(str(v)) for v in g]
        for label, c, how in spec:
            if label == "runs":
                cells.append(str(len(rows)))
            elif label == "failed":
                cells.append(str(len(rows) - len(ok)))
            else:
                vals = [data[c][i] for i in ok if data[c][i] is not None]
                if how == "frac":
                    cells.append(f"{sum(vals)}/{len(ok)}")
                elif how == "stats":
                    cells.append(_stats(vals))
                elif how == "min":
                    cells.append(_fmt(min(vals)) if vals else "–")
                else:
                    cells.append(str(sum(vals)))
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _event_spec(cols: set[str]) -> list[tuple[str, str, Any]]:
    """The summary table's columns of the ``events`` metric group (none without it)."""
    spec: list[tuple[str, str, Any]] = []
    for label, c, how in (
        ("events", "events_arrived", "sum"),
        ("served", "events_served", "sum"),
        ("unreachable", "events_unreachable", "sum"),
        ("response mean (s)", "response_mean_s", "stats"),
        ("response p95 (s)", "response_p95_s", "stats"),
    ):
        if c in cols:
            spec.append((label, c, how))
    prefix = "response_mean_s_"
    for c in sorted(c for c in cols if c.startswith(prefix)):
        spec.append((f"response mean, {c[len(prefix) :]}s (s)", c, "stats"))
    if "busy_fraction" in cols:
        spec.append(("busy share", "busy_fraction", "stats"))
    return spec


def write_report(folder: str | Path, out: str | Path | None = None) -> Path:
    """Draw one figure per varied parameter and write ``report.md`` (into ``out``, or the folder).

    Each figure has a panel per metric that varies across the runs: box plots (with the runs as
    points) per value of the parameter, split by colour along a second varied parameter with
    few values; a parameter with many numeric values (random draws) is drawn as a scatter.

    Returns
    -------
    Path
        The ``report.md`` written.

    Raises
    ------
    StudyError
        The folder holds no study table.
    OutputError
        The report cannot be written.
    """
    folder = Path(folder)
    data, manifest = load_results(folder)
    target = Path(out) if out is not None else folder
    figdir = target / "figures"
    try:
        figdir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{figdir}: cannot create: {exc.strerror}") from None
    n = len(data["run"])
    ok = np.array([s == "ok" for s in data["status"]], dtype=bool)
    varied = [p for p in manifest["varied"] if p in data]
    orders = {p: _order(data[p], manifest["grid"].get(p)) for p in varied}
    cols, constant = _plot_columns(data, manifest, ok)

    figures = []
    if ok.any() and cols:
        for p in varied:
            others = [q for q in varied if q != p and 2 <= len(orders[q]) <= _HUE_MAX]
            hue = min(others, key=lambda q: len(orders[q])) if others else None
            path = figdir / f"{p}.png"
            _figure(data, ok, p, hue, cols, orders, path)
            figures.append((p, hue, path))

    wall = [w for w in data["wall_time_s"] if w is not None]
    versions = sorted({v for v in data["terracover_version"] if v})
    lines = [f"# Study `{manifest['name']}`", ""]
    if manifest.get("description"):
        lines += [manifest["description"].strip(), ""]
    lines += [
        f"- base scenario: `{manifest['base']}`",
        f"- runs: {n} stored ({int(ok.sum())} ok, {n - int(ok.sum())} failed); "
        f"{manifest['replicates']} replicate(s) per point, study seed {manifest['seed']}",
        f"- terracover version: {', '.join(versions) or '–'}",
        f"- compute time: {sum(wall):.0f} s in total, {np.median(wall) if wall else 0:.2f} s "
        "median per run",
        "",
        "## Parameters",
        "",
        "| parameter | how | values |",
        "|---|---|---|",
    ]
    for p, v in manifest["fixed"].items():
        lines.append(f"| {p} | fixed | {_cell(v)} |")
    for p, vals in manifest["grid"].items():
        lines.append(f"| {p} | grid | {_cell('; '.join(str(v) for v in vals))} |")
    for p, dist in manifest["sample"].items():
        ((d, args),) = dist.items()
        lines.append(f"| {p} | sampled ({manifest['samples']} draws) | {_cell(f'{d} {args}')} |")
    lines += ["", "## Results", ""]
    if varied:
        lines += [
            "Per combination of the varied parameters: median [quartiles] over the runs, the",
            "smallest barrier value, and totals of violations and fallbacks.",
            "",
            *_summary_table(data, varied, orders, manifest),
            "",
        ]
    if constant:
        same = ", ".join(f"`{c}` = {_fmt(v)}" for c, v in constant.items())
        lines += [f"The same in every successful run: {same}.", ""]
    for p, hue, path in figures:
        rel = os.path.relpath(path, target)
        lines += [
            f"### Against `{p}`" + (f", coloured by `{hue}`" if hue else ""),
            "",
            f"![metrics against {p}]({rel})",
            "",
        ]
    failed = [i for i in range(n) if not ok[i]]
    if failed:
        lines += ["## Failed runs", "", "| run | key | error |", "|---|---|---|"]
        for i in failed[:20]:
            err = _cell((data["error"][i] or "")[:200])
            lines.append(f"| {data['run'][i]} | `{data['key'][i]}` | {err} |")
        if len(failed) > 20:
            lines.append(f"| … | | {len(failed) - 20} more in `{TABLE}` |")
        lines.append("")
    lines += ["## Metrics", "", "| metric | meaning |", "|---|---|"]
    lines += [f"| {m} | {_cell(METRICS[m])} |" for m in manifest["metrics"] if m in METRICS]
    lines += ["", f"One row per run in `{TABLE}`; redraw with `terracover study-report`.", ""]
    report = target / "report.md"
    try:
        write_bytes_atomic(report, "\n".join(lines).encode("utf-8"))
    except OSError as exc:
        raise OutputError(f"{report}: cannot write: {exc.strerror}") from None
    return report
