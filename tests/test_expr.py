"""Tests of terracover.expr: parsing, refusal, evaluation and symbolic derivatives."""

from __future__ import annotations

import dataclasses
import math
import warnings
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from terracover.errors import ArgumentError, ExpressionError
from terracover.expr import (
    FUNCTIONS,
    MAX_DEPTH,
    MAX_LENGTH,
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
    parse_expression,
    parse_inequality,
)

X, Y = Var("x"), Var("y")
PTS = np.array([[0.0, 0.0], [1.0, 2.0], [-1.5, 0.5], [0.3, -0.7]])


def depth(e: Expr) -> int:
    return 1 + max((depth(c) for c in e.children), default=0)


# ------------------------------------------------------------------ the paper's terrains


def test_hyperbola_terrain() -> None:
    q = parse_inequality("2*x**2 - y**2 - 1 >= 0")
    x, y = PTS[:, 0], PTS[:, 1]
    np.testing.assert_allclose(q.value(PTS), 2 * x**2 - y**2 - 1)
    np.testing.assert_allclose(q.gradient(PTS), np.stack([4 * x, -2 * y], axis=1))
    np.testing.assert_allclose(
        q.hessian(PTS), np.broadcast_to([[4.0, 0.0], [0.0, -2.0]], (4, 2, 2))
    )
    assert q.function.polynomial_degree() == 2
    assert not q.strict
    assert str(q) == "2*x**2 - y**2 - 1 >= 0"


def test_half_plane_strict() -> None:
    q = parse_inequality("x < 0")
    assert q.strict
    assert q.function == Neg(X)
    assert str(q) == "-x > 0"
    np.testing.assert_allclose(q.value(PTS), -PTS[:, 0])
    np.testing.assert_allclose(q.gradient(PTS), np.tile([-1.0, 0.0], (4, 1)))
    np.testing.assert_allclose(q.hessian(PTS), np.zeros((4, 2, 2)))
    assert q.function.polynomial_degree() == 1
    # Strictness is ignored for membership: the boundary x == 0 counts as inside.
    assert q.contains([[0.0, 5.0], [-1.0, 0.0], [1e-9, 0.0]]).tolist() == [True, True, False]
    assert q.contains([1e-9, 0.0], tol=1e-6).item()


def test_parabola_terrain() -> None:
    q = parse_inequality("x + y**2 - 1 >= 0")
    x, y = PTS[:, 0], PTS[:, 1]
    np.testing.assert_allclose(q.value(PTS), x + y**2 - 1)
    np.testing.assert_allclose(q.gradient(PTS), np.stack([np.ones(4), 2 * y], axis=1))
    np.testing.assert_allclose(q.hessian(PTS), np.broadcast_to([[0.0, 0.0], [0.0, 2.0]], (4, 2, 2)))
    assert q.function.polynomial_degree() == 2


def test_line_terrain() -> None:
    q = parse_inequality("x + y - 0.7 >= 0")
    np.testing.assert_allclose(q.value(PTS), PTS.sum(axis=1) - 0.7)
    np.testing.assert_allclose(q.gradient(PTS), np.ones((4, 2)))
    np.testing.assert_allclose(q.hessian(PTS), np.zeros((4, 2, 2)))
    assert q.function.polynomial_degree() == 1
    assert q.contains(PTS).tolist() == [False, True, False, False]


@pytest.mark.parametrize(
    ("text", "function"),
    [
        ("x >= y", Sub(X, Y)),
        ("x <= y", Sub(Y, X)),
        ("x > 1", Sub(X, Const(1))),
        ("1 >= x", Sub(Const(1), X)),
        ("0 <= x", X),
        ("0 >= x", Neg(X)),
        ("x**2 <= 1 - y", Sub(Sub(Const(1), Y), Pow(X, 2))),
    ],
)
def test_sides_give_g(text: str, function: Expr) -> None:
    q = parse_inequality(text)
    assert q.function == function
    assert q.strict == ((">" in text or "<" in text) and "=" not in text)
    again = parse_inequality(str(q))
    assert (again.function, again.strict) == (q.function, q.strict)


