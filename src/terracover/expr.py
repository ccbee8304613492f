"""A small, whitelisted language for terrain inequalities such as ``2*x**2 - y**2 - 1 >= 0``.

Text is read by a hand-written tokenizer and recursive-descent parser into a tree of frozen
dataclasses (:class:`Expr`).  Nothing is ever handed to ``eval``, ``exec``, ``compile``, ``ast``
or sympy, so a scenario file cannot run code: anything outside the grammar below is refused
with an :class:`~terracover.errors.ExpressionError` that names what was found and its 1-based
column.  The tree is evaluated with vectorised numpy and differentiated symbolically, which
gives the gradients and Hessians the barrier functions need.

Grammar
-------
Precedence and associativity are those of Python::

    inequality := expression comparison expression
    comparison := ">=" | ">" | "<=" | "<"
    expression := term (("+" | "-") term)*          left-associative
    term       := unary (("*" | "/") unary)*         left-associative
    unary      := ("+" | "-") unary | power
    power      := atom ["**" unary]                 right-associative: x**2**0.5 == x**(2**0.5)
    atom       := number | name | function "(" expression ")" | "(" expression ")"

* **numbers**: ``3``, ``0.7``, ``.5``, ``1e-3``, ``2.5E+2``; they must be finite.
* **names**: the variables ``x`` and ``y`` and the constants ``pi`` and ``e``.
* **functions** (:data:`FUNCTIONS`), each with exactly one argument: ``sin``, ``cos``, ``tan``,
  ``exp``, ``log`` (natural), ``sqrt``, ``abs``, ``tanh``, ``sinh``, ``cosh``, ``arctan``.
* ``**`` binds tighter than unary minus, so ``-x**2`` is ``-(x**2)`` and ``2**-1`` is 0.5.
  ``^`` is refused (write ``**``); unary ``+`` is accepted and dropped.
* An inequality has exactly one comparison: ``0 < x < 1`` (write two inequalities), ``==``,
  ``!=`` and ``=`` are refused.  Spaces, tabs and newlines may separate tokens.

Everything else is refused: other names (``__import__``, ``lambda``, ``if``, ``nan``, ``inf``,
``X``...), attribute access (``x.real``), brackets ``[]``/``{}``, commas, quotes, ``;``,
``@``, ``%``, ``//``, implicit multiplication (``2x``)...

Bounds
------
* at most :data:`MAX_LENGTH` (1000) characters;
* at most :data:`MAX_DEPTH` (50) nesting levels, counting both open parentheses, unary signs,
  calls and exponents while parsing and the depth of the resulting tree (a chain of ``n``
  binary operators is ``n`` levels deep); the parser counts explicitly, so deep input is
  refused long before Python's recursion limit;
* the exponent of ``**`` must be a constant expression (no ``x`` or ``y``) with absolute value
  at most :data:`MAX_EXPONENT` (64): ``9**9**9`` is refused at once because ``9**9`` exceeds
  it; write a variable power ``a**b`` as ``exp(b*log(a))``;
* every subexpression without variables is folded to a number while parsing, and refused if
  that number is not finite (``1e308*10``, ``log(0)``, ``sqrt(-1)``); division by a constant
  zero is refused too.

Every refusal is an :class:`~terracover.errors.ExpressionError` (also for non-string input)
and takes at most a couple of milliseconds, as the text is read once, left to right; no other
exception escapes :func:`parse_expression` or :func:`parse_inequality`.

Evaluation follows numpy: outside a function's domain (``log(x)`` at ``x <= 0``) the value is
``nan`` or ``inf`` and no ``RuntimeWarning`` is emitted.  ``abs`` is not differentiable at 0;
its derivative is taken as ``sign(arg)``, which is 0 there (``sign`` is internal: it appears in
derivatives but cannot be written in an expression).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from numbers import Real
from typing import ClassVar, Literal, NamedTuple, NoReturn

import numpy as np
import numpy.typing as npt

from terracover.errors import ArgumentError, ExpressionError

__all__ = [
    "CONSTANTS",
    "FUNCTIONS",
    "MAX_DEPTH",
    "MAX_EXPONENT",
    "MAX_LENGTH",
    "VARIABLES",
    "Add",
    "Call",
    "Const",
    "Div",
    "Expr",
    "Inequality",
    "Mul",
    "Neg",
    "Pow",
    "Sub",
    "Var",
    "parse_expression",
    "parse_inequality",
]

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
_ALLOWED_NAMES = ", ".join((*VARIABLES, *CONSTANTS, *FUNCTIONS))
_SUGGEST = {"atan": "arctan", "ln": "log", "fabs": "abs"}

Array = npt.NDArray[np.float64]

# Printing precedences, loosest first; a child binding looser than its slot gets parentheses.
_SUM, _PRODUCT, _UNARY, _POWER, _ATOM = 1, 2, 3, 4, 5
_ZERO: Array = np.zeros(())


def _number(value: float) -> str:
    """Shortest text that reads back as exactly ``value`` (integers without ``.0``)."""
    if value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return repr(value)


# --------------------------------------------------------------------------- expression tree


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


class _Token(NamedTuple):
    kind: Literal["number", "name", "op", "compare", "end"]
    text: str
    column: int  # 1-based
    value: float = 0.0


_TOKEN = re.compile(
    r"(?P<number>(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?)"
    r"|(?P<name>[A-Za-z_][A-Za-z0-9_]*)"
    r"|(?P<symbol>\*\*|//|==|!=|>=|<=|>>|<<|[-+*/()<>=^,.'\"\[{])"
)
_COMPARISONS = (">=", "<=", ">", "<")
_ONE_COMPARISON = "an inequality has exactly one of >=, >, <=, <"
_REFUSED = {  # symbols the tokenizer recognises only to explain why they are refused
    "//": "floor division '//' is not supported; use '/'",
    "==": f"'==' is not supported; {_ONE_COMPARISON}",
    "!=": f"'!=' is not supported; {_ONE_COMPARISON}",
    ">>": "'>>' is not supported",
    "<<": "'<<' is not supported",
    "=": f"'=' is not supported; {_ONE_COMPARISON}",
    "^": "'^' is not supported; write powers with '**'",
    ",": "',' is not supported: every function takes exactly one argument",
    ".": "'.' is only allowed inside a number (no attribute access)",
    "'": "quotes (strings) are not supported",
    '"': "quotes (strings) are not supported",
    "[": "'[' is not supported; group with '(' and ')'",
    "{": "'{' is not supported; group with '(' and ')'",
}
_WHITESPACE = " \t\r\n"


def _quote(text: str) -> str:
    """The text for an error message: shortened, non-printable characters shown as '?'."""
    shown = text if len(text) <= 80 else text[:77] + "..."
    return '"' + "".join(c if c.isprintable() else "?" for c in shown) + '"'


def _describe(token: _Token) -> str:
    if token.kind == "end":
        return "the end of the text"
    text = token.text if len(token.text) <= 40 else token.text[:37] + "..."
    return f"{token.kind} {text!r}" if token.kind in ("number", "name") else repr(text)


class _Parser:
    """Recursive descent over a lazily tokenised string; parse methods return (tree, depth)."""

    def __init__(self, text: str) -> None:
        self.text = text
        self.pos = 0
        self.nesting = 0
        self.token = self._lex()

    def fail(self, what: str, column: int, hint: str = "") -> NoReturn:
        message = f"{what} at column {column} of {_quote(self.text)}"
        raise ExpressionError(f"{message}; {hint}" if hint else message)

    # -- tokens
    def _lex(self) -> _Token:
        text, pos = self.text, self.pos
        while pos < len(text) and text[pos] in _WHITESPACE:
            pos += 1
        column = pos + 1
        if pos == len(text):
            self.pos = pos
            return _Token("end", "", column)
        match = _TOKEN.match(text, pos)
        if match is None:
            self.fail(f"character {text[pos]!r} is not supported", column)
        self.pos, word = match.end(), match.group()
        if match.lastgroup == "name":
            return _Token("name", word, column)
        if match.lastgroup == "number":
            value = float(word)
            if not math.isfinite(value):
                self.fail(f"number {word[:40]!r} is not finite", column)
            return _Token("number", word, column, value)
        if word in _REFUSED:
            self.fail(_REFUSED[word], column)
        return _Token("compare" if word in _COMPARISONS else "op", word, column)

    def advance(self) -> _Token:
        token, self.token = self.token, self._lex()
        return token

    def unexpected(self, expected: str = "") -> NoReturn:
        token = self.token
        self.check_name(token)
        found = _describe(token)
        what = f"expected {expected} but found {found}" if expected else f"unexpected {found}"
        hint = ""
        if token.kind in ("number", "name") or token.text == "(":
            hint = "implicit multiplication is not supported; write '*' between factors"
        elif token.text == ")":
            hint = "this ')' has no matching '('"
        self.fail(what, token.column, hint)

    def check_name(self, token: _Token) -> None:
        name = token.text
        if token.kind == "name" and name not in (*VARIABLES, *CONSTANTS, *FUNCTIONS):
            hint = f"did you mean {_SUGGEST[name]!r}? " if name in _SUGGEST else ""
            self.fail(
                f"unknown name {name[:40]!r}",
                token.column,
                f"{hint}allowed names: {_ALLOWED_NAMES}",
            )

    def enter(self, column: int) -> None:
        self.nesting += 1
        if self.nesting > MAX_DEPTH:
            self.fail(f"expression nested more than {MAX_DEPTH} levels deep", column)

    # -- tree building: depth bound, division by zero, constant folding
    def node(self, node: Expr, depth: int, column: int) -> tuple[Expr, int]:
        if depth > MAX_DEPTH:
            hint = "a chain of n operators nests n levels; group long sums with parentheses"
            self.fail(f"expression nested more than {MAX_DEPTH} levels deep", column, hint)
        if isinstance(node, Div) and _is(node.right, 0.0):
            self.fail("division by zero", column)
        folded = _fold(node)
        if folded is node and _foldable(node):  # _fold only declines a non-finite value
            self.fail(f"constant {str(node)[:60]!r} is not a finite number", column)
        return folded, depth if folded is node else 1

    # -- grammar
    def parse_expression(self) -> Expr:
        tree, _ = self.sum()
        if self.token.kind == "compare":
            self.fail(f"comparison {self.token.text!r} is not allowed here", self.token.column)
        if self.token.kind != "end":
            self.unexpected()
        return tree

    def parse_inequality(self) -> tuple[Expr, str]:
        left, depth = self.sum()
        if self.token.kind != "compare":
            if self.token.kind == "end":
                self.fail("missing comparison", self.token.column, _ONE_COMPARISON)
            self.unexpected("an operator or a comparison")
        comparison = self.advance()
        right, right_depth = self.sum()
        if self.token.kind == "compare":
            self.fail(
                f"second comparison {self.token.text!r}",
                self.token.column,
                f"chained comparisons are not supported; {_ONE_COMPARISON} "
                "(write two inequalities)",
            )
        if self.token.kind != "end":
            self.unexpected()
        # g >= 0 with g = left - right for > and >=, right - left for < and <=.
        if comparison.text.startswith("<"):
            left, right, depth, right_depth = right, left, right_depth, depth
        if _is(right, 0.0):
            return left, comparison.text
        if _is(left, 0.0):
            difference, _ = self.node(Neg(right), right_depth + 1, comparison.column)
        else:
            depth = max(depth, right_depth) + 1
            difference, _ = self.node(Sub(left, right), depth, comparison.column)
        return difference, comparison.text

    def sum(self) -> tuple[Expr, int]:
        left, depth = self.term()
        while self.token.text in ("+", "-") and self.token.kind == "op":
            op = self.advance()
            right, right_depth = self.term()
            cls = Add if op.text == "+" else Sub
            left, depth = self.node(cls(left, right), max(depth, right_depth) + 1, op.column)
        return left, depth

    def term(self) -> tuple[Expr, int]:
        left, depth = self.unary()
        while self.token.text in ("*", "/") and self.token.kind == "op":
            op = self.advance()
            right, right_depth = self.unary()
            cls = Mul if op.text == "*" else Div
            left, depth = self.node(cls(left, right), max(depth, right_depth) + 1, op.column)
        return left, depth

    def unary(self) -> tuple[Expr, int]:
        if self.token.text not in ("+", "-") or self.token.kind != "op":
            return self.power()
        op = self.advance()
        self.enter(op.column)
        operand, depth = self.unary()
        self.nesting -= 1
        if op.text == "+":
            return operand, depth
        return self.node(Neg(operand), depth + 1, op.column)

    def power(self) -> tuple[Expr, int]:
        base, depth = self.atom()
        if self.token.text != "**":
            return base, depth
        op = self.advance()
        self.enter(op.column)
        exponent, _ = self.unary()
        self.nesting -= 1
        if not isinstance(exponent, Const):  # constants are folded, so this means x or y
            uses = " and ".join(sorted(exponent.variables))
            self.fail(
                f"the exponent of '**' must be a constant but uses {uses}",
                op.column,
                "write a variable power a**b as exp(b*log(a))",
            )
        if abs(exponent.value) > MAX_EXPONENT:
            self.fail(
                f"exponent {_number(exponent.value)} of '**' exceeds {_number(MAX_EXPONENT)} "
                "in absolute value",
                op.column,
            )
        return self.node(Pow(base, exponent.value), depth + 1, op.column)

    def atom(self) -> tuple[Expr, int]:
        token = self.token
        if token.kind == "number":
            self.advance()
            return Const(token.value), 1
        if token.text == "(":
            self.advance()
            self.enter(token.column)
            inner = self.sum()
            self.close(token)
            return inner
        if token.kind != "name":
            self.unexpected("a number, a name or '('")
        name = token.text
        if name in VARIABLES:
            self.advance()
            return Var("x" if name == "x" else "y"), 1
        if name in CONSTANTS:
            self.advance()
            return Const(CONSTANTS[name]), 1
        self.check_name(token)
        self.advance()
        if self.token.text != "(":
            self.fail(
                f"function {name!r} must be called with one argument, as in {name}(x)", token.column
            )
        opening = self.advance()
        self.enter(opening.column)
        arg, depth = self.sum()
        self.close(opening)
        return self.node(Call(name, arg), depth + 1, token.column)

    def close(self, opening: _Token) -> None:
        if self.token.text != ")":
            self.unexpected(f"')' to close the '(' at column {opening.column}")
        self.advance()
        self.nesting -= 1


def _parser(text: object) -> _Parser:
    if not isinstance(text, str):
        raise ExpressionError(f"an expression must be a string, not {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(
            f"expression is {len(text)} characters long; the limit is {MAX_LENGTH}"
        )
    parser = _Parser(text)
    if parser.token.kind == "end":
        raise ExpressionError("empty expression")
    return parser


def parse_expression(text: str) -> Expr:
    """Parse an expression (no comparison) into an :class:`Expr` tree.

    Parameters
    ----------
    text : str
        Text in the grammar of this module (see the module documentation).

    Returns
    -------
    Expr
        The tree, with constant subexpressions folded to numbers.

    Raises
    ------
    ExpressionError
        For any text outside the grammar or its bounds, and for non-string input.

    Examples
    --------
    >>> e = parse_expression("-x**2 + 2*pi")
    >>> str(e)
    '-x**2 + 6.283185307179586'
    >>> parse_expression("x ^ 2")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    terracover.errors.ExpressionError: '^' is not supported; write powers with '**' at column 3...
    """
    try:
        return _parser(text).parse_expression()
    except RecursionError:  # cannot happen within MAX_DEPTH; kept so the contract holds
        raise ExpressionError("expression nested too deeply") from None


def parse_inequality(text: str) -> Inequality:
    """Parse an inequality such as ``"x + y**2 - 1 >= 0"`` into an :class:`Inequality`.

    ``a >= b`` and ``a > b`` give ``g = a - b``; ``a <= b`` and ``a < b`` give ``g = b - a``
    (a zero side is dropped), so that the set is ``g >= 0`` (``g > 0`` when strict).

    Raises
    ------
    ExpressionError
        For any text outside the grammar or its bounds, and for non-string input.

    Examples
    --------
    >>> ineq = parse_inequality("x < 0")
    >>> str(ineq), ineq.strict
    ('-x > 0', True)
    >>> str(parse_inequality("x**2 <= 1 - y"))
    '1 - y - x**2 >= 0'
    >>> parse_inequality("0 < x < 1")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    terracover.errors.ExpressionError: second comparison '<' at column 7 of "0 < x < 1"; ...
    """
    try:
        function, comparison = _parser(text).parse_inequality()
        return Inequality(text=text, function=function, strict=comparison in (">", "<"))
    except RecursionError:  # cannot happen within MAX_DEPTH; kept so the contract holds
        raise ExpressionError("inequality nested too deeply") from None


# --------------------------------------------------------------------------- inequalities


def _coordinates(points: npt.ArrayLike) -> tuple[Array, Array]:
    """Split ``(m, 2)`` points (or one ``(2,)`` point) into x and y; ArgumentError otherwise."""
    try:
        array = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ArgumentError(f"points must be a numeric (m, 2) array: {exc}") from None
    if array.shape[-1:] != (2,) or array.ndim not in (1, 2):
        raise ArgumentError(f"points must be an (m, 2) array or one (2,) point, got {array.shape}")
    return array[..., 0], array[..., 1]


@dataclass(frozen=True)
class Inequality:
    """The set ``{p : function(p) >= 0}`` (``> 0`` if ``strict``) of a parsed inequality.

    Methods take points as an ``(m, 2)`` array, one row per point, and then return arrays with
    a leading axis of length ``m``; a single ``(2,)`` point drops that axis.  Other shapes
    raise :class:`~terracover.errors.ArgumentError` (not :class:`ExpressionError`, which is
    only for parsing).

    Examples
    --------
    >>> ineq = parse_inequality("x + y**2 - 1 >= 0")
    >>> pts = [[0.0, 2.0], [1.0, -1.0]]
    >>> ineq.value(pts).tolist()
    [3.0, 1.0]
    >>> ineq.gradient(pts).tolist()
    [[1.0, 4.0], [1.0, -2.0]]
    >>> ineq.hessian([0.0, 0.0]).tolist()
    [[0.0, 0.0], [0.0, 2.0]]
    >>> ineq.contains([[0.0, 0.0], [1.0, 0.0]]).tolist()
    [False, True]
    """

    text: str
    function: Expr
    strict: bool = False
    _gradient: tuple[Expr, Expr] = field(init=False, repr=False, compare=False)
    _hessian: tuple[Expr, Expr, Expr] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.function, Expr):
            raise ArgumentError(f"function must be an Expr, not {type(self.function).__name__}")
        if not isinstance(self.text, str):
            raise ArgumentError(f"text must be a string, not {type(self.text).__name__}")
        # Differentiate once here; the controller evaluates these at every step.
        gx, gy = self.function.diff("x"), self.function.diff("y")
        object.__setattr__(self, "_gradient", (gx, gy))
        object.__setattr__(self, "_hessian", (gx.diff("x"), gx.diff("y"), gy.diff("y")))

    def value(self, points: npt.ArrayLike) -> Array:
        """``g`` at the points: shape ``(m,)`` (or ``()`` for one point)."""
        x, y = _coordinates(points)
        return self.function.evaluate(x, y)

    def gradient(self, points: npt.ArrayLike) -> Array:
        """``(dg/dx, dg/dy)`` at the points: shape ``(m, 2)`` (or ``(2,)``)."""
        x, y = _coordinates(points)
        return np.stack([d.evaluate(x, y) for d in self._gradient], axis=-1)

    def hessian(self, points: npt.ArrayLike) -> Array:
        """Second derivatives ``[[gxx, gxy], [gxy, gyy]]``: shape ``(m, 2, 2)`` (or ``(2, 2)``)."""
        x, y = _coordinates(points)
        gxx, gxy, gyy = (d.evaluate(x, y) for d in self._hessian)
        rows = [np.stack([gxx, gxy], axis=-1), np.stack([gxy, gyy], axis=-1)]
        return np.stack(rows, axis=-2)

    def contains(self, points: npt.ArrayLike, tol: float = 0.0) -> npt.NDArray[np.bool_]:
        """Whether ``g >= -tol`` at each point (``nan`` counts as outside).

        Strict and non-strict inequalities are treated alike: a terrain boundary has zero
        area, so strictness only matters on the boundary itself, where ``tol`` decides anyway.
        """
        if isinstance(tol, bool) or not isinstance(tol, Real) or not tol >= 0.0:
            raise ArgumentError(f"tol must be a non-negative number, got {tol!r}")
        return self.value(points) >= -tol

    def __str__(self) -> str:
        return f"{self.function} {'>' if self.strict else '>='} 0"
