"""Finding and loading scenarios: a file path or the name of a built-in scenario."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from terracover.errors import ScenarioError
from terracover.scenario.schema import Scenario, parse_scenario
from terracover.scenario.yamlsource import load_yaml

__all__ = ["builtin_names", "load_scenario", "scenario_from_text"]


def builtin_names() -> list[str]:
    """Names of the scenarios shipped with terracover.

    Examples
    --------
    >>> "paper-exp2" in builtin_names()
    True
    """
    folder = resources.files("terracover.scenario") / "builtin"
    return sorted(p.name[: -len(".yaml")] for p in folder.iterdir() if p.name.endswith(".yaml"))


def scenario_from_text(text: str, source: str = "<string>") -> Scenario:
    """Parse and validate scenario YAML text."""
    return parse_scenario(load_yaml(text, source))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a scenario file, or a built-in scenario by name (``paper-exp1``, ``paper-exp2``, ...).

    Raises
    ------
    ScenarioError
        The file does not exist or cannot be read, or its content is invalid.
    """
    text_name = str(name_or_path)
    if text_name in builtin_names() and not Path(text_name).exists():
        ref = resources.files("terracover.scenario") / "builtin" / f"{text_name}.yaml"
        return scenario_from_text(ref.read_text(encoding="utf-8"), f"builtin:{text_name}")
    path = Path(name_or_path)
    if not path.exists():
        names = ", ".join(builtin_names())
        raise ScenarioError(f"no such file, and not a built-in scenario ({names})", text_name)
    if path.is_dir():
        raise ScenarioError("is a folder, not a scenario file", text_name)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ScenarioError("is not UTF-8 text", text_name) from None
    except OSError as exc:
        raise ScenarioError(f"cannot be read: {exc.strerror}", text_name) from None
    return scenario_from_text(text, text_name)
