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

from terracover.expr.inequality import Inequality
from terracover.expr.parser import parse_expression, parse_inequality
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
)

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
