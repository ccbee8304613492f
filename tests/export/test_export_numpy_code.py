"""The numpy code emitted for terrain inequalities equals terracover's own evaluation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from terracover.errors import ArgumentError, ExpressionError
from terracover.export.numpy_code import (
    constraint_derivatives,
    emit_constraint_function,
    emit_expression,
)
from terracover.expr import (
    FUNCTIONS,
    Add,
    Call,
    Const,
    Div,
    Expr,
    Inequality,
    Mul,
    Neg,
    Pow,
    Sub,
    Var,
    parse_inequality,
)
from terracover.world.species import Constraint

X, Y = Var("x"), Var("y")
RNG = np.random.default_rng(20240611)
POINTS = RNG.uniform([-1.6, -1.0], [1.6, 1.0], size=(500, 2))

INEQUALITIES = [
    "2*x**2 - y**2 - 1 >= 0",
    "x < 0",
    "x + y**2 - 1 >= 0",
    "x + y - 0.7 >= 0",
    "x**2 + y**2 <= 0.25",
    "(x - 0.3)**3 - y/(2 + x**2) > -0.1",
    "sin(3*x)*cos(2*y) + 0.2 >= 0",
    "exp(-x**2) - tanh(y) >= 0.1",
    "log(1 + x**2 + y**2) <= 1",
    "sqrt(1 + x**2)*y + abs(x - 0.5) >= 0.3",
    "sinh(x) + cosh(y) - tan(0.5*y) > 1",
    "arctan(x*y) + (1 + y**2)**0.5 - x**-2 >= 0",
    "-(x - y)**2 + 2*pi*e*x >= -(1/3)",
    "-x**2 - -y >= 0.5",
]


def run(code_source: str, name: str, points: np.ndarray) -> tuple[np.ndarray, ...]:
    """Exec the emitted function with nothing but numpy (no builtins) and call it."""
    namespace: dict[str, object] = {"np": np, "__builtins__": {}}
    exec(code_source, namespace)
    func = namespace[name]
    assert callable(func)
    return tuple(np.asarray(v) for v in func(points[:, 0], points[:, 1]))


def reference(ineq: Inequality, points: np.ndarray, negate: bool = False) -> list[np.ndarray]:
    c = Constraint(ineq, negate=negate)
    grad, hess = c.gradient(points), c.hessian(points)
    return [
        c.value(points),
        grad[:, 0],
        grad[:, 1],
        hess[:, 0, 0],
        hess[:, 0, 1],
        hess[:, 1, 1],
    ]


@pytest.mark.parametrize("negate", [False, True])
@pytest.mark.parametrize("text", INEQUALITIES)
def test_emitted_function_equals_terracover(text: str, negate: bool) -> None:
    ineq = parse_inequality(text)
    code = emit_constraint_function("terrain_row", ineq, negate=negate)
    with np.errstate(all="ignore"):
        got = run(code.source, "terrain_row", POINTS)
        want = reference(ineq, POINTS, negate)
    assert len(got) == 6
    for g, w in zip(got, want, strict=True):
        assert g.shape == (len(POINTS),) and g.dtype == np.float64
        np.testing.assert_allclose(g, w, rtol=1e-13, atol=1e-13, equal_nan=True)
    assert code.text == (f"-({ineq.function}) >= 0" if negate else f"{ineq.function} >= 0")


def test_emitted_function_broadcasts_scalars_and_grids() -> None:
    code = emit_constraint_function("f", parse_inequality("x + y - 0.7 >= 0"))
    namespace: dict[str, object] = {"np": np, "__builtins__": {}}
    exec(code.source, namespace)
    f = namespace["f"]
    assert callable(f)
    values = [float(v) for v in f(1.0, 2.0)]
    assert values == pytest.approx([2.3, 1.0, 1.0, 0.0, 0.0, 0.0])
    xs, ys = np.meshgrid(np.linspace(0, 1, 3), np.linspace(0, 1, 4))
    assert all(np.shape(v) == (4, 3) for v in f(xs, ys))


def test_emitted_text_is_canonical_python() -> None:
    assert emit_expression(parse_inequality("2*x**2 - y**2 - 1 >= 0").function) == (
        "2.0 * x**2 - y**2 - 1.0"
    )
    # Powers of compound bases keep their brackets; fractional powers go through np.power.
    text = emit_expression(parse_inequality("(x - 1)**2 + (x*y)**0.5 >= 0").function)
    assert text == "(x - 1.0) ** 2 + np.power(x * y, 0.5)"
    # a - (b - c) and a/(b*c) keep their grouping.
    assert emit_expression(Sub(X, Sub(Y, Const(1.0)))) == "x - (y - 1.0)"
    assert emit_expression(Div(X, Mul(Y, X))) == "x / (y * x)"
    assert emit_expression(Neg(Pow(X, 2.0))) == "-x**2"
    assert emit_expression(Pow(Neg(X), 2.0)) == "(-x) ** 2"


def test_user_text_never_reaches_the_code() -> None:
    # Only the canonical printing of the parsed tree appears, never what the user typed.
    code = emit_constraint_function("f", parse_inequality("x+y>=0.7  "))
    assert "x+y" not in code.source
    assert '"""x + y - 0.7 >= 0: value, gradient and Hessian of g."""' in code.source


def test_unknown_nodes_and_bad_names_are_refused() -> None:
    @dataclass(frozen=True)
    class Strange(Expr):
        pass

    with pytest.raises(ArgumentError, match="cannot export an expression node"):
        emit_expression(Add(X, Strange()))
    for name in ("not a name", "def", 3):
        with pytest.raises(ArgumentError, match="not a valid Python function name"):
            emit_constraint_function(name, parse_inequality("x >= 0"))  # type: ignore[arg-type]
    with pytest.raises(ArgumentError, match="must be a parsed Inequality"):
        emit_constraint_function("f", "x >= 0")  # type: ignore[arg-type]
    with pytest.raises(ArgumentError, match="must be an Expr"):
        emit_expression("x")  # type: ignore[arg-type]


# ------------------------------------------------------------------ random trees

LEAVES = st.one_of(
    st.sampled_from([X, Y]),
    st.floats(-5, 5, allow_nan=False).filter(lambda v: abs(v) > 1e-3).map(Const),
)


def _trees(children: st.SearchStrategy[Expr]) -> st.SearchStrategy[Expr]:
    return st.one_of(
        st.builds(Neg, children),
        st.builds(
            lambda cls, a, b: cls(a, b), st.sampled_from([Add, Sub, Mul, Div]), children, children
        ),
        st.builds(Pow, children, st.sampled_from([2.0, 3.0, -1.0, -2.0, 0.5, 1.5, 0.1])),
        st.builds(Call, st.sampled_from(FUNCTIONS), children),
    )


def _has_infinite_constant(e: Expr) -> bool:
    """Trees the parser refuses (``x / (1 - 1)``, ``(1 - 1)**-1``): a constant part that is not a
    finite number, which the emitted code's constants cannot evaluate."""
    zero = np.zeros(1)
    with np.errstate(all="ignore"):
        if e.is_constant and not np.isfinite(e.evaluate(zero, zero)).all():
            return True
        if isinstance(e, Div) and e.right.is_constant and e.right.evaluate(zero, zero)[0] == 0.0:
            return True
    return any(_has_infinite_constant(c) for c in e.children)