def test_single_point_shapes() -> None:
    q = parse_inequality("x*y >= 1")
    assert q.value([2.0, 3.0]).shape == ()
    assert q.gradient([2.0, 3.0]).tolist() == [3.0, 2.0]
    assert q.hessian([2.0, 3.0]).tolist() == [[0.0, 1.0], [1.0, 0.0]]
    assert q.value(np.zeros((0, 2))).shape == (0,)
    assert q.hessian(np.zeros((0, 2))).shape == (0, 2, 2)


@pytest.mark.parametrize("points", [np.zeros((3, 3)), np.zeros(3), 1.0, np.zeros((2, 2, 2)), "ab"])
def test_bad_point_shapes(points: Any) -> None:
    q = parse_inequality("x >= 0")
    for method in (q.value, q.gradient, q.hessian, q.contains):
        with pytest.raises(ArgumentError, match="points"):
            method(points)
        with pytest.raises(ArgumentError):
            method([[1.0, 2.0], [3.0]])


def test_contains_rejects_negative_tol() -> None:
    with pytest.raises(ArgumentError, match="tol"):
        parse_inequality("x >= 0").contains(PTS, tol=-1.0)


def test_contains_nan_is_outside() -> None:
    q = parse_inequality("log(x) >= -10")
    assert q.contains([[-1.0, 0.0], [1.0, 0.0]]).tolist() == [False, True]


def test_inequality_is_frozen_and_hashable() -> None:
    q = parse_inequality("x + y >= 0")
    with pytest.raises(dataclasses.FrozenInstanceError):
        q.strict = True  # type: ignore[misc]
    assert q == parse_inequality("x + y >= 0")
    assert len({q, parse_inequality("x + y >= 0")}) == 1
    with pytest.raises(ArgumentError):
        Inequality("x", "x", False)  # type: ignore[arg-type]


# --------------------------------------------------------------- grammar and precedence

PRECEDENCE = [
    ("-x**2", Neg(Pow(X, 2))),
    ("2**-1", Const(0.5)),
    ("x**-1", Pow(X, -1)),
    ("x ** - 2", Pow(X, -2)),
    ("x**2**0.5", Pow(X, math.sqrt(2))),
    ("x**2**3", Pow(X, 8)),
    ("2**3**2", Const(512)),
    ("-2**2", Const(-4)),
    ("(-2)**2", Const(4)),
    ("(-x)**2", Pow(Neg(X), 2)),
    ("(x**2)**3", Pow(Pow(X, 2), 3)),
    ("(x+1)*(y-2)/3", Div(Mul(Add(X, Const(1)), Sub(Y, Const(2))), Const(3))),
    ("--x", Neg(Neg(X))),
    ("-+-x", Neg(Neg(X))),
    ("+x", X),
    ("((x))", X),
    ("x-y-1", Sub(Sub(X, Y), Const(1))),
    ("x-(y-1)", Sub(X, Sub(Y, Const(1)))),
    ("x/y/2", Div(Div(X, Y), Const(2))),
    ("x/y*2", Mul(Div(X, Y), Const(2))),
    ("x+y*2", Add(X, Mul(Y, Const(2)))),
    ("x*-y", Mul(X, Neg(Y))),
    ("-x*y", Mul(Neg(X), Y)),
    ("-sin(x)**2", Neg(Pow(Call("sin", X), 2))),
    ("2*pi*x", Mul(Const(2 * math.pi), X)),
    ("e*x", Mul(Const(math.e), X)),
    ("1e-3*x + .5 - 2.5E+2", Sub(Add(Mul(Const(0.001), X), Const(0.5)), Const(250))),
    ("x**(1/2)", Pow(X, 0.5)),
    ("sqrt(4)*x", Mul(Const(2), X)),
    (" \tx\n+\ry ", Add(X, Y)),
]


@pytest.mark.parametrize(("text", "tree"), PRECEDENCE)
def test_precedence(text: str, tree: Expr) -> None:
    parsed = parse_expression(text)
    assert parsed == tree
    assert parse_expression(str(parsed)) == parsed


