"""The coverage controller, paper eq. (3): ``u_i = -k_i (p_i - c_i)``."""

from __future__ import annotations

from dataclasses import dataclass
from numbers import Integral

import numpy as np
from numpy.typing import ArrayLike, NDArray

from terracover.errors import ArgumentError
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
    communication_radius: float | None = setting(
        None,
        "Each robot hears only the robots within this distance and its cell is cut to the disc "
        "of half this radius around it (the r-limited cells: a decentralised controller); none "
        "for the centralised partition.",
        unit="m",
        kind="number",
        positive=True,
        maximum=1e6,
        alias="communication_radius",
    )

    def __post_init__(self) -> None:
        validate(self)


def gains(k: ArrayLike, n: int) -> NDArray[np.float64]:
    """Per-robot gains ``(n,)`` from a scalar or an ``(n,)`` array; each finite and >= 0.

    Raises
    ------
    ArgumentError
        ``k`` not numbers, of another shape, or with a gain that is negative or not finite.

    Examples
    --------
    >>> gains(2.0, 3).tolist()
    [2.0, 2.0, 2.0]
    """
    if isinstance(n, bool) or not isinstance(n, Integral) or n < 0:
        raise ArgumentError(f"the number of robots must be an integer >= 0, got {n!r}")
    try:
        arr = np.asarray(k, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ArgumentError(f"gains must be a number or one per robot ({n}): {exc}") from None
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ArgumentError(f"gains must be a number or one per robot ({n}), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        bad = int(np.flatnonzero(~(np.isfinite(arr) & (arr >= 0)))[0])
        raise ArgumentError(f"gain of robot {bad} must be finite and >= 0, got {arr[bad]!r}")
    return arr


def coverage_input(partition: Partition, k: ArrayLike) -> NDArray[np.float64]:
    """``u_hat_i = -k_i (p_i - c_i)`` for every robot, ``(n, 2)`` (paper, eq. 3).

    The paper scales the gradient ``2 m_i (p_i - c_i)`` by ``k_i / (2 m_i)``; a robot whose cell
    has no mass has ``c_i = p_i`` and stays still.

    Raises
    ------
    ArgumentError
        ``partition`` not a :class:`Partition`, or ``k`` not one finite gain >= 0 per robot
        (a float ``(n,)`` array is taken as checked, as :func:`gains` returns it).
    """
    if not isinstance(partition, Partition):
        raise ArgumentError(f"partition must be a Partition, got {type(partition).__name__}")
    n = len(partition.positions)
    # Gains checked once (Controller does, with gains()) pass as they are: this runs every step.
    if isinstance(k, np.ndarray) and k.dtype == np.float64 and k.shape == (n,):
        ks: NDArray[np.float64] = k
    else:
        ks = gains(k, n)
    return -ks[:, None] * (partition.positions - partition.centroid)
