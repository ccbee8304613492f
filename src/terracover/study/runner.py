"""One run of a study, as a worker executes it: rebuild, simulate, summarise; no file I/O.

:func:`execute_run` is what the Dask workers call (and the sequential loop too, so both give
the same records). It never raises for a failing run: the error becomes part of the record.
Results travel back to the client, which alone writes files, so workers need no shared disk.
"""

from __future__ import annotations

import io
import time
import traceback
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from terracover import __version__
from terracover.metrics import RunSummary, summarize
from terracover.mission.metrics import MissionRecorder
from terracover.partition.base import DEFINITIONS
from terracover.scenario import RobotSpec, Scenario, parse_scenario
from terracover.scenario.load import scenario_folder
from terracover.scenario.yamlsource import Located
from terracover.simulate import Recorder, Result, simulate_to
from terracover.study.parameters import PARAMETERS, START_DEFAULTS
from terracover.study.sections import run_sections
from terracover.study.spec import RunSpec, metric_columns
from terracover.study.starts import random_starts, start_region

__all__ = ["RunTask", "execute_run", "run_metrics", "simulate_run"]

#: Worlds rebuilt per worker process, by base hash; a study has one, a few studies a few.
_CACHE_SIZE = 4
_bases: OrderedDict[str, Scenario] = OrderedDict()
_regions: dict[tuple[str, str, float], Any] = {}


@dataclass(frozen=True)
class RunTask:
    """Everything a worker needs for one run (small and picklable)."""

    spec: RunSpec
    base_hash: str
    base_data: dict[str, Any]
    species: tuple[str, ...]
    trajectories: bool
    #: Where the base came from (``builtin:river``, or its file's absolute path): its map files
    #: are relative to that folder (a built-in's are in the worker's own terracover).
    base_source: str = ""


def _base(task: RunTask) -> Scenario:
    sc = _bases.get(task.base_hash)
    if sc is None:
        folder = scenario_folder(task.base_source) if task.base_source else None
        located = Located(task.base_data, f"base:{task.base_data.get('name', '?')}")
        sc = parse_scenario(located, folder)
        sc.world  # noqa: B018 - built once per process, reused by every run of the study
        _bases[task.base_hash] = sc
        while len(_bases) > _CACHE_SIZE:
            old, _ = _bases.popitem(last=False)
            for k in [k for k in _regions if k[0] == old]:
                del _regions[k]
    return sc


def simulate_run(task: RunTask, recorders: Sequence[Recorder] = ()) -> Result:
    """Rebuild a run's scenario (the base, its settings changed, its team) and simulate it.

    The run's settings are applied by path (:meth:`Scenario.with_settings`) and its sections
    (``schedule``, ``density``) read as data (:meth:`Scenario.with_sections`), so a study
    changes them exactly as the scenario file would; ``starts: base`` keeps the base team (its
    positions, headings and own gains). ``recorders`` see every sample as the run goes.

    Raises
    ------
    TerracoverError
        Whatever the run raises (starts that cannot be placed, an infeasible filter, ...).
    """
    base = _base(task)
    p = {**START_DEFAULTS, **task.spec.params}
    scenario = base.with_settings(
        {
            name: v
            for name, v in task.spec.params.items()
            if not (PARAMETERS[name].team or PARAMETERS[name].section)
        }
    )
    team: list[RobotSpec] | None = None
    if p["starts"] != "base":
        species = tuple(s for s in task.species for _ in range(task.spec.counts[s]))
        regions = {}
        for s in set(species):
            ck = (task.base_hash, s, float(p["start_margin"]))
            if ck not in _regions:
                _regions[ck] = start_region(base.world, s, float(p["start_margin"]))
            regions[s] = _regions[ck]
        rng = np.random.default_rng(task.spec.seed)
        positions = random_starts(regions, species, rng, min_separation=p["min_separation"])
        team = [
            RobotSpec(s, (float(x), float(y))) for s, (x, y) in zip(species, positions, strict=True)
        ]
    sections = run_sections(base, task.spec.params)
    if sections:
        scenario = scenario.with_sections(sections, team)
    elif team is not None:
        scenario = scenario.with_team(team)
    return simulate_to(scenario, recorders)


def _finite(x: Any) -> float | None:
    x = float(x)
    return x if np.isfinite(x) else None