@pytest.mark.parametrize(
    ("text", "printed"),
    [
        ("x**2", "2*x"),
        ("3*x**3", "9*x**2"),
        ("sin(x*y)", "cos(x*y)*y"),
        ("exp(2*x)", "exp(2*x)*2"),
        ("log(x)", "1/x"),
        ("y", "0"),
        ("abs(x)", "sign(x)"),
    ],
)
def test_derivative_is_simplified(text: str, printed: str) -> None:
    assert str(parse_expression(text).diff("x")) == printed


@pytest.mark.parametrize(
    ("text", "degree"),
    [
        ("3", 0),
        ("x", 1),
        ("x*y", 2),
        ("(x + y)**3/7 - x", 3),
        ("-(x*y**2)", 3),
        ("x**0", 0),
        ("x**0.5", None),
        ("x**-1", None),
        ("1/x", None),
        ("sin(x)", None),
        ("sin(2)*x", 1),
        ("abs(x)", None),
    ],
)
def test_polynomial_degree(text: str, degree: int | None) -> None:
    assert parse_expression(text).polynomial_degree() == degree


def test_variables_and_constancy() -> None:
    assert parse_expression("x + 2").variables == frozenset({"x"})
    assert parse_expression("x*y").variables == frozenset({"x", "y"})
    assert parse_expression("pi*e").is_constant
    assert not parse_expression("0*x").is_constant  # parsing does not simplify


def test_evaluate_broadcasts_without_warnings() -> None:
    e = parse_expression("log(x) + sqrt(y) + 1/x")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = e.evaluate(np.array([[-1.0], [0.0], [4.0]]), np.array([1.0, -1.0]))
    assert out.shape == (3, 2)
    assert out.dtype == np.float64
    assert np.isnan(out[0]).all() and np.isnan(out[:, 1]).all()
    assert out[2, 0] == pytest.approx(math.log(4) + 1 + 0.25)
    const = parse_expression("2*pi").evaluate(np.zeros(5), 0.0)
    assert const.shape == (5,) and const.flags.writeable
    np.testing.assert_allclose(const, 2 * math.pi)


@pytest.mark.parametrize("name", FUNCTIONS)
def test_each_function_value_and_derivatives(name: str) -> None:
    e = parse_expression(f"{name}(0.5*x + 0.25*y + 0.1)")
    x, y = np.array([0.3, 0.9, 1.4]), np.array([0.2, -0.4, 0.6])
    np.testing.assert_allclose(e.evaluate(x, y), getattr(np, name)(0.5 * x + 0.25 * y + 0.1))
    check_derivatives(e, np.stack([x, y], axis=1))


def test_bad_constructions() -> None:
    with pytest.raises(ArgumentError):
        parse_expression("x").diff("z")
    with pytest.raises(ArgumentError):
        Var("z")  # type: ignore[arg-type]
    with pytest.raises(ArgumentError):
        Call("eval", X)
    with pytest.raises(ArgumentError, match="must be an Expr"):
        Add(X, 1.0)  # type: ignore[arg-type]
    with pytest.raises(ArgumentError, match="must be an Expr"):
        Call("sin", "x")  # type: ignore[arg-type]
    with pytest.raises(ArgumentError, match="real number"):
        Pow(X, "2")  # type: ignore[arg-type]
    with pytest.raises(ArgumentError, match="do not broadcast"):
        X.evaluate([1.0, 2.0], [1.0, 2.0, 3.0])


# ------------------------------------------------------------------------------ bounds


def test_length_bound() -> None:
    assert parse_expression("x" + " " * (MAX_LENGTH - 1)) == X
    with pytest.raises(ExpressionError, match="limit is 1000"):
        parse_expression("x" + " " * MAX_LENGTH)


def test_depth_bounds() -> None:
    ok = "(" * MAX_DEPTH + "x" + ")" * MAX_DEPTH
    assert parse_expression(ok) == X
    with pytest.raises(ExpressionError, match="nested more than 50"):
        parse_expression("(" + ok + ")")
    chain = "x" + "+x" * (MAX_DEPTH - 1)
    assert depth(parse_expression(chain)) == MAX_DEPTH
    with pytest.raises(ExpressionError, match="group long sums"):
        parse_expression(chain + "+x")
    with pytest.raises(ExpressionError, match="nested more than 50"):
        parse_expression("-" * (MAX_DEPTH + 1) + "x")


