"""One run of a study, as a worker executes it: rebuild, simulate, summarise; no file I/O.

:func:`execute_run` is what the Dask workers call (and the sequential loop too, so both give
the same records). It never raises for a failing run: the error becomes part of the record.
Results travel back to the client, which alone writes files, so workers need no shared disk.
"""

from __future__ import annotations

import dataclasses
import io
import time
import traceback
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from terracover import __version__
from terracover.control.alpha import Alpha, Cubic, Linear
from terracover.dynamics import SingleIntegrator
from terracover.metrics import RunSummary, summarize
from terracover.partition.base import DEFINITIONS
from terracover.scenario.schema import Scenario, parse_scenario
from terracover.scenario.yamlsource import Located
from terracover.simulate import Result, simulate
from terracover.study.spec import DYNAMICS, START_DEFAULTS, RunSpec, StudyError
from terracover.study.starts import random_starts, start_region

__all__ = ["RunTask", "execute_run", "run_metrics", "simulate_run"]

#: Worlds rebuilt per worker process, by base hash; a study has one, a few studies a few.
_CACHE_SIZE = 4
_bases: OrderedDict[str, Scenario] = OrderedDict()
_regions: dict[tuple[str, str, float], Any] = {}
#: The dynamics a study's ``dynamics`` parameter names (``spec.DYNAMICS``), by name.
_DYNAMICS: dict[str, Callable[[], Any]] = {"single-integrator": SingleIntegrator}


@dataclass(frozen=True)
class RunTask:
    """Everything a worker needs for one run (small and picklable)."""

    spec: RunSpec
    base_hash: str
    base_data: dict[str, Any]
    species: tuple[str, ...]
    trajectories: bool


def _base(task: RunTask) -> Scenario:
    sc = _bases.get(task.base_hash)
    if sc is None:
        sc = parse_scenario(Located(task.base_data, f"base:{task.base_data.get('name', '?')}"))
        sc.world  # noqa: B018 - built once per process, reused by every run of the study
        _bases[task.base_hash] = sc
        while len(_bases) > _CACHE_SIZE:
            old, _ = _bases.popitem(last=False)
            for k in [k for k in _regions if k[0] == old]:
                del _regions[k]
    return sc


def _alpha(data: dict[str, Any]) -> Alpha:
    if data["kind"] == "cubic":
        return Cubic(data["coefficient"])
    return Linear(data["gamma"])


def simulate_run(task: RunTask) -> Result:
    """Rebuild a run's team and settings from the base scenario and simulate it.

    Raises
    ------
    TerracoverError
        Whatever the run raises (starts that cannot be placed, an infeasible filter, ...).
    """
    base = _base(task)
    p = {**START_DEFAULTS, **task.spec.params}
    world = base.world
    if p.get("dynamics", DYNAMICS[0]) not in _DYNAMICS:  # validated on load; guards old records
        raise StudyError(f"unknown dynamics {p['dynamics']!r}")
    if p["starts"] == "base":
        species = base.species_of_team
        positions = base.positions
        gain = base.gains if "gain" not in p else np.full(len(species), p["gain"])
    else:
        species = tuple(s for s in task.species for _ in range(task.spec.counts[s]))
        regions = {}
        for s in set(species):
            ck = (task.base_hash, s, float(p["start_margin"]))
            if ck not in _regions:
                _regions[ck] = start_region(world, s, float(p["start_margin"]))
            regions[s] = _regions[ck]
        rng = np.random.default_rng(task.spec.seed)
        positions = random_starts(regions, species, rng, min_separation=p["min_separation"])
        gain = np.full(len(species), p.get("gain", base.gain))
    sim = base.simulation
    changes: dict[str, Any] = {}
    for name, field_name in [
        ("steps", "steps"),
        ("dt", "dt"),
        ("tolerance", "tolerance"),
        ("partition", "definition"),
        ("backend", "backend"),
    ]:
        if name in p:
            changes[field_name] = p[name]
    filt = base.filter
    fchanges: dict[str, Any] = {}
    for name in ("speed_limit", "combine", "walls"):
        if name in p:
            fchanges[name] = p[name]
    if "filter" in p:
        fchanges["enabled"] = p["filter"]
    if "alpha" in p:
        fchanges["alpha"] = _alpha(p["alpha"])
    extra: dict[str, Any] = {}
    # The base scenario's dynamics are passed on (simulate's `dynamics=`, when scenarios have
    # them); a study's `dynamics` parameter replaces them.
    own = getattr(base, "dynamics", None)
    if own is not None:
        extra["dynamics"] = _DYNAMICS[p["dynamics"]]() if "dynamics" in p else own
    return simulate(
        world,
        species,
        positions,
        gain=gain,
        config=dataclasses.replace(sim, **changes),
        filter_config=dataclasses.replace(filt, **fchanges),
        **extra,
    )


def _finite(x: Any) -> float | None:
    x = float(x)
    return x if np.isfinite(x) else None


def run_metrics(result: Result, summary: RunSummary, species: tuple[str, ...]) -> dict[str, Any]:
    """Every metric column of a run (``metric_columns`` of all groups), JSON-ready."""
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
        "fallbacks": int(summary.fallbacks),
        "corrected": int(summary.corrected),
        "max_centroid_distance": _finite(summary.max_centroid_distance),
    }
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
        "species": np.array(result.species, dtype=str),
        "access": result.access,
    }
    for d, c in result.cost.items():
        arrays[f"cost_{d}"] = c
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
        result = simulate_run(task)
        record["metrics"] = run_metrics(result, summarize(result), task.species)
        if task.trajectories:
            blob = _trajectory(result)
    except Exception as exc:  # the run's failure is data; the study goes on
        record["status"] = "error"
        record["error"] = f"{type(exc).__name__}: {exc}"
        record["traceback"] = traceback.format_exc(limit=-8)
    record["wall_time_s"] = time.perf_counter() - start
    return record, blob
