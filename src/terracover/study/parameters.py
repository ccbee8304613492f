"""The parameters a study may set or vary: the team's, whole sections, every setting.

The team parameters (``team_size``, ``mix``, ``starts``...) are declared here; the sections a
study may give anew (``schedule``, ``density``) and the moving density's speed are in
:mod:`terracover.study.sections`; every other parameter is a setting of the scenario's
``controller``, ``filter``, ``simulation``, ``mission``, ``events`` or ``dynamics`` (but
``events.density``), derived from its declaration (:mod:`terracover.settings`) and checked by
the scenario reader's own checks. A parameter is named by the setting's alias where it has one
(``speed_limit``), else by its path (``filter.margin``); the path names it too.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from terracover.errors import ScenarioError
from terracover.scenario import LIMITS
from terracover.scenario.keys import VARIANTS, SettingPath, setting_paths
from terracover.scenario.reader import Reader
from terracover.scenario.yamlsource import Located, Path
from terracover.settings import describe_value, hint, variant_data

if TYPE_CHECKING:
    from terracover.scenario import Scenario

__all__ = [
    "DYNAMICS",
    "PARAMETERS",
    "START_DEFAULTS",
    "Check",
    "Checker",
    "ParamDef",
    "canonical_name",
    "param_label",
    "parameter_table",
    "rebuild_parameters",
]

#: Robot dynamics a study may name (the kinds of the scenario's ``dynamics``).
DYNAMICS: tuple[str, ...] = tuple(c.kind for c in VARIANTS["dynamics"])


class Check:
    """Typed checks of located values; every failure is a located :class:`ScenarioError`.

    ``base`` is the study's base scenario, once read: sections are read against it.
    """

    def __init__(self, located: Located, base: Scenario | None = None) -> None:
        self.loc = located
        self.base = base

    def fail(self, path: Path, message: str) -> ScenarioError:
        return self.loc.error(path, message)

    def table(
        self, path: Path, value: Any, required: Sequence[str], optional: Sequence[str]
    ) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(path, f"expected a mapping (key: value), found {describe_value(value)}")
        allowed = [*required, *optional]
        for key in value:
            if key not in allowed:
                raise self.fail((*path, key), f"unknown key {key!r}{hint(key, allowed)}")
        for key in required:
            if key not in value:
                raise self.fail(path, f"missing required key {key!r}")
        return value

    def number(
        self, path: Path, value: Any, *, low: float | None = None, open_: bool = False
    ) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(path, f"expected a number, found {describe_value(value)}")
        try:
            x = float(value)
        except OverflowError:
            raise self.fail(path, f"number {value} is too large") from None
        if not math.isfinite(x):
            raise self.fail(path, f"expected a finite number, found {value!r}")
        if low is not None and (x <= low if open_ else x < low):
            raise self.fail(path, f"must be {'>' if open_ else '>='} {low:g}, found {value!r}")
        return x

    def integer(self, path: Path, value: Any, *, low: int, high: int) -> int:
        x = self.number(path, value)
        if not x.is_integer():
            raise self.fail(path, f"expected an integer, found {value!r}")
        n = value if isinstance(value, int) else int(x)  # large seeds must not go via float
        if not low <= n <= high:
            raise self.fail(path, f"must be an integer from {low} to {high}, found {value!r}")
        return n

    def string(self, path: Path, value: Any, choices: Sequence[str] | None = None) -> str:
        if not isinstance(value, str):
            raise self.fail(path, f"expected a string, found {describe_value(value)}")
        if choices is not None and value not in choices:
            raise self.fail(
                path,
                f"expected one of {', '.join(choices)}, found {value!r}{hint(value, choices)}",
            )
        return value

    def boolean(self, path: Path, value: Any) -> bool:
        if not isinstance(value, bool):
            raise self.fail(path, f"expected true or false, found {describe_value(value)}")
        return value

    def sequence(self, path: Path, value: Any, *, min_len: int, max_len: int) -> list[Any]:
        if not isinstance(value, list):
            raise self.fail(path, f"expected a list, found {describe_value(value)}")
        if not min_len <= len(value) <= max_len:
            raise self.fail(path, f"expected {min_len} to {max_len} entries, found {len(value)}")
        return value


#: ``check(c, path, value, species) -> canonical value``
Checker = Callable[[Check, Path, Any, tuple[str, ...]], Any]


@dataclass(frozen=True)
class ParamDef:
    """One parameter a study may set or vary.

    Attributes
    ----------
    name : str
    column : {"int", "float", "str", "bool"}
        Its column type in the results table (mappings are written as labels).
    team : bool
        It shapes the team or its start positions, so it feeds the run's seed.
    section : bool
        It gives a whole section anew (``schedule``, ``density``, ``density.speed``: see
        :mod:`terracover.study.sections`).
    doc : str
    check : callable
        Validates a value and returns it in canonical form (floats as floats, and so on).
    """

    name: str
    column: str
    team: bool
    doc: str
    check: Checker = field(repr=False)
    #: The scenario setting it changes (``filter.speed_limit``); empty for team parameters.
    path: str = ""
    #: Team parameters: the type and unit in words, for the documentation's table.
    type_text: str = ""
    unit: str = ""
    section: bool = False


def _float(low: float | None = None, open_: bool = False) -> Checker:
    return lambda c, p, v, sp: c.number(p, v, low=low, open_=open_)


def _int(low: int, high: int) -> Checker:
    return lambda c, p, v, sp: c.integer(p, v, low=low, high=high)


def _choice(choices: Sequence[str]) -> Checker:
    return lambda c, p, v, sp: c.string(p, v, choices)


def _check_mix(c: Check, path: Path, value: Any, species: tuple[str, ...]) -> dict[str, float]:
    if not isinstance(value, dict) or not value:
        raise c.fail(
            path, f"expected a mapping of species to weights, found {describe_value(value)}"
        )
    out: dict[str, float] = {}
    for name, w in value.items():
        if name not in species:
            raise c.fail(
                (*path, name),
                f"unknown species {name!r} (species: {', '.join(species)}){hint(name, species)}",
            )
        out[name] = c.number((*path, name), w, low=0.0)
    if sum(out.values()) <= 0:
        raise c.fail(path, "the weights of a mix must not all be zero")
    return {s: out[s] for s in species if s in out}  # base species order: a stable label


_PARAMS = (
    ParamDef(
        "team_size",
        "int",
        True,
        "robots in the team (random starts)",
        _int(1, LIMITS["robots"]),
        type_text=f"integer, 1 to {LIMITS['robots']}",
    ),
    ParamDef(
        "mix",
        "str",
        True,
        "species weights, e.g. {rabbit: 3, turtle: 7}; robots per species are "
        "team_size * weight / total, rounded by largest remainder",
        _check_mix,
        type_text="mapping of species to weight >= 0",
    ),
    ParamDef(
        "starts",
        "str",
        True,
        "'random' valid starts, or the base team's own ('base': positions, headings and own "
        "gains; then team_size and mix cannot be set). Random starts face +x (heading 0).",
        _choice(("random", "base")),
        type_text="`random` \\| `base`",
    ),
    ParamDef(
        "start_margin",
        "float",
        True,
        "a random start lies at least this far inside its accessible domain",
        _float(0.0),
        type_text="number ≥ 0",
        unit="m",
    ),
    ParamDef(
        "min_separation",
        "float",
        True,
        "random starts are at least this far apart",
        _float(0.0),
        type_text="number ≥ 0",
        unit="m",
    ),
)

_COLUMNS = {"number": "float", "integer": "int", "boolean": "bool"}


def _setting_check(sp: SettingPath) -> Checker:
    """The scenario reader's own check of a setting, on a value of a study file."""
    key = sp.key

    def check(c: Check, path: Path, value: Any, species: tuple[str, ...]) -> Any:
        r = Reader(c.loc)
        if sp.path == "dynamics" and isinstance(value, str):
            return r.choice(path, value, key.choices)  # a kind's name, as in a scenario
        if key.kind == "variant" or sp.path == "dynamics":
            family = key.ref or "dynamics"
            if family == "alpha" and not isinstance(value, dict):  # the cubic's coefficient
                value = {"kind": "cubic", "coefficient": value}
            return variant_data(r.variant(path, value, family, key.choices))
        return r.check(path, value, key)

    return check


