"""Study files: a base scenario, the parameters to vary, replicates and metrics; runs and keys.

A study file is YAML, validated like a scenario: every error names the file, line, column and
key path (``grid.partition[1]``). See ``docs/studies.md`` for the format. :func:`load_study`
reads one; :meth:`Study.runs` expands it into :class:`RunSpec` s, each with a key that is a
stable hash of the canonical JSON of the run's parameters and seed, so that a study can be
resumed, distributed and compared run by run.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from terracover.errors import ScenarioError
from terracover.partition.base import DEFINITIONS
from terracover.scenario import Scenario, builtin_names, load_scenario
from terracover.scenario.yamlsource import Path, load_yaml
from terracover.settings import describe_value, hint
from terracover.study.parameters import (
    PARAMETERS,
    START_DEFAULTS,
    Check,
    ParamDef,
    canonical_name,
    param_label,
)
from terracover.study.sections import check_sections

__all__ = [
    "DISTRIBUTIONS",
    "KEY_VERSION",
    "METRICS",
    "RunSpec",
    "Study",
    "canonical_json",
    "load_study",
    "metric_columns",
    "study_from_text",
]

#: Distributions of the ``sample`` section; each takes a list of arguments.
DISTRIBUTIONS: tuple[str, ...] = ("uniform", "loguniform", "integers", "choice")
#: Bumped if the key derivation ever changes, so that old and new keys never mix silently.
KEY_VERSION = 1
#: Studies with more runs are refused as a mistake (a typo in a grid, usually).
MAX_RUNS = 1_000_000
MAX_SAMPLES = 100_000
MAX_REPLICATES = 100_000


# --- canonical data and hashing -------------------------------------------------------------


def canonical_json(data: Any) -> str:
    """JSON with sorted keys, no spaces, shortest round-trip floats: the text that is hashed.

    Examples
    --------
    >>> canonical_json({"b": 1.0, "a": [2, "x"]})
    '{"a":[2,"x"],"b":1.0}'
    """
    return json.dumps(
        data, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False
    )


def _digest(data: Any) -> str:
    return hashlib.sha256(canonical_json(data).encode("utf-8")).hexdigest()


# --- metrics -----------------------------------------------------------------------------------

#: Metric groups a study may keep, and what each means; ``metrics:`` names groups.
METRICS: dict[str, str] = {
    "final_cost": "H at the last sample: of the driving cell definition, and of each definition",
    "unassigned_mass": "density mass of the accessible domains that no cell owns, at the end",
    "converged": "whether max |p_i - c_i| fell below the tolerance",
    "steps": "steps run, and steps to converge (empty if it did not)",
    "min_barrier": "smallest barrier value over the run, per species (must stay >= 0)",
    "terrain_violations": "robots that left their accessible domain; the largest excursion (m)",
    "arena_violations": "robots that left the arena; the largest excursion (m)",
    "interventions": "robot-steps at which the safety filter changed the input; of those, "
    "speed_limited: its speed limit was active, barrier_active: a barrier row was (both can "
    "hold; empty in records written before the split)",
    "fallbacks": "robot-steps held still because the filter's QP was infeasible",
    "corrected": "robot-steps scaled down by the discrete-time guard",
    "centroid_distance": "max |p_i - c_i| at the end (m)",
    "events": "events (scenario section `events`): how many arrived, were served, were "
    "unreachable (no capable robot) or still pending; response time (s) of the served ones, "
    "mean, median and 95th percentile, overall and by the dispatched robot's species; the "
    "share of robot-time spent on events (empty without events)",
    "mission": "failures and joins (scenario section `schedule`) and a moving density: events "
    "that happened; the largest density mass a failure left unowned, and its fraction; the "
    "longest time until that mass was owned again and until the cost recovered (within "
    "mission.recovery of the new team's converged static cost; empty if some event never did, "
    "counted by never_reowned and never_recovered); the largest and mean ratio of the cost to "
    "the converged static reference cost (empty without a schedule or a moving density)",
}


def metric_columns(groups: Sequence[str], species: Sequence[str]) -> list[tuple[str, str]]:
    """The ``(column, type)`` pairs of the metric groups, in a fixed order.

    Examples
    --------
    >>> metric_columns(["steps", "min_barrier"], ["rabbit"])
    [('steps_run', 'int'), ('steps_to_converge', 'int'), ('min_barrier_rabbit', 'float')]
    """
    table: dict[str, list[tuple[str, str]]] = {
        "final_cost": [("final_cost", "float")]
        + [(f"final_cost_{d}", "float") for d in DEFINITIONS],
        "unassigned_mass": [(f"unassigned_mass_{d}", "float") for d in DEFINITIONS],
        "converged": [("converged", "bool")],
        "steps": [("steps_run", "int"), ("steps_to_converge", "int")],
        "min_barrier": [(f"min_barrier_{s}", "float") for s in species],
        "terrain_violations": [("terrain_violations", "int"), ("terrain_excursion_m", "float")],
        "arena_violations": [("arena_violations", "int"), ("arena_excursion_m", "float")],
        "interventions": [
            ("interventions", "int"),
            ("speed_limited", "int"),
            ("barrier_active", "int"),
        ],
        "fallbacks": [("fallbacks", "int")],
        "corrected": [("corrected", "int")],
        "centroid_distance": [("max_centroid_distance", "float")],
        "events": [
            *((f"events_{k}", "int") for k in ("arrived", "served", "unreachable", "pending")),
            *((f"response_{k}_s", "float") for k in ("mean", "median", "p95")),
            ("busy_fraction", "float"),
            *((f"response_mean_s_{s}", "float") for s in species),
        ],
        "mission": [
            ("mission_events", "int"),
            ("unowned_mass_max", "float"),
            ("unowned_fraction_max", "float"),
            ("reowned_after_max_s", "float"),
            ("never_reowned", "int"),
            ("cost_recovered_after_max_s", "float"),
            ("never_recovered", "int"),
            ("tracking_max_ratio", "float"),
            ("tracking_mean_ratio", "float"),
        ],
    }
    return [col for g in METRICS if g in groups for col in table[g]]


# --- the study ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class RunSpec:
    """One run of a study: its place, its parameters and its seed.

    Attributes
    ----------
    index : int
        Its position in the study's order (the table's row order).
    key : str
        ``sha256`` of the canonical JSON of ``{base, params, seed}`` (first 20 hex digits); the
        run's identity in ``runs/<key>.json``.
    replicate : int
    seed : int
        Seeds the run's random starts. It depends on the study's seed, the replicate and the
        team parameters only, so runs that differ only in controller, filter or simulation
        settings start from the same positions (a paired comparison).
    params : dict
        The study's parameters of this run, canonical.
    counts : dict
        Robots of each base species.
    """

    index: int
    key: str
    replicate: int
    seed: int
    params: dict[str, Any]
    counts: dict[str, int]


@dataclass(frozen=True, eq=False)
class Study:
    """A validated study file.

    ``fixed`` holds values for every run, ``grid`` lists whose cartesian product is run,
    ``sample`` distributions drawn ``samples`` times from ``seed`` (the draws are crossed with
    the grid), and every point is run ``replicates`` times.
    """

    name: str
    description: str
    base_name: str
    base: Scenario
    seed: int
    replicates: int
    fixed: dict[str, Any]
    grid: dict[str, list[Any]]
    sample: dict[str, tuple[str, list[Any]]]
    samples: int
    metrics: tuple[str, ...]
    trajectories: bool
    source: str = "<study>"
    text: str = ""

    @property
    def species(self) -> tuple[str, ...]:
        """The base scenario's species (one ``min_barrier_`` and ``n_`` column each)."""
        return tuple(s.name for s in self.base.species)

    @property
    def param_names(self) -> tuple[str, ...]:
        """Every parameter the study names, in the file's order: fixed, grid, sample."""
        return (*self.fixed, *self.grid, *self.sample)

    @property
    def varied(self) -> tuple[str, ...]:
        return (*self.grid, *self.sample)

    @property
    def base_source(self) -> str:
        """Where the base came from: ``builtin:<name>``, or its file's absolute path (the
        folder its map files are relative to; workers need that folder on a shared disk)."""
        source = self.base.source
        return source if source.startswith("builtin:") else str(FilePath(source).resolve())

    @cached_property
    def base_data(self) -> dict[str, Any]:
        """The base scenario as plain data (what workers rebuild it from)."""
        return self.base.to_data()

    @cached_property
    def base_hash(self) -> str:
        """Hash of the base scenario's canonical data: edits to it give new run keys."""
        return _digest(self.base_data)

    def draws(self) -> list[dict[str, Any]]:
        """The ``samples`` draws of the ``sample`` section (one empty draw without one)."""
        if not self.sample:
            return [{}]
        rng = np.random.default_rng(self.seed)
        out = []
        for _ in range(self.samples):
            draw: dict[str, Any] = {}
            for name, (dist, args) in self.sample.items():
                draw[name] = _draw(rng, name, dist, args)
            out.append(draw)
        return out

    def runs(self) -> list[RunSpec]:
        """Every run, in order: grid points (last axis fastest), then draws, then replicates.

        Runs whose parameters and seed coincide (a value listed twice) are run once.
        """
        base_hash = self.base_hash
        base_counts = {s: self.base.species_of_team.count(s) for s in self.species}
        base_size = len(self.base.team)
        out: list[RunSpec] = []
        seen: set[str] = set()
        axes = [[(n, v) for v in vals] for n, vals in self.grid.items()]
        draws = self.draws()
        for point in itertools.product(*axes):
            for draw in draws:
                params = {**self.fixed, **dict(point), **draw}
                full = {**START_DEFAULTS, **params}
                if full["starts"] == "base":
                    counts = base_counts
                else:
                    size = full.get("team_size", base_size)
                    counts = _apportion(full.get("mix", base_counts), size, self.species)
                team = {k: full[k] for k in sorted(full) if PARAMETERS[k].team}
                for r in range(self.replicates):
                    seed = int(
                        _digest({"study_seed": self.seed, "replicate": r, "team": team})[:16], 16
                    ) & (2**63 - 1)
                    key = _digest(
                        {"v": KEY_VERSION, "base": base_hash, "params": params, "seed": seed}
                    )[:20]
                    if key in seen:
                        continue
                    seen.add(key)
                    out.append(RunSpec(len(out), key, r, seed, params, counts))
        return out

    def section_values(self) -> dict[str, dict[str, Any]]:
        """Each section parameter's values by the label the table writes (``study.json``)."""
        out: dict[str, dict[str, Any]] = {}
        for name in self.param_names:
            if not PARAMETERS[name].section or PARAMETERS[name].column != "str":
                continue
            if name in self.fixed:
                values = [self.fixed[name]]
            else:
                values = self.grid[name] if name in self.grid else self.sample[name][1]
            out[name] = {param_label(name, v): v for v in values}
        return out

    def manifest(self) -> dict[str, Any]:
        """What ``study-report`` needs to know of the study (``study.json``)."""
        return {
            "name": self.name,
            "description": self.description,
            "source": self.source,
            "base": self.base_name,
            "base_hash": self.base_hash,
            "seed": self.seed,
            "replicates": self.replicates,
            "samples": self.samples if self.sample else None,
            "species": list(self.species),
            "fixed": {n: param_label(n, v) for n, v in self.fixed.items()},
            "grid": {n: [param_label(n, v) for v in vals] for n, vals in self.grid.items()},
            "sample": {
                n: {d: [param_label(n, a) if d == "choice" else a for a in args]}
                for n, (d, args) in self.sample.items()
            },
            "varied": list(self.varied),
            "sections": self.section_values(),
            "metrics": list(self.metrics),
            "metric_columns": [c for c, _ in metric_columns(self.metrics, self.species)],
            "trajectories": self.trajectories,
            "key_version": KEY_VERSION,
        }


