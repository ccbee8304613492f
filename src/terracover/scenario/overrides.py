"""Settings changed by path: what a study's parameters and :func:`terracover.simulate`'s
overrides do to a scenario.

A setting is named by its path in the scenario file (``filter.speed_limit``,
``filter.alpha.coefficient``, ``dynamics.lookahead``) or by its short alias (``speed_limit``,
see :func:`terracover.scenario.keys.setting_paths`). Values are given as in a file
(``{kind: linear, gamma: 2}``, ``"unicycle"``) or as runtime objects (``Linear(2)``); each is
checked by its declaration, and a refused value or an unknown name raises
:class:`~terracover.errors.ArgumentError`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from terracover.errors import ArgumentError
from terracover.scenario.keys import CONFIGS, SECTIONS, VARIANTS, SettingPath, setting_paths
from terracover.settings import Invalid, Key, SettingError, check, hint

__all__ = ["apply_settings", "variant_object"]


def apply_settings(configs: dict[str, Any], changes: Mapping[str, Any]) -> dict[str, Any]:
    """``configs`` (``{"controller": ..., "filter": ..., "simulation": ..., "dynamics": ...}``)
    with ``changes`` applied; shorter paths first, so that ``dynamics`` picks the kind that
    ``dynamics.lookahead`` then tunes.

    Examples
    --------
    >>> from terracover.control.filter import FilterConfig
    >>> out = apply_settings({"filter": FilterConfig()}, {"speed_limit": 0.1})
    >>> out["filter"].speed_limit
    0.1
    """
    paths = setting_paths()
    out = dict(configs)
    resolved = []
    for name, value in changes.items():
        if name not in paths:
            raise ArgumentError(f"unknown setting {name!r}{hint(name, list(paths))}")
        resolved.append((paths[name], value))
    for sp, value in sorted(resolved, key=lambda item: item[0].path.count(".")):
        _apply(out, sp, value)
    return out


def _apply(out: dict[str, Any], sp: SettingPath, value: Any) -> None:
    parts = sp.path.split(".")
    if sp.path == "dynamics":
        out["dynamics"] = variant_object("dynamics", value, sp.path)
        return
    if parts[0] == "dynamics":  # a setting of one kind of dynamics
        out["dynamics"] = _replace(out["dynamics"], sp, value, f"dynamics.{parts[1]}")
        return
    attr = CONFIGS[parts[0]][0]
    if len(parts) == 3:  # a setting of a variant inside a section (filter.alpha.gamma)
        holder = getattr(out[attr], parts[1])
        inner = _replace(holder, sp, value, sp.path)
        out[attr] = dataclasses.replace(out[attr], **{parts[1]: inner})
        return
    key = sp.key
    if key.kind == "variant":
        value = variant_object(key.ref, value, sp.path)
    out[attr] = _replace(out[attr], sp, value, sp.path, variant=key.kind == "variant")


def _replace(obj: Any, sp: SettingPath, value: Any, where: str, *, variant: bool = False) -> Any:
    if sp.section not in CONFIGS:  # a setting of one kind: the object must be of that kind
        family, kind = sp.section.split(".", 1)
        if obj.kind != kind:
            raise ArgumentError(f"{where}: a setting of {kind} {family}, found {obj.kind}")
    key = sp.key
    if not variant:
        value = _checked(key, value, where)
    try:
        return dataclasses.replace(obj, **{key.field: value})
    except SettingError as exc:  # a check across settings
        raise ArgumentError(f"{where}: {exc.reason}") from None


def _checked(key: Key, value: Any, where: str) -> Any:
    try:
        return check(key, value)
    except Invalid as exc:
        raise ArgumentError(f"{where}: {exc}") from None


def variant_object(family: str, value: Any, where: str) -> Any:
    """The object of a variant family from an object, a kind name or ``{kind: ..., ...}``."""
    classes = tuple(VARIANTS[family])
    if isinstance(value, classes):
        return value
    kinds = [c.kind for c in classes]
    data = {"kind": value} if isinstance(value, str) else value
    if not isinstance(data, Mapping) or "kind" not in data:
        raise ArgumentError(
            f"{where}: expected one of {', '.join(kinds)} (or a mapping with its kind), "
            f"found {value!r}"
        )
    kind = _checked(Key("kind", "choice", "", choices=tuple(kinds)), data["kind"], f"{where}.kind")
    cls = classes[kinds.index(kind)]
    section = SECTIONS[f"{family}.{kind}"]
    kwargs = {}
    for name, v in data.items():
        if name == "kind":
            continue
        if name not in section.allowed:
            raise ArgumentError(
                f"{where}: unknown key {name!r} of {kind} (allowed: "
                f"{', '.join(section.allowed)}){hint(name, section.allowed)}"
            )
        key = section.key(name)
        kwargs[key.field] = _checked(key, v, f"{where}.{name}")
    return cls(**kwargs)
