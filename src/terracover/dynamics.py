"""Robot dynamics. The paper's robots are single integrators, ``dp/dt = u``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["SingleIntegrator"]


@dataclass(frozen=True)
class SingleIntegrator:
    """``dp_i/dt = u_i``, integrated by one forward-Euler step (paper, Section III).

    Examples
    --------
    >>> SingleIntegrator().step(np.zeros((1, 2)), np.array([[1.0, 0.0]]), 0.5).tolist()
    [[0.5, 0.0]]
    """

    def step(
        self, positions: NDArray[np.float64], u: NDArray[np.float64], dt: float
    ) -> NDArray[np.float64]:
        """Positions after one step of length ``dt``."""
        return positions + dt * u
