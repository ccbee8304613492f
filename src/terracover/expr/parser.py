"""Reading text: the tokenizer and the recursive-descent parser of the inequality language.

See :mod:`terracover.expr` for the grammar.
"""

from __future__ import annotations

import math
import re
from typing import Literal, NamedTuple, NoReturn

from terracover.errors import ExpressionError
from terracover.expr.inequality import Inequality
from terracover.expr.tree import (
    CONSTANTS,
    FUNCTIONS,
    MAX_DEPTH,
    MAX_EXPONENT,
    MAX_LENGTH,
    VARIABLES,
    Add,
    Call,
    Const,
    Div,
    Expr,
    Mul,
    Neg,
    Pow,
    Sub,
    Var,
    _fold,
    _foldable,
    _is,
    _number,
)

#: Every name the language knows, for error messages; names users try that mean one of them.
_ALLOWED_NAMES = ", ".join((*VARIABLES, *CONSTANTS, *FUNCTIONS))
_SUGGEST = {"atan": "arctan", "ln": "log", "fabs": "abs"}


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