def _setting_params() -> tuple[ParamDef, ...]:
    """One parameter per scalar or variant setting of the scenario, named by its alias."""
    out: dict[str, ParamDef] = {}
    for sp in setting_paths().values():
        if sp.key.kind not in (*_COLUMNS, "choice", "variant") or sp.path in out:
            continue
        if sp.key.kind == "variant" and sp.key.ref not in VARIANTS:
            continue  # a density (events.density): set in the base scenario, not varied
        name = sp.key.alias or sp.path
        column = _COLUMNS.get(sp.key.kind, "str")
        unit = f" ({sp.key.unit})" if sp.key.unit else ""
        out[sp.path] = ParamDef(name, column, False, sp.key.doc + unit, _setting_check(sp), sp.path)
    return tuple(out.values())


#: Every parameter by its name: the team parameters above, the sections
#: (:mod:`terracover.study.sections`), then every setting of the scenario's ``controller``,
#: ``filter``, ``simulation``, ``mission``, ``events`` and ``dynamics`` (``speed_limit``,
#: ``filter.margin``...), derived from their declarations.
PARAMETERS: dict[str, ParamDef] = {}
#: A setting's path names its parameter too: ``filter.speed_limit`` is ``speed_limit``.
_BY_PATH: dict[str, str] = {}