def _apportion(mix: dict[str, float], size: int, species: Sequence[str]) -> dict[str, int]:
    """Robots per species: largest remainders of ``size * weight / total``, ties by order.

    Examples
    --------
    >>> _apportion({"a": 1.0, "b": 2.0}, 10, ["a", "b"])
    {'a': 3, 'b': 7}
    """
    total = sum(mix.values())
    exact = [size * mix.get(s, 0.0) / total for s in species]
    counts = [math.floor(x) for x in exact]
    order = sorted(range(len(species)), key=lambda i: (-(exact[i] - counts[i]), i))
    for i in order[: size - sum(counts)]:
        counts[i] += 1
    return dict(zip(species, counts, strict=True))


def _draw(rng: np.random.Generator, name: str, dist: str, args: list[Any]) -> Any:
    if dist == "choice":
        return args[int(rng.integers(len(args)))]
    lo, hi = args
    if dist == "integers":
        return int(rng.integers(lo, hi, endpoint=True))
    x = (
        math.exp(rng.uniform(math.log(lo), math.log(hi)))
        if dist == "loguniform"
        else (rng.uniform(lo, hi))
    )
    x = min(max(float(x), lo), hi)  # exp(log(x)) may step just outside [lo, hi]
    if name == "alpha":
        return {"kind": "cubic", "coefficient": x}
    return x


