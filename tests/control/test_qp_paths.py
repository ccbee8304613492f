"""The batched QP's shortcuts give what its enumeration gives, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import terracover.control.qp.batch as batch
from terracover.control.qp import build_batch_qp, solve_batch


def random_batch(seed: int, n: int = 400, k: int = 5, near: bool | str = False):
    """Rows through random points near the speed circle (``near``: through the scaled target;
    ``"foot"``: the first row cuts the target off, the others pass through or a hair from its
    foot point on that row)."""
    rng = np.random.default_rng(seed)
    v = rng.choice([0.2, 1.0, np.inf], size=n)
    target = rng.normal(scale=rng.choice([0.05, 0.5, 3.0], size=(n, 1)), size=(n, 2))
    normals = rng.normal(size=(n, k, 2))
    through = rng.normal(scale=0.3, size=(n, k, 2))
    if near:  # lines through, or a hair from, the target scaled onto the circle
        radius = np.where(np.isfinite(v), v, 1.0)
        on = target / np.linalg.norm(target, axis=1, keepdims=True) * radius[:, None]
        hair = rng.choice([0.0, 1e-12, 1e-9, 1e-6, 1e-4], size=(n, k, 1))
        through = on[:, None, :] + hair * normals
    if near == "foot":
        unit = normals[:, 0] / np.linalg.norm(normals[:, 0], axis=1, keepdims=True)
        depth = rng.choice([1e-11, 1e-8, 1e-3, 0.1], size=(n, 1))
        foot = target + depth * unit  # the target violates row 0 by depth
        through[:, 0] = foot
        hair = rng.choice([0.0, 1e-12, 1e-9, 1e-6, 1e-4, 0.1], size=(n, k - 1, 1))
        through[:, 1:] = foot[:, None, :] + hair * normals[:, 1:]
    b = np.einsum("nkd,nkd->nk", normals, through)
    mask = rng.random((n, k)) < 0.8
    return build_batch_qp(target, normals, b, mask=mask, speed_limit=v)


def without_shortcut(qp, monkeypatch: pytest.MonkeyPatch):
    with monkeypatch.context() as m:
        m.setattr(batch, "_on_the_circle", lambda todo, *args: todo)
        m.setattr(batch, "_on_one_line", lambda todo, *args: todo)
        return solve_batch(qp)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), near=st.sampled_from([False, True, "foot"]))
def test_the_shortcuts_change_nothing(seed: int, near: bool | str) -> None:
    qp = random_batch(seed, near=near)
    fast = solve_batch(qp)
    with pytest.MonkeyPatch.context() as mp:
        slow = without_shortcut(qp, mp)
    np.testing.assert_array_equal(fast.u, slow.u)
    for name in ("feasible", "active", "speed_active"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name))


def test_the_shortcut_takes_the_speed_limited_robots(monkeypatch: pytest.MonkeyPatch) -> None:
    """Far over the limit, away from every line: solved without the enumeration."""
    qp = build_batch_qp(
        [[3.0, 4.0], [0.1, 0.0]], [[[1.0, 0.0]], [[-1.0, 0.0]]], [[-5.0], [0.0]], speed_limit=0.2
    )
    enumerated: list[int] = []
    real = batch._solve_enumerated

    def spy(t, *args):
        enumerated.append(len(t))
        return real(t, *args)

    monkeypatch.setattr(batch, "_solve_enumerated", spy)
    sol = solve_batch(qp)
    np.testing.assert_allclose(sol.u, [[0.12, 0.16], [0.0, 0.0]], atol=1e-15)
    assert enumerated == [1]  # only the second robot, whose row binds


@pytest.mark.parametrize("k", [0, 1, 6])
def test_row_reductions_are_numpys(k: int) -> None:
    from terracover.control.qp._checks import _row_all, _row_any, _row_min

    rng = np.random.default_rng(k)
    a = rng.normal(size=(50, k))
    a[3, :1] = np.nan
    np.testing.assert_array_equal(_row_min(a), a.min(axis=1, initial=np.inf))
    flags = rng.random((50, k)) < 0.5
    np.testing.assert_array_equal(_row_all(flags), flags.all(axis=1))
    np.testing.assert_array_equal(_row_any(flags), flags.any(axis=1))