@pytest.mark.parametrize("text", ["x**64", "x**-64", "2**64*x", "x**(8*8)"])
def test_exponent_bound_accepts(text: str) -> None:
    parse_expression(text)


@pytest.mark.parametrize("text", ["x**64.5", "x**-65", "x**(9*9)", "2**100"])
def test_exponent_bound_refuses(text: str) -> None:
    with pytest.raises(ExpressionError, match="exceeds 64"):
        parse_expression(text)


# --------------------------------------------------------------- refusals: injections etc.

REFUSED: list[tuple[Any, str]] = [
    ("__import__('os').system('ls') >= 0", "unknown name '__import__' at column 1"),
    ("x.__class__ >= 0", "'.' is only allowed inside a number (no attribute access) at column 2"),
    ("x.real >= 0", "no attribute access"),
    ("().__class__.__bases__[0]", "found ')' at column 2"),
    ("lambda: 1", "unknown name 'lambda' at column 1"),
    ("[c for c in ()]", "'[' is not supported"),
    ("{1: 2}", "'{' is not supported"),
    ("9**9**9 >= 0", "exponent 387420489 of '**' exceeds 64"),
    ("x**y >= 0", "must be a constant but uses y"),
    ("10**400 >= x", "exponent 400 of '**' exceeds 64"),
    ("'a'", "quotes"),
    ('"x" >= 0', "quotes"),
    ("x;y", "character ';' is not supported at column 2"),
    ("exec('1')", "unknown name 'exec'"),
    ("open('/etc/passwd')", "unknown name 'open'"),
    ("getattr(x, 'real') > 0", "unknown name 'getattr'"),
    ("x if y else 1", "unknown name 'if' at column 3"),
    ("x > 0 and y > 0", "unknown name 'and'"),
    ("x @ y >= 0", "character '@'"),
    ("x // 2 >= 0", "floor division '//'"),
    ("x % 2 >= 0", "character '%'"),
    ("x ^ 2 >= 0", "write powers with '**'"),
    ("x >> 2 >= 0", "'>>' is not supported"),
    ("0 < x < 1", "chained comparisons are not supported"),
    ("x >= 0 >= y", "second comparison '>=' at column 8"),
    ("x == 1", "'==' is not supported"),
    ("x != 1", "'!=' is not supported"),
    ("x = 1", "'=' is not supported"),
    ("x => 1", "'=' is not supported"),
    ("(" * 200 + "x" + ")" * 200 + " >= 0", "nested more than 50 levels deep at column 51"),
    ("-" * 100 + "x >= 0", "nested more than 50 levels"),
    ("x + " * 1250 + "x >= 0", "the limit is 1000"),
    ("sin(x, y) >= 0", "exactly one argument"),
    ("sin >= 0", "function 'sin' must be called"),
    ("sin x >= 0", "function 'sin' must be called"),
    ("foo(x) >= 0", "unknown name 'foo'"),
    ("atan(x) >= 0", "did you mean 'arctan'"),
    ("1/0 + x >= 0", "division by zero at column 2"),
    ("x/(2-2) >= 0", "division by zero"),
    ("log(0) + x >= 0", "constant 'log(0)' is not a finite number"),
    ("sqrt(-1) < x", "constant 'sqrt(-1)' is not a finite number"),
    ("1e308*10 >= x", "constant '1e+308*10' is not a finite number"),
    ("x >= 1e400", "number '1e400' is not finite"),
    ("nan >= 0", "unknown name 'nan'"),
    ("inf >= x", "unknown name 'inf'"),
    ("x >= ", "found the end of the text at column 6"),
    (">= 0", "found '>=' at column 1"),
    ("x", "missing comparison"),
    ("x + y", "missing comparison"),
    ("2x >= 0", "implicit multiplication"),
    ("x (y) >= 0", "implicit multiplication"),
    ("(x >= 0", "expected ')' to close the '(' at column 1"),
    ("x) >= 0", "no matching '('"),
    ("", "empty"),
    (" \t\n", "empty"),
    (None, "must be a string, not NoneType"),
    (b"x >= 0", "must be a string, not bytes"),
    (42, "must be a string, not int"),
    ("\x00 >= 0", "character '\\x00'"),
    ("x\u00a0>= 0", "character '\\xa0'"),
    ("λ >= 0", "character 'λ'"),
    ("x_1 >= 0", "unknown name 'x_1'"),
    ("X >= 0", "unknown name 'X'"),
    ("1.2.3 >= x", "number '.3'"),
]