def rebuild_parameters() -> None:
    """(Re)derive :data:`PARAMETERS` in place from the settings' declarations."""
    from terracover.study.sections import SECTION_PARAMS

    PARAMETERS.clear()
    PARAMETERS.update({p.name: p for p in (*_PARAMS, *SECTION_PARAMS, *_setting_params())})
    _BY_PATH.clear()
    _BY_PATH.update({p.path: p.name for p in PARAMETERS.values() if p.path})


rebuild_parameters()

#: Defaults of the start parameters (the other parameters default to the base scenario).
START_DEFAULTS: dict[str, Any] = {"starts": "random", "start_margin": 0.05, "min_separation": 0.1}


def parameter_table() -> str:
    """The table of every study parameter in ``docs/studies.md`` (a test keeps the two equal).

    The settings' rows come from their declarations; a parameter named by its alias is also
    accepted under its path. Regenerate the docs with
    ``python -m terracover.doctables docs/studies.md``.
    """
    from terracover.scenario.jsonschema import type_text

    rows = ["| parameter | type | unit | meaning |", "|---|---|---|---|"]
    for p in PARAMETERS.values():
        if p.path:
            key = setting_paths()[p.path].key
            also = f" (`{p.path}`)" if p.name != p.path else ""
            rows.append(f"| `{p.name}` | {type_text(key)} | {key.unit or '—'} | {key.doc}{also} |")
        else:
            rows.append(f"| `{p.name}` | {p.type_text} | {p.unit or '—'} | {p.doc} |")
    return "\n".join(rows)


def param_label(name: str, value: Any) -> Any:
    """A parameter's value as it appears in the results table (mappings become labels).

    Examples
    --------
    >>> param_label("mix", {"rabbit": 2.0, "turtle": 8.0})
    'rabbit=2,turtle=8'
    >>> param_label("alpha", {"kind": "cubic", "coefficient": 100.0})
    'cubic(100)'
    >>> param_label("schedule", [{"time": 8.0, "fail": 3}])
    'fail 3 at 8 s'
    """
    if name in ("schedule", "density"):
        from terracover.study.sections import section_label

        return section_label(name, value)
    if name == "mix":
        return ",".join(f"{s}={w:g}" for s, w in value.items())
    if isinstance(value, dict) and "kind" in value:  # a variant: its kind and its settings
        args = ",".join(f"{v:g}" for k, v in value.items() if k != "kind")
        return f"{value['kind']}({args})"
    return value


def canonical_name(name: str) -> str:
    """The parameter a name means: a setting's path names the same one as its alias."""
    return _BY_PATH.get(name, name)
