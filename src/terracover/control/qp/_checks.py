"""Checks and array helpers of the batched and the coupled QPs (data is validated once)."""

from __future__ import annotations

from numbers import Real
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from terracover.errors import ArgumentError

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.intp]

# Two unit normals with |det| below this are treated as parallel: their intersection is skipped
# (a projection onto either line then satisfies the other to within ~1e-14 * scale anyway).
_PARALLEL_DET: Final = 64.0 * float(np.finfo(np.float64).eps)
# Robots x candidates x rows handled per chunk: keeps the (robots, candidates) temporaries in
# cache and the memory flat for n = 10,000 robots (measured best between 2**15 and 2**17).
_CHUNK_ELEMENTS: Final = 1 << 16
# How many robot indices an error message lists before eliding the rest.
_MAX_LISTED: Final = 20


def _readonly(arr: NDArray[Any]) -> NDArray[Any]:
    arr.setflags(write=False)
    return arr


def _float_array(value: Any, name: str) -> FloatArray:
    try:
        # Always a fresh copy, so that freezing it never touches the caller's array.
        return np.array(value, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:
        raise ArgumentError(f"{name} must be an array of real numbers: {exc}") from None


def _bool_array(value: Any, name: str) -> NDArray[Any]:
    try:
        return np.array(value, copy=True)
    except (TypeError, ValueError) as exc:
        raise ArgumentError(f"{name} must be an array of booleans: {exc}") from None


def _check_positive(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, Real) or not 0 < float(value) < np.inf:
        raise ArgumentError(f"{name} must be a positive finite number; got {value!r}")
    return float(value)


def _check_shape(arr: NDArray[Any], name: str, expected: tuple[int | str, ...]) -> None:
    """Raise ArgumentError unless ``arr.shape`` matches ``expected`` (strings name free sizes)."""
    ok = arr.ndim == len(expected) and all(
        isinstance(e, str) or e == s for e, s in zip(expected, arr.shape, strict=True)
    )
    if not ok:
        want = "(" + ", ".join(str(e) for e in expected) + ("," if len(expected) == 1 else "") + ")"
        raise ArgumentError(f"{name} must have shape {want}; got {arr.shape}")


def _check_finite(arr: FloatArray, name: str) -> None:
    if not np.all(np.isfinite(arr)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise ArgumentError(f"{name}{list(bad)} is not finite: {arr[bad]}")


def _format_indices(index: IntArray) -> str:
    shown = ", ".join(str(int(i)) for i in index[:_MAX_LISTED])
    more = f", ... ({index.size - _MAX_LISTED} more)" if index.size > _MAX_LISTED else ""
    return f"[{shown}{more}]"


# Reductions over a short last axis (the K <= ~10 rows of each robot), one column at a time:
# numpy reduces a short trailing axis element by element, 15x slower at 10,000 x 6 (measured
# 470 us against 31 us for the minimum); the results are the same.


def _row_min(a: FloatArray) -> FloatArray:
    """``a.min(axis=1, initial=inf)`` of an ``(n, K)`` array."""
    out = np.full(a.shape[0], np.inf)
    for j in range(a.shape[1]):
        np.minimum(out, a[:, j], out=out)
    return out


def _row_all(a: BoolArray) -> BoolArray:
    """``a.all(axis=1)`` of an ``(n, K)`` boolean array."""
    out = np.ones(a.shape[0], dtype=bool)
    for j in range(a.shape[1]):
        out &= a[:, j]
    return out


def _row_any(a: BoolArray) -> BoolArray:
    """``a.any(axis=1)`` of an ``(n, K)`` boolean array."""
    out = np.zeros(a.shape[0], dtype=bool)
    for j in range(a.shape[1]):
        out |= a[:, j]
    return out