@pytest.mark.parametrize(("payload", "fragment"), REFUSED)
def test_refused(payload: Any, fragment: str) -> None:
    with pytest.raises(ExpressionError) as info:
        parse_inequality(payload)
    assert fragment in str(info.value)


def test_refused_table_is_large() -> None:
    assert len(REFUSED) >= 25


@pytest.mark.parametrize(
    ("text", "fragment"),
    [("x >= 0", "comparison '>=' is not allowed here at column 3"), ("x y", "implicit")],
)
def test_expression_refuses(text: str, fragment: str) -> None:
    with pytest.raises(ExpressionError, match=fragment):
        parse_expression(text)


def test_message_names_text_and_allowed_names() -> None:
    with pytest.raises(ExpressionError) as info:
        parse_inequality("__import__('os').system('ls') >= 0")
    message = str(info.value)
    assert "\"__import__('os').system('ls') >= 0\"" in message
    assert "allowed names: x, y, pi, e, sin" in message


# ---------------------------------------------------------- random trees (hypothesis)

NONZERO = st.floats(-5, 5, allow_nan=False).filter(lambda v: abs(v) > 1e-3)
LEAVES = st.one_of(st.sampled_from([X, Y]), NONZERO.map(Const))
EXPONENTS = st.sampled_from([2.0, 3.0, -1.0, -2.0, 0.5, 1.5, 64.0, 0.1])


def _canonical(children: st.SearchStrategy[Expr]) -> st.SearchStrategy[Expr]:
    # Every inner node uses a variable: constant subtrees would be folded by the parser.
    varying = children.filter(lambda e: not e.is_constant)
    binary = st.builds(
        lambda cls, a, b: cls(a, b), st.sampled_from([Add, Sub, Mul, Div]), children, children
    ).filter(lambda e: not e.is_constant)
    return st.one_of(
        st.builds(Neg, varying),
        binary,
        st.builds(Pow, varying, EXPONENTS),
        st.builds(Call, st.sampled_from(FUNCTIONS), varying),
    )


CANONICAL = st.recursive(LEAVES, _canonical, max_leaves=12).filter(lambda e: depth(e) <= 40)


@settings(max_examples=300, suppress_health_check=[HealthCheck.filter_too_much])
@given(CANONICAL)
def test_str_round_trip(tree: Expr) -> None:
    assert parse_expression(str(tree)) == tree
    if tree != Const(0):
        assert parse_inequality(f"{tree} >= 0").function == tree


@settings(max_examples=200, suppress_health_check=[HealthCheck.filter_too_much])
@given(CANONICAL, st.sampled_from(["x", "y"]))
def test_derivative_round_trip(tree: Expr, var: str) -> None:
    # Derivatives are simplified into trees the parser reproduces exactly.
    d = tree.diff(var)
    assume("sign" not in str(d) and depth(d) <= MAX_DEPTH)
    assert parse_expression(str(d)) == d


def _smooth(children: st.SearchStrategy[Expr]) -> st.SearchStrategy[Expr]:
    one = Const(1.0)
    return st.one_of(
        st.builds(Neg, children),
        st.builds(Add, children, children),
        st.builds(Sub, children, children),
        st.builds(Mul, children, children),
        # Denominators and log/sqrt arguments bounded away from zero keep the domain safe.
        st.builds(lambda a, b: Div(a, Add(Const(2.0), Call("sin", b))), children, children),
        st.builds(lambda a: Call("log", Add(one, Pow(a, 2))), children),
        st.builds(lambda a: Call("sqrt", Add(one, Pow(a, 2))), children),
        st.builds(Pow, children, st.sampled_from([2.0, 3.0])),
        st.builds(Call, st.sampled_from(["sin", "cos", "tanh", "arctan", "exp", "sinh"]), children),
    )