# --- reading -----------------------------------------------------------------------------------

_TOP_REQUIRED = ("name", "base")
_TOP_OPTIONAL = (
    "description",
    "seed",
    "replicates",
    "fixed",
    "grid",
    "sample",
    "metrics",
    "trajectories",
)
_NUMERIC = {"int", "float"}


def study_from_text(text: str, source: str = "<string>", folder: FilePath | None = None) -> Study:
    """Parse and validate study YAML; a relative ``base`` path is taken from ``folder``.

    Raises
    ------
    ScenarioError
        The first problem found, with its file, line, column and key path.
    """
    loc = load_yaml(text, source)
    c = Check(loc)
    top = c.table((), loc.data, _TOP_REQUIRED, _TOP_OPTIONAL)
    name = c.string(("name",), top["name"])
    if not name.strip() or len(name) > 64:
        raise c.fail(("name",), f"a name must be 1-64 characters, found {name!r}")
    description = c.string(("description",), top.get("description", ""))
    base_name = c.string(("base",), top["base"])
    base = _load_base(c, base_name, folder)
    c = Check(loc, base)  # sections are read against the base
    species = tuple(s.name for s in base.species)
    seed = c.integer(("seed",), top.get("seed", 0), low=0, high=2**63 - 1)
    replicates = c.integer(("replicates",), top.get("replicates", 1), low=1, high=MAX_REPLICATES)

    names_seen: dict[str, Path] = {}
    #: Every value of a section parameter, canonical, and where it is written.
    named: dict[str, list[tuple[Path, Any]]] = {}

    def note(p: ParamDef, path: Path, value: Any) -> Any:
        if p.section:
            named.setdefault(p.name, []).append((path, value))
        return value

    def param(section: str, key: Any) -> ParamDef:
        path: Path = (section, key)
        key = canonical_name(key)
        if key not in PARAMETERS:
            raise c.fail(
                path,
                f"unknown parameter {key!r} (parameters: "
                f"{', '.join(PARAMETERS)}){hint(key, list(PARAMETERS))}",
            )
        if key in names_seen:
            raise c.fail(
                path,
                f"parameter {key!r} is already given in "
                f"'{names_seen[key][0]}'; name each parameter once",
            )
        names_seen[key] = path
        return PARAMETERS[key]

    fixed: dict[str, Any] = {}
    for key, value in _section(c, top, "fixed").items():
        p = param("fixed", key)
        fixed[p.name] = note(p, ("fixed", key), p.check(c, ("fixed", key), value, species))

    grid: dict[str, list[Any]] = {}
    for key, value in _section(c, top, "grid").items():
        p = param("grid", key)
        items = c.sequence(("grid", key), value, min_len=1, max_len=MAX_RUNS)
        grid[p.name] = [
            note(p, ("grid", key, i), p.check(c, ("grid", key, i), v, species))
            for i, v in enumerate(items)
        ]

    sample: dict[str, tuple[str, list[Any]]] = {}
    samples = 0
    raw = _section(c, top, "sample")
    if raw:
        if "samples" not in raw:
            raise c.fail(("sample",), "missing required key 'samples' (how many draws)")
        samples = c.integer(("sample", "samples"), raw["samples"], low=1, high=MAX_SAMPLES)
        for key, value in raw.items():
            if key != "samples":
                sp = param("sample", key)
                sample[sp.name] = _distribution(c, sp, value, species, key)
                for i, v in enumerate(sample[sp.name][1]):  # choices, or both ends
                    note(sp, ("sample", key, sample[sp.name][0], i), v)
        if not sample:
            raise c.fail(("sample",), "names no parameter to sample")

    _check_starts(c, {**START_DEFAULTS, **fixed}, grid, sample, names_seen)
    check_sections(c, base, named, min(_team_sizes(len(base.team), fixed, grid, sample)))

    metrics: tuple[str, ...] = tuple(METRICS)
    if "metrics" in top:
        items = c.sequence(("metrics",), top["metrics"], min_len=1, max_len=len(METRICS))
        chosen = [c.string(("metrics", i), m, tuple(METRICS)) for i, m in enumerate(items)]
        metrics = tuple(m for m in METRICS if m in chosen)
    trajectories = c.boolean(("trajectories",), top.get("trajectories", False))

    n_runs = replicates * max(samples, 1) * math.prod(len(v) for v in grid.values())
    if n_runs > MAX_RUNS:
        raise c.fail((), f"the study has {n_runs} runs; at most {MAX_RUNS} are allowed")
    return Study(
        name,
        description,
        base_name,
        base,
        seed,
        replicates,
        fixed,
        grid,
        sample,
        samples,
        metrics,
        trajectories,
        source,
        text,
    )