def run_metrics(
    result: Result,
    summary: RunSummary,
    species: tuple[str, ...],
    mission: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Every metric column of a run (``metric_columns`` of all groups), JSON-ready.

    ``mission`` is the run's :class:`~terracover.mission.metrics.MissionRecorder` data (the
    ``mission`` block of ``summary.json``), for the ``mission`` group.
    """
    tol = result.world.locate_tolerance
    sp = np.array(result.species, dtype=object)
    out: dict[str, Any] = {
        "final_cost": _finite(result.final_cost),
        **{
            f"final_cost_{d}": _finite(summary.final_cost[d]) if d in summary.final_cost else None
            for d in DEFINITIONS
        },
        **{
            f"unassigned_mass_{d}": _finite(summary.final_unassigned[d])
            if d in summary.final_unassigned
            else None
            for d in DEFINITIONS
        },
        "converged": bool(summary.converged),
        "steps_run": int(summary.steps),
        "steps_to_converge": int(summary.steps) if summary.converged else None,
    }
    for s in species:
        mine = summary.min_barrier[sp == s]
        out[f"min_barrier_{s}"] = _finite(mine.min()) if len(mine) else None
    dom, arena = summary.domain_excursion, summary.arena_excursion
    out |= {
        "terrain_violations": int((dom > tol).sum()),
        "terrain_excursion_m": float(dom.max()) if len(dom) else 0.0,
        "arena_violations": int((arena > tol).sum()),
        "arena_excursion_m": float(arena.max()) if len(arena) else 0.0,
        "interventions": int(summary.interventions),
        "speed_limited": int(summary.speed_limited),
        "barrier_active": int(summary.barrier_active),
        "fallbacks": int(summary.fallbacks),
        "corrected": int(summary.corrected),
        "max_centroid_distance": _finite(summary.max_centroid_distance),
    }
    return out | _event_metrics(result, species) | mission_metrics(mission)


def mission_metrics(mission: dict[str, Any] | None) -> dict[str, Any]:
    """The ``mission`` metric group, from a run's ``mission`` block (all ``None`` without one).

    Over the run's failures and joins: how many happened; the largest mass a failure left
    unowned, and its fraction of what the cells held; the longest time until the cells held it
    again and until the cost was back within ``mission.recovery`` of the new team's converged
    static cost (``None`` if some event never got there; the ``never_`` columns count those);
    and the largest and mean ratio of the cost to the converged static reference at the
    reference times (``mission.reference_every``).

    Examples
    --------
    >>> block = {"events": [{"kind": "fail", "unowned_mass": 0.2, "unowned_fraction": 0.1,
    ...                      "reowned_after": 0.5, "cost_recovered_after": None}],
    ...          "tracking": {"max_ratio": 1.5, "mean_ratio": 1.2}}
    >>> m = mission_metrics(block)
    >>> m["mission_events"], m["reowned_after_max_s"], m["cost_recovered_after_max_s"]
    (1, 0.5, None)
    >>> m["never_recovered"], mission_metrics(None)["unowned_mass_max"]
    (1, None)
    """
    out: dict[str, Any] = dict.fromkeys(c for c, _ in metric_columns(["mission"], ()))
    if mission is None:
        return out
    events = mission["events"]
    out["mission_events"] = len(events)
    if events:
        out["unowned_mass_max"] = max(e["unowned_mass"] for e in events)
        out["unowned_fraction_max"] = max(e["unowned_fraction"] for e in events)
    for key, column, never in (
        ("reowned_after", "reowned_after_max_s", "never_reowned"),
        ("cost_recovered_after", "cost_recovered_after_max_s", "never_recovered"),
    ):
        times = [e[key] for e in events]
        out[never] = sum(t is None for t in times)
        if times and out[never] == 0:
            out[column] = max(times)
    out["tracking_max_ratio"] = mission["tracking"]["max_ratio"]
    out["tracking_mean_ratio"] = mission["tracking"]["mean_ratio"]
    return out


def _event_metrics(result: Result, species: tuple[str, ...]) -> dict[str, Any]:
    """The ``events`` metric group, from the run's event log (all ``None`` without one)."""
    names = [f"events_{k}" for k in ("arrived", "served", "unreachable", "pending")]
    names += [f"response_{k}_s" for k in ("mean", "median", "p95")] + ["busy_fraction"]
    out: dict[str, Any] = dict.fromkeys(names + [f"response_mean_s_{s}" for s in species])
    if result.events is None:
        return out
    s = result.events.summary()
    out["events_arrived"] = s["events"]
    out |= {f"events_{k}": s[k] for k in ("served", "unreachable", "pending")}
    for k in ("mean", "median", "p95"):
        out[f"response_{k}_s"] = s["response_s"][k] if s["response_s"] else None
    out["busy_fraction"] = s["busy_fraction"]
    for name in species:
        block = s["species"].get(name)
        out[f"response_mean_s_{name}"] = (
            block["response_s"]["mean"] if block and block["response_s"] else None
        )
    return out


def _trajectory(result: Result) -> bytes:
    buf = io.BytesIO()
    arrays: dict[str, Any] = {
        "times": result.times,
        "positions": result.positions,
        "u": result.u,
        "h": result.h,
        "intervened": result.intervened,
        "fallback": result.fallback,
        "speed_limited": result.speed_limited,
        "barrier_active": result.barrier_active,
        "species": np.array(result.species, dtype=str),
        "access": result.access,
    }
    if result.poses is not None:  # unicycles: (x, y, theta) besides the steered points
        arrays["poses"] = result.poses
    for d, c in result.cost.items():
        arrays[f"cost_{d}"] = c
        # the samples of cost_{d}: every one for the driving definition, those recorded
        # (simulation.other_every; always the first and last) for the other
        arrays[f"cost_samples_{d}"] = result.cost_samples[d]
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def execute_run(task: RunTask) -> tuple[dict[str, Any], bytes | None]:
    """Run one study run; returns its record (JSON-ready) and its compressed trajectory.

    Any exception of the run is caught and recorded (``status: error``) so that the study goes
    on; only the interpreter's own exits (Ctrl-C, a killed worker) escape.
    """
    spec = task.spec
    record: dict[str, Any] = {
        "key": spec.key,
        "replicate": spec.replicate,
        "seed": spec.seed,
        "params": spec.params,
        "counts": spec.counts,
        "status": "ok",
        "error": None,
        "metrics": None,
        "terracover_version": __version__,
    }
    blob = None
    start = time.perf_counter()
    try:
        mission = MissionRecorder()
        result = simulate_run(task, [mission])
        summary = summarize(result)
        record["metrics"] = run_metrics(result, summary, task.species, mission.data)
        if task.trajectories:
            blob = _trajectory(result)
    except Exception as exc:  # the run's failure is data; the study goes on
        record["status"] = "error"
        record["error"] = f"{type(exc).__name__}: {exc}"
        record["traceback"] = traceback.format_exc(limit=-8)
    record["wall_time_s"] = time.perf_counter() - start
    return record, blob
