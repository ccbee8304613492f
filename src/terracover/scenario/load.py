"""Finding and loading scenarios: a file path or the name of a built-in scenario."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from terracover.errors import ArgumentError, ScenarioError
from terracover.scenario.model import Scenario
from terracover.scenario.parse import parse_scenario
from terracover.scenario.yamlsource import dump_yaml, load_yaml

__all__ = [
    "builtin_names",
    "dump_scenario",
    "load_scenario",
    "scenario_folder",
    "scenario_from_text",
]


def builtin_names() -> list[str]:
    """Names of the scenarios shipped with terracover.

    Examples
    --------
    >>> "paper-exp2" in builtin_names()
    True
    """
    folder = resources.files("terracover.scenario") / "builtin"
    return sorted(p.name[: -len(".yaml")] for p in folder.iterdir() if p.name.endswith(".yaml"))


def scenario_from_text(text: str, source: str = "<string>", base: Path | None = None) -> Scenario:
    """Parse and validate scenario YAML text.

    The world (terrain geometry) and the team's placement are checked on first use of
    :attr:`Scenario.world` and :meth:`Scenario.locate_team`.

    Raises
    ------
    ScenarioError
        The first problem found, located as ``source:line:col: key.path``.
    """
    return parse_scenario(load_yaml(text, source), base)


def dump_scenario(scenario: Scenario) -> str:
    """The YAML text of a scenario: every key, defaults included, in the documented order.

    Loading the text gives the same scenario: ``scenario_from_text(dump_scenario(s))`` has the
    same :meth:`~terracover.scenario.Scenario.to_data` as ``s``.

    Examples
    --------
    >>> s = load_scenario("paper-exp1")
    >>> scenario_from_text(dump_scenario(s)).to_data() == s.to_data()
    True
    """
    return dump_yaml(scenario.to_data())


def scenario_folder(source: str) -> Path:
    """The folder a scenario's map files are relative to, from its ``source``.

    A built-in's (``builtin:river``) is this installation's folder of built-ins, so that a
    study's worker finds a built-in base's maps in its own terracover; a file's is its folder.

    Examples
    --------
    >>> (scenario_folder("builtin:river") / "river.yaml").is_file()
    True
    >>> scenario_folder("/data/site/lake.yaml").as_posix()
    '/data/site'
    """
    if source.startswith("builtin:"):
        return Path(str(resources.files("terracover.scenario") / "builtin"))
    return Path(source).resolve().parent


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a scenario file, or a built-in scenario by name (``paper-exp1``, ``paper-exp2``, ...).

    Raises
    ------
    ScenarioError
        The file does not exist or cannot be read, or its content is invalid.
    """
    if not isinstance(name_or_path, str | Path):
        raise ArgumentError(
            f"load_scenario takes a file path or a built-in name, got {type(name_or_path).__name__}"
        )
    text_name = str(name_or_path)
    if text_name in builtin_names() and not Path(text_name).exists():
        ref = resources.files("terracover.scenario") / "builtin" / f"{text_name}.yaml"
        source = f"builtin:{text_name}"
        return scenario_from_text(ref.read_text(encoding="utf-8"), source, scenario_folder(source))
    path = Path(name_or_path)
    if not path.exists():
        from terracover.settings import hint

        names = ", ".join(builtin_names())
        raise ScenarioError(
            f"no such file, and not a built-in scenario ({names})"
            + hint(path.stem if path.suffix in (".yaml", ".yml") else text_name, builtin_names()),
            text_name,
        )
    if path.is_dir():
        raise ScenarioError("is a folder, not a scenario file", text_name)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ScenarioError("is not UTF-8 text", text_name) from None
    except OSError as exc:
        raise ScenarioError(f"cannot be read: {exc.strerror}", text_name) from None
    return scenario_from_text(text, text_name, path.resolve().parent)