def load_study(path: str | FilePath) -> Study:
    """Read and validate a study file.

    Raises
    ------
    ScenarioError
        The file cannot be read, or its content (or its base scenario) is invalid.
    """
    p = FilePath(path)
    if not p.is_file():
        raise ScenarioError("no such study file" if not p.exists() else "is not a file", str(p))
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ScenarioError("is not UTF-8 text", str(p)) from None
    except OSError as exc:
        raise ScenarioError(f"cannot be read: {exc.strerror}", str(p)) from None
    return study_from_text(text, str(p), p.parent)


def _section(c: Check, top: dict[str, Any], name: str) -> dict[str, Any]:
    value = top.get(name, {})
    if not isinstance(value, dict):
        raise c.fail((name,), f"expected a mapping of parameters, found {describe_value(value)}")
    return value


def _load_base(c: Check, name: str, folder: FilePath | None) -> Scenario:
    local = (folder / name) if folder is not None else FilePath(name)
    try:
        if local.is_file():
            base = load_scenario(local)
        elif name in builtin_names():
            base = load_scenario(name)
        else:
            raise c.fail(
                ("base",),
                f"no scenario file {str(local)!r} and no built-in scenario "
                f"{name!r} (built-in: {', '.join(builtin_names())})",
            )
        base.world  # noqa: B018 - build and check the world now, not in every worker
    except ScenarioError as exc:
        if exc.where is not None and exc.where.startswith(c.loc.source):
            raise
        raise c.fail(("base",), f"base scenario is invalid: {exc}") from None
    return base


