"""Extended class-K functions ``alpha`` of the barrier condition ``dh/dt >= -alpha(h)``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from terracover.validate import positive_number

__all__ = ["Alpha", "Cubic", "Linear"]


@dataclass(frozen=True)
class Alpha:
    """Base class: ``alpha(h)`` for an array of barrier values."""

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

    coefficient: float = 100.0

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "coefficient", positive_number(self.coefficient, "alpha coefficient")
        )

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

    gamma: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "gamma", positive_number(self.gamma, "alpha gamma"))

    def __call__(self, h: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.gamma * np.asarray(h, dtype=float)
