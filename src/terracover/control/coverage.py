"""The coverage controller, paper eq. (3): ``u_i = -k_i (p_i - c_i)``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from terracover.errors import ScenarioError
from terracover.partition.base import Partition
from terracover.settings import setting, validate

__all__ = ["ControllerConfig", "coverage_input", "gains"]


@dataclass(frozen=True)
class ControllerConfig:
    """The coverage controller's settings (the ``controller`` section of a scenario).

    Examples
    --------
    >>> ControllerConfig(gain=3).gain
    3.0
    """

    gain: float = setting(1.0, "The gain k.", unit="1/s", positive=True, alias="gain")

    def __post_init__(self) -> None:
        validate(self)


def gains(k: ArrayLike, n: int) -> NDArray[np.float64]:
    """Per-robot gains ``(n,)`` from a scalar or an ``(n,)`` array; each finite and >= 0.

    Examples
    --------
    >>> gains(2.0, 3).tolist()
    [2.0, 2.0, 2.0]
    """
    arr = np.asarray(k, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ScenarioError(f"gains must be a number or one per robot ({n}), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        bad = int(np.flatnonzero(~(np.isfinite(arr) & (arr >= 0)))[0])
        raise ScenarioError(f"gain of robot {bad} must be finite and >= 0, got {arr[bad]!r}")
    return arr


def coverage_input(partition: Partition, k: NDArray[np.float64]) -> NDArray[np.float64]:
    """``u_hat_i = -k_i (p_i - c_i)`` for every robot, ``(n, 2)`` (paper, eq. 3).

    The paper scales the gradient ``2 m_i (p_i - c_i)`` by ``k_i / (2 m_i)``; a robot whose cell
    has no mass has ``c_i = p_i`` and stays still.
    """
    return -k[:, None] * (partition.positions - partition.centroid)
