"""The package's exceptions: every error terracover raises is a :class:`TerracoverError`.

The hierarchy is small on purpose (like qpsolvers'): callers catch one base class, the CLI maps
each kind to an exit code, and no backend's own exception leaks out raw.
"""

from __future__ import annotations

from typing import Any


class TerracoverError(Exception):
    """Base class of every error raised by terracover."""


class ArgumentError(TerracoverError, ValueError):
    """A function or class of the API called with a value it cannot take.

    Raised for misuse of the Python API (``FilterConfig(speed_limit=-1)``, positions of the
    wrong shape); values read from a file raise :class:`ScenarioError` instead, located there.

    ``message`` is the text alone, as for :class:`ScenarioError`, so that a reader of a file
    that builds objects from its values can locate the message at its own key.
    """

    def __init__(self, message: str) -> None:
        self.message = message
        super().__init__(message)


class ExpressionError(TerracoverError, ValueError):
    """An inequality or expression string that the whitelisted parser refuses."""


class ScenarioError(TerracoverError, ValueError):
    """A scenario, team file or configuration value that is malformed or inconsistent.

    ``where`` names the location (``file:line:col`` and/or a key path such as
    ``team[3].position``) so that the message can point at the problem.
    """

    def __init__(self, message: str, where: str | None = None) -> None:
        self.message = message
        self.where = where
        super().__init__(f"{where}: {message}" if where else message)

    def __reduce__(self) -> tuple[Any, ...]:
        # Rebuilt from the fields, so that a copy sent between processes keeps them.
        return (type(self), (self.message, self.where))


class TerrainError(TerracoverError, ValueError):
    """Terrains that overlap, leave a hole, are empty, or cannot give a barrier.

    The fields say where the problem is, so that a scenario can point at its key without
    reading the message: ``terrain`` the terrain's name, ``region`` the index of its region
    (``None``: the whole terrain), and ``key`` the terrain's key at fault (``"regions"``,
    ``"rest"``, ``"map"``), where one is.
    """

    def __init__(
        self,
        message: str,
        *,
        terrain: str | None = None,
        region: int | None = None,
        key: str | None = None,
    ) -> None:
        self.message = message
        self.terrain = terrain
        self.region = region
        self.key = key
        super().__init__(message)

    def __reduce__(self) -> tuple[Any, ...]:
        fields = {"terrain": self.terrain, "region": self.region, "key": self.key}
        return (_rebuild, (type(self), (self.message,), fields))


class PlacementError(TerracoverError, ValueError):
    """A robot outside the arena, on a terrain its species cannot use, or of an unknown species.

    ``robot`` is the row of the offending robot in the team.
    """

    def __init__(self, message: str, robot: int | None = None) -> None:
        self.robot = robot
        super().__init__(message)

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (str(self), self.robot))


class PartitionError(TerracoverError, RuntimeError):
    """The partition could not be computed (a geometry backend failed)."""


class SafetyFilterError(TerracoverError, RuntimeError):
    """The safety-filter QP is infeasible or its solver failed.

    ``problem`` carries the QP that failed (a :class:`terracover.control.qp.QP` or a dict of
    arrays) so that it can be inspected or re-solved.
    """

    def __init__(self, message: str, problem: Any = None) -> None:
        self.problem = problem
        super().__init__(message)

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (str(self), self.problem))


class OutputError(TerracoverError, OSError):
    """An output folder that would be overwritten, or a write that failed."""


class StudyError(TerracoverError):
    """A study that cannot run as asked: no scheduler, a folder of another kind, a lost run."""


def _rebuild(cls: type[TerrainError], args: tuple[str], fields: dict[str, Any]) -> TerrainError:
    """Unpickle an error whose fields are keyword-only."""
    return cls(*args, **fields)