def _distribution(
    c: Check, p: ParamDef, value: Any, species: tuple[str, ...], written: str
) -> tuple[str, list[Any]]:
    path: Path = ("sample", written)
    if not isinstance(value, dict) or len(value) != 1:
        raise c.fail(
            path,
            f"expected one distribution ({', '.join(DISTRIBUTIONS)}) as "
            f"{{kind: [arguments]}}, found {describe_value(value)}",
        )
    ((dist, args),) = value.items()
    dpath: Path = (*path, dist)
    c.string(dpath, dist, DISTRIBUTIONS)
    if dist == "choice":
        items = c.sequence(dpath, args, min_len=1, max_len=MAX_RUNS)
        return dist, [p.check(c, (*dpath, i), v, species) for i, v in enumerate(items)]
    numeric = p.column in _NUMERIC or p.name == "alpha"
    if not numeric or (dist == "integers") != (p.column == "int"):
        want = "integers" if p.column == "int" else "uniform or loguniform"
        if not numeric:
            want = "choice"
        raise c.fail(dpath, f"parameter {p.name!r} cannot be drawn from {dist!r}; use {want}")
    lo, hi = c.sequence(dpath, args, min_len=2, max_len=2)
    low, high = (c.number((*dpath, i), v) for i, v in enumerate((lo, hi)))
    if not low < high if dist != "integers" else not low <= high:
        raise c.fail(dpath, f"expected [low, high] with low < high, found {args!r}")
    if dist == "loguniform" and low <= 0:
        raise c.fail((*dpath, 0), f"loguniform needs low > 0, found {lo!r}")
    for i, v in enumerate((lo, hi)):  # both ends valid, so every draw is
        p.check(c, (*dpath, i), v, species)
    if dist == "integers":
        return dist, [int(low), int(high)]
    return dist, [low, high]


def _team_sizes(
    base: int,
    fixed: dict[str, Any],
    grid: dict[str, list[Any]],
    sample: dict[str, tuple[str, list[Any]]],
) -> list[int]:
    """The team sizes the runs may start with (of a sampled size, its smallest); without
    ``team_size`` the base team's (which ``starts: base`` needs)."""
    if "team_size" in fixed:
        return [fixed["team_size"]]
    if "team_size" in grid:
        return list(grid["team_size"])
    if "team_size" in sample:
        dist, args = sample["team_size"]
        return list(args) if dist == "choice" else [args[0]]
    return [base]


def _check_starts(
    c: Check,
    fixed: dict[str, Any],
    grid: dict[str, list[Any]],
    sample: dict[str, tuple[str, list[Any]]],
    where: dict[str, Path],
) -> None:
    """The base team's starts fix its size and mix: refuse studies that also vary them."""
    base_named = (
        fixed["starts"] == "base"
        or "base" in grid.get("starts", [])
        or ("base" in sample.get("starts", ("", []))[1])
    )
    if not base_named:
        return
    for key in ("team_size", "mix"):
        if key in where:
            raise c.fail(
                where[key],
                f"{key!r} cannot be set with 'starts: base' (the base "
                "team fixes the team); use 'starts: random'",
            )
