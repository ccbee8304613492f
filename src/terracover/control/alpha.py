"""Extended class-K functions ``alpha`` of the barrier condition ``dh/dt >= -alpha(h)``.

Each kind is a variant of the scenario's ``filter.alpha`` (``{kind: cubic, coefficient: 100}``);
its settings are declared on its fields (:mod:`terracover.settings`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from terracover.settings import setting, validate

__all__ = ["Alpha", "Cubic", "Linear"]


@dataclass(frozen=True)
class Alpha:
    """Base class: ``alpha(h)`` for an array of barrier values."""

    #: The variant's name in a scenario file (``filter.alpha.kind``).
    kind: ClassVar[str] = ""

    def __post_init__(self) -> None:
        validate(self)

    def __call__(self, h: NDArray[np.float64]) -> NDArray[np.float64]:
        raise NotImplementedError


@dataclass(frozen=True)
class Cubic(Alpha):
    """``alpha(h) = c h^3``; the paper uses ``c = 100`` (Section V).

    Examples
    --------
    >>> Cubic()(np.array([0.1, -0.1])).round(6).tolist()
    [0.1, -0.1]
    """

    kind: ClassVar[str] = "cubic"

    coefficient: float = setting(100.0, "The coefficient.", unit="1/(s h^2)", positive=True)

    def __call__(self, h: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.coefficient * np.asarray(h, dtype=float) ** 3


@dataclass(frozen=True)
class Linear(Alpha):
    """``alpha(h) = gamma h``.

    Examples
    --------
    >>> Linear(2.0)(np.array([0.5])).tolist()
    [1.0]
    """

    kind: ClassVar[str] = "linear"

    gamma: float = setting(1.0, "The slope.", unit="1/s", positive=True)

    def __call__(self, h: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.gamma * np.asarray(h, dtype=float)
