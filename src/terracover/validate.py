"""Small checks of configuration values where they enter, raising the package's own errors."""

from __future__ import annotations

import math

from terracover.errors import ScenarioError

__all__ = ["positive_number"]


def positive_number(value: float, what: str) -> float:
    """``value`` as a float if it is a finite number > 0, else a ScenarioError naming ``what``.

    Examples
    --------
    >>> positive_number(2, "gain")
    2.0
    """
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ScenarioError(f"{what} must be a finite number, got {value!r}")
    if value <= 0:
        raise ScenarioError(f"{what} must be positive, got {value!r}")
    return float(value)
