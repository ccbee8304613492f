"""The expression tree: frozen nodes that evaluate with numpy and differentiate exactly.

See :mod:`terracover.expr` for the language and its bounds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real
from typing import ClassVar, Literal

import numpy as np
import numpy.typing as npt

from terracover.errors import ArgumentError

MAX_LENGTH = 1000
"""Longest accepted text, in characters."""
MAX_DEPTH = 50
"""Deepest accepted nesting (parser levels and tree depth)."""
MAX_EXPONENT = 64.0
"""Largest accepted absolute value of the (constant) exponent of ``**``."""
VARIABLES = ("x", "y")
"""The variable names."""
CONSTANTS: dict[str, float] = {"pi": math.pi, "e": math.e}
"""The named constants and their values."""
FUNCTIONS = ("sin", "cos", "tan", "exp", "log", "sqrt", "abs", "tanh", "sinh", "cosh", "arctan")
"""The functions a user may call, each with exactly one argument (``log`` is natural)."""

_UFUNCS: dict[str, np.ufunc] = {name: getattr(np, name) for name in FUNCTIONS if name != "abs"}
_UFUNCS["abs"] = np.absolute
_UFUNCS["sign"] = np.sign  # internal: the derivative of abs

Array = npt.NDArray[np.float64]

# Printing precedences, loosest first; a child binding looser than its slot gets parentheses.
_SUM, _PRODUCT, _UNARY, _POWER, _ATOM = 1, 2, 3, 4, 5
_ZERO: Array = np.zeros(())


def _number(value: float) -> str:
    """Shortest text that reads back as exactly ``value`` (integers without ``.0``)."""
    if value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return repr(value)


def _check_expr(value: object, what: str) -> None:
    if not isinstance(value, Expr):
        raise ArgumentError(f"{what} must be an Expr, not {type(value).__name__}")


def _float(value: object, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ArgumentError(f"{what} must be a real number, not {value!r}")
    return float(value)


class Expr:
    """Base class of the expression tree; subclasses are frozen (hashable) dataclasses."""

    __slots__ = ()

    @property
    def children(self) -> tuple[Expr, ...]:
        """The direct subexpressions."""
        return ()

    @property
    def variables(self) -> frozenset[str]:
        """The variable names (``'x'``, ``'y'``) the expression uses."""
        return frozenset().union(*(child.variables for child in self.children))

    @property
    def is_constant(self) -> bool:
        """Whether the expression uses neither ``x`` nor ``y``."""
        return not self.variables

    @property
    def precedence(self) -> int:
        """How tightly the printed form binds (used to place parentheses)."""
        return _ATOM

    def evaluate(self, x: npt.ArrayLike, y: npt.ArrayLike) -> Array:
        """Evaluate at ``x``, ``y`` with numpy broadcasting.

        Parameters
        ----------
        x, y : array_like
            Coordinates; they are broadcast against each other.

        Returns
        -------
        numpy.ndarray
            A new float64 array of the broadcast shape; ``nan``/``inf`` outside a function's
            domain, without ``RuntimeWarning``.

        Examples
        --------

        >>> from terracover.expr import parse_expression, parse_inequality
        >>> parse_expression("x*y + 1").evaluate([1.0, 2.0], 3.0).tolist()
        [4.0, 7.0]
        >>> parse_expression("pi").evaluate(0.0, [0.0, 1.0]).shape
        (2,)
        """
        try:
            xs = np.asarray(x, dtype=np.float64)
            ys = np.asarray(y, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ArgumentError(f"x and y must be numbers or arrays of numbers: {exc}") from None
        try:
            shape = np.broadcast_shapes(xs.shape, ys.shape)
        except ValueError:
            raise ArgumentError(
                f"x of shape {xs.shape} and y of shape {ys.shape} do not broadcast"
            ) from None
        with np.errstate(all="ignore"):  # domain errors give nan/inf; that is the contract
            result = self._eval(xs, ys)
        return np.array(np.broadcast_to(result, shape), dtype=np.float64)

    def _eval(self, x: Array, y: Array) -> Array:
        raise NotImplementedError

    def diff(self, var: str) -> Expr:
        """Symbolic partial derivative with respect to ``var`` (``'x'`` or ``'y'``).

        The result is lightly simplified (``0*a = 0``, ``1*a = a``, ``a + 0 = a``, constants
        folded).  Raises :class:`~terracover.errors.ArgumentError` for another ``var``.

        Examples
        --------

        >>> from terracover.expr import parse_expression, parse_inequality
        >>> str(parse_expression("x**2").diff("x"))
        '2*x'
        >>> str(parse_expression("sin(x*y)").diff("y"))
        'cos(x*y)*x'
        """
        if not isinstance(var, str) or var not in VARIABLES:
            raise ArgumentError(f"can only differentiate with respect to 'x' or 'y', not {var!r}")
        return self._diff(var)

    def _diff(self, var: str) -> Expr:
        raise NotImplementedError

    def polynomial_degree(self) -> int | None:
        """Total degree if the expression is a polynomial in ``x`` and ``y``, else ``None``.

        Sums, products, non-negative integer powers and division by constants keep a
        polynomial.  The degree is an upper bound: cancellations (``x**2 - x**2``) are not
        detected.  Degree at most 2 means the Hessian is constant.

        Examples
        --------

        >>> from terracover.expr import parse_expression, parse_inequality
        >>> parse_expression("2*x**2 - y**2 - 1").polynomial_degree()
        2
        >>> parse_expression("(x*y)**2/3").polynomial_degree()
        4
        >>> parse_expression("x + sin(y)").polynomial_degree() is None
        True
        """
        return 0 if self.is_constant else None

    def __str__(self) -> str:
        return self._format()

    def _format(self) -> str:
        raise NotImplementedError

    @staticmethod
    def _wrap(child: Expr, tightness: int) -> str:
        """Print ``child``, parenthesised if it binds looser than ``tightness``."""
        text = child._format()
        return f"({text})" if child.precedence < tightness else text


@dataclass(frozen=True, slots=True)
class Const(Expr):
    """A finite number (``pi``, ``e`` and constant subexpressions are folded into one)."""

    value: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", _float(self.value, "a constant"))

    @property
    def precedence(self) -> int:
        return _UNARY if math.copysign(1.0, self.value) < 0 else _ATOM

    def _eval(self, x: Array, y: Array) -> Array:
        return np.asarray(self.value, dtype=np.float64)

    def _diff(self, var: str) -> Expr:
        return Const(0.0)

    def _format(self) -> str:
        return _number(self.value)


@dataclass(frozen=True, slots=True)
class Var(Expr):
    """The variable ``x`` or ``y``."""

    name: Literal["x", "y"]

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or self.name not in VARIABLES:
            raise ArgumentError(f"a variable is 'x' or 'y', not {self.name!r}")

    @property
    def variables(self) -> frozenset[str]:
        return frozenset((self.name,))

    def _eval(self, x: Array, y: Array) -> Array:
        return x if self.name == "x" else y

    def _diff(self, var: str) -> Expr:
        return Const(1.0 if var == self.name else 0.0)

    def polynomial_degree(self) -> int | None:
        return 1

    def _format(self) -> str:
        return self.name


@dataclass(frozen=True, slots=True)
class Neg(Expr):
    """Unary minus ``-operand``."""

    operand: Expr

    def __post_init__(self) -> None:
        _check_expr(self.operand, "the operand of -")

    @property
    def children(self) -> tuple[Expr, ...]:
        return (self.operand,)

    @property
    def precedence(self) -> int:
        return _UNARY

    def _eval(self, x: Array, y: Array) -> Array:
        return np.negative(self.operand._eval(x, y))

    def _diff(self, var: str) -> Expr:
        return _neg(self.operand._diff(var))

    def polynomial_degree(self) -> int | None:
        return self.operand.polynomial_degree()

    def _format(self) -> str:
        return "-" + self._wrap(self.operand, _UNARY)


@dataclass(frozen=True, slots=True)
class _Binary(Expr):
    """A left-associative binary operator; subclasses set the symbol and numpy ufunc."""

    left: Expr
    right: Expr
    symbol: ClassVar[str]
    tightness: ClassVar[int]
    ufunc: ClassVar[np.ufunc]

    def __post_init__(self) -> None:
        _check_expr(self.left, f"the left operand of {type(self).__name__}")
        _check_expr(self.right, f"the right operand of {type(self).__name__}")

    @property
    def children(self) -> tuple[Expr, ...]:
        return (self.left, self.right)

    @property
    def precedence(self) -> int:
        return self.tightness

    def _eval(self, x: Array, y: Array) -> Array:
        return self.ufunc(self.left._eval(x, y), self.right._eval(x, y))

    def _format(self) -> str:
        # The right operand needs one level more: a - (b - c) must keep its parentheses.
        left = self._wrap(self.left, self.tightness)
        return f"{left}{self.symbol}{self._wrap(self.right, self.tightness + 1)}"


@dataclass(frozen=True, slots=True)
class Add(_Binary):
    """``left + right``."""

    symbol: ClassVar[str] = " + "
    tightness: ClassVar[int] = _SUM
    ufunc: ClassVar[np.ufunc] = np.add

    def _diff(self, var: str) -> Expr:
        return _add(self.left._diff(var), self.right._diff(var))

    def polynomial_degree(self) -> int | None:
        return _max_degree(self.left, self.right)


@dataclass(frozen=True, slots=True)
class Sub(_Binary):
    """``left - right``."""

    symbol: ClassVar[str] = " - "
    tightness: ClassVar[int] = _SUM
    ufunc: ClassVar[np.ufunc] = np.subtract

    def _diff(self, var: str) -> Expr:
        return _sub(self.left._diff(var), self.right._diff(var))

    def polynomial_degree(self) -> int | None:
        return _max_degree(self.left, self.right)


@dataclass(frozen=True, slots=True)
class Mul(_Binary):
    """``left * right``."""

    symbol: ClassVar[str] = "*"
    tightness: ClassVar[int] = _PRODUCT
    ufunc: ClassVar[np.ufunc] = np.multiply

    def _diff(self, var: str) -> Expr:
        a, b = self.left, self.right
        return _add(_mul(a._diff(var), b), _mul(a, b._diff(var)))

    def polynomial_degree(self) -> int | None:
        left, right = self.left.polynomial_degree(), self.right.polynomial_degree()
        return None if left is None or right is None else left + right


@dataclass(frozen=True, slots=True)
class Div(_Binary):
    """``left / right``."""

    symbol: ClassVar[str] = "/"
    tightness: ClassVar[int] = _PRODUCT
    ufunc: ClassVar[np.ufunc] = np.true_divide

    def _diff(self, var: str) -> Expr:
        a, b = self.left, self.right
        da, db = a._diff(var), b._diff(var)
        if _is(db, 0.0):
            return _div(da, b)
        return _div(_sub(_mul(da, b), _mul(a, db)), _pow(b, 2.0))

    def polynomial_degree(self) -> int | None:
        return self.left.polynomial_degree() if self.right.is_constant else None


@dataclass(frozen=True, slots=True)
class Pow(Expr):
    """``base ** exponent`` with a constant exponent (non-integer powers of negatives: nan)."""

    base: Expr
    exponent: float

    def __post_init__(self) -> None:
        _check_expr(self.base, "the base of **")
        object.__setattr__(self, "exponent", _float(self.exponent, "an exponent"))

    @property
    def children(self) -> tuple[Expr, ...]:
        return (self.base,)

    @property
    def precedence(self) -> int:
        return _POWER

    def _eval(self, x: Array, y: Array) -> Array:
        return np.power(self.base._eval(x, y), self.exponent)

    def _diff(self, var: str) -> Expr:
        n = self.exponent
        return _mul(_mul(Const(n), _pow(self.base, n - 1.0)), self.base._diff(var))

    def polynomial_degree(self) -> int | None:
        degree = self.base.polynomial_degree()
        if degree is None or self.exponent < 0 or not self.exponent.is_integer():
            return None
        return degree * int(self.exponent)

    def _format(self) -> str:
        # The base must be an atom: (x**2)**3 and (-x)**2 keep their parentheses.
        return f"{self._wrap(self.base, _ATOM)}**{_number(self.exponent)}"


@dataclass(frozen=True, slots=True)
class Call(Expr):
    """``func(arg)`` for a name in :data:`FUNCTIONS` (or the internal ``sign``)."""

    func: str
    arg: Expr

    def __post_init__(self) -> None:
        if not isinstance(self.func, str) or self.func not in _UFUNCS:
            raise ArgumentError(f"unknown function {self.func!r}; allowed: {', '.join(FUNCTIONS)}")
        _check_expr(self.arg, f"the argument of {self.func}")

    @property
    def children(self) -> tuple[Expr, ...]:
        return (self.arg,)

    def _eval(self, x: Array, y: Array) -> Array:
        return _UFUNCS[self.func](self.arg._eval(x, y))

    def _diff(self, var: str) -> Expr:
        u, du = self.arg, self.arg._diff(var)
        if _is(du, 0.0):
            return Const(0.0)
        match self.func:  # chain rule: f'(u) * du, written du/... where f' is a reciprocal
            case "sin":
                return _mul(_call("cos", u), du)
            case "cos":
                return _mul(_neg(_call("sin", u)), du)
            case "tan":
                return _div(du, _pow(_call("cos", u), 2.0))
            case "exp":
                return _mul(self, du)
            case "log":
                return _div(du, u)
            case "sqrt":
                return _div(du, _mul(Const(2.0), self))
            case "abs":  # not differentiable at 0, where sign gives 0
                return _mul(_call("sign", u), du)
            case "tanh":
                return _mul(_sub(Const(1.0), _pow(self, 2.0)), du)
            case "sinh":
                return _mul(_call("cosh", u), du)
            case "cosh":
                return _mul(_call("sinh", u), du)
            case "arctan":
                return _div(du, _add(Const(1.0), _pow(u, 2.0)))
        return Const(0.0)  # sign: its derivative is 0 wherever it exists

    def _format(self) -> str:
        return f"{self.func}({self.arg._format()})"


def _max_degree(a: Expr, b: Expr) -> int | None:
    left, right = a.polynomial_degree(), b.polynomial_degree()
    return None if left is None or right is None else max(left, right)


# ------------------------------------------------- simplifying constructors used by diff()


def _is(node: Expr, value: float) -> bool:
    return isinstance(node, Const) and node.value == value


def _foldable(node: Expr) -> bool:
    """Whether all children are numbers (so, bottom-up, whether the node is constant)."""
    return bool(node.children) and all(isinstance(child, Const) for child in node.children)


def _fold(node: Expr) -> Expr:
    """Replace a node whose children are all constants by its value, if that is finite."""
    if _foldable(node):
        with np.errstate(all="ignore"):
            value = float(node._eval(_ZERO, _ZERO))
        if math.isfinite(value):
            return Const(value)
    return node


def _add(a: Expr, b: Expr) -> Expr:
    if _is(a, 0.0):
        return b
    return a if _is(b, 0.0) else _fold(Add(a, b))


def _sub(a: Expr, b: Expr) -> Expr:
    if _is(b, 0.0):
        return a
    return _neg(b) if _is(a, 0.0) else _fold(Sub(a, b))


def _neg(a: Expr) -> Expr:
    if isinstance(a, Neg):
        return a.operand
    if isinstance(a, Mul) and isinstance(a.left, Const):  # -(2*x) -> -2*x
        return _mul(Const(-a.left.value), a.right)
    return _fold(Neg(a))


def _mul(a: Expr, b: Expr) -> Expr:
    if _is(a, 0.0) or _is(b, 0.0):
        return Const(0.0)
    if _is(a, 1.0) or _is(b, 1.0):
        return b if _is(a, 1.0) else a
    if _is(a, -1.0) or _is(b, -1.0):
        return _neg(b if _is(a, -1.0) else a)
    if isinstance(a, Const) and isinstance(b, Neg):  # 2*-x -> -2*x
        return _mul(Const(-a.value), b.operand)
    if isinstance(a, Const) and isinstance(b, Mul) and isinstance(b.left, Const):
        merged = _fold(Mul(a, b.left))  # 3*(2*x) -> 6*x
        if isinstance(merged, Const):
            return _mul(merged, b.right)
    return _fold(Mul(a, b))


def _div(a: Expr, b: Expr) -> Expr:
    if _is(a, 0.0):
        return Const(0.0)
    return a if _is(b, 1.0) else _fold(Div(a, b))


def _pow(a: Expr, n: float) -> Expr:
    if n == 0.0:
        return Const(1.0)
    return a if n == 1.0 else _fold(Pow(a, n))


def _call(func: str, a: Expr) -> Expr:
    return _fold(Call(func, a))


# ------------------------------------------------------------------------------ the parser