TREES = (
    st.recursive(LEAVES, _trees, max_leaves=10)
    .filter(lambda e: not e.is_constant)
    .filter(lambda e: not _has_infinite_constant(e))
)


def test_trees_with_an_infinite_constant_are_not_generated() -> None:
    # Found by the property test below: the parser refuses these, so the generator must too.
    assert _has_infinite_constant(Add(X, Pow(Sub(Const(1.0), Const(1.0)), -1.0)))
    assert _has_infinite_constant(Add(X, Div(Y, Sub(Const(2.0), Const(2.0)))))
    assert not _has_infinite_constant(Add(X, Pow(Sub(X, Const(1.0)), -1.0)))
    with pytest.raises(ExpressionError, match="not a finite number"):
        parse_inequality("x + (1 - 1)**-1 >= 0")


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(TREES)
def test_random_trees_and_derivatives(tree: Expr) -> None:
    parts = constraint_derivatives(tree)
    pts = POINTS[:50]
    for part in parts:
        text = emit_expression(part)
        with np.errstate(all="ignore"):
            got = np.broadcast_to(
                eval(text, {"np": np, "__builtins__": {}}, {"x": pts[:, 0], "y": pts[:, 1]}),
                (len(pts),),
            )
            want = part.evaluate(pts[:, 0], pts[:, 1])
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-300, equal_nan=True)