SMOOTH = st.recursive(
    st.one_of(st.sampled_from([X, Y]), st.floats(-2, 2).map(Const)), _smooth, max_leaves=8
)
COORD = st.floats(-1, 1, allow_nan=False)


def check_derivatives(e: Expr, points: np.ndarray, h: float = 1e-6) -> None:
    """Compare gradient and Hessian with central finite differences of value and gradient."""
    q = Inequality("test", e)
    grad, hess = q.gradient(points), q.hessian(points)
    steps = np.eye(2) * h
    fd_grad = np.stack(
        [(q.value(points + s) - q.value(points - s)) / (2 * h) for s in steps], axis=-1
    )
    fd_hess = np.stack(
        [(q.gradient(points + s) - q.gradient(points - s)) / (2 * h) for s in steps], axis=-1
    )
    scale = 1.0 + np.abs(q.value(points)).max() + np.abs(grad).max() + np.abs(hess).max()
    np.testing.assert_allclose(grad, fd_grad, rtol=1e-5, atol=1e-5 * scale)
    np.testing.assert_allclose(hess, fd_hess, rtol=1e-5, atol=1e-5 * scale)
    np.testing.assert_array_equal(hess, np.swapaxes(hess, -1, -2))


@settings(max_examples=300, deadline=None)
@given(SMOOTH, COORD, COORD)
def test_derivatives_match_finite_differences(tree: Expr, x: float, y: float) -> None:
    points = np.array([[x, y]])
    with np.errstate(all="ignore"):
        q = Inequality("test", tree)
        checks = [q.value(points), q.gradient(points), q.hessian(points)]
    assume(all(np.isfinite(c).all() and np.abs(c).max() < 1e4 for c in checks))
    check_derivatives(tree, points)


# ------------------------------------------------------------------------------ fuzzing

EXPRESSIONISH = "xyepi0123456789.+-*/()<>=!^%@,;_[]{}'\" \tsincoxptlgqrabh"
TOKENS = st.sampled_from(
    [
        *("x", "y", "pi", "e", "sin(", "exp(", "log(", "sqrt(", "abs(", "tanh(", "(", ")"),
        *("+", "-", "*", "/", "**", "0", "2", "9", "0.5", "1e308", "64", " ", ",", "."),
        *(">=", "<", "<=", ">"),
    ]
)


def _fuzz(text: str) -> None:
    try:
        q = parse_inequality(text)
    except ExpressionError:
        pass
    else:
        assert isinstance(q, Inequality)
        assert parse_inequality(str(q)).function == q.function


@settings(max_examples=500, deadline=None)
@given(st.text(alphabet=EXPRESSIONISH, max_size=80))
def test_fuzz_expressionish_text(text: str) -> None:
    _fuzz(text)


@settings(max_examples=500, deadline=None)
@given(st.lists(TOKENS, max_size=60).map("".join))
def test_fuzz_token_soup(text: str) -> None:
    _fuzz(text)


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=300))
def test_fuzz_unicode(text: str) -> None:
    _fuzz(text)


@settings(max_examples=50, deadline=None)
@given(st.one_of(st.none(), st.integers(), st.binary(), st.lists(st.text()), st.floats()))
def test_fuzz_non_strings(value: object) -> None:
    for parse in (parse_expression, parse_inequality):
        with pytest.raises(ExpressionError, match="must be a string"):
            parse(value)  # type: ignore[arg-type]


COMPARISON = st.sampled_from([">=", ">", "<=", "<"])
VALID = st.builds(lambda a, op, b: f"{a} {op} {b}", CANONICAL.map(str), COMPARISON, LEAVES.map(str))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(VALID, st.integers(0, 10**4), st.integers(0, 10**4), st.one_of(TOKENS, st.characters()))
def test_fuzz_mutated_inequalities(text: str, at: int, length: int, insert: str) -> None:
    # Valid text parses; with a slice replaced by a token it parses or is refused cleanly.
    parse_inequality(text)
    at %= len(text) + 1
    _fuzz(text[:at] + insert + text[at + length % 4 :])
