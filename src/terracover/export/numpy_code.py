"""numpy source text for terracover's expression trees, for scripts that cannot import terracover.

:func:`emit_expression` turns an :class:`~terracover.expr.Expr` into a Python expression over
arrays ``x`` and ``y`` and the module ``np``; :func:`emit_constraint_function` writes a whole
function returning a constraint's value, gradient and Hessian. The text is built from the tree
node by node, from a whitelist of node types and functions: nothing a user wrote is copied into
the output or evaluated, so an exported script runs only the arithmetic the tree describes.

The emitted operations are the ones :meth:`Expr.evaluate` performs, in the same order (the tree's
own parenthesisation is kept, also where it only changes rounding), so the emitted code agrees
with terracover's evaluation to the last bit or so.
"""

from __future__ import annotations

import keyword
import math
from dataclasses import dataclass

from terracover.errors import ArgumentError
from terracover.expr import Add, Call, Const, Div, Expr, Inequality, Mul, Neg, Pow, Sub, Var

__all__ = [
    "ConstraintCode",
    "constraint_derivatives",
    "emit_constraint_function",
    "emit_expression",
]

#: numpy function called for each function name of :data:`terracover.expr.FUNCTIONS` (and the
#: internal ``sign``, which appears in derivatives of ``abs``).
NUMPY_FUNCTIONS: dict[str, str] = {
    "sin": "np.sin",
    "cos": "np.cos",
    "tan": "np.tan",
    "exp": "np.exp",
    "log": "np.log",
    "sqrt": "np.sqrt",
    "abs": "np.absolute",
    "tanh": "np.tanh",
    "sinh": "np.sinh",
    "cosh": "np.cosh",
    "arctan": "np.arctan",
    "sign": "np.sign",
}

# Printing precedences, loosest first (Python's, which are also the expression grammar's).
_SUM, _PRODUCT, _UNARY, _POWER, _ATOM = 1, 2, 3, 4, 5


def _number(value: float) -> str:
    """A float literal that reads back as exactly ``value``.

    Examples
    --------
    >>> _number(2.0), _number(0.7), _number(-1e-3)
    ('2.0', '0.7', '-0.001')
    """
    if not math.isfinite(value):
        raise ArgumentError(f"cannot export the non-finite constant {value!r}")
    return repr(float(value) + 0.0)  # + 0.0 turns -0.0 into 0.0


def _emit(node: Expr) -> tuple[str, int]:
    """``(text, precedence)`` of a node."""
    if isinstance(node, Const):
        text = _number(node.value)
        return text, _UNARY if text.startswith("-") else _ATOM
    if isinstance(node, Var):
        if node.name not in ("x", "y"):
            raise ArgumentError(f"cannot export the variable {node.name!r}")
        return node.name, _ATOM
    if isinstance(node, Neg):
        return "-" + _wrap(node.operand, _UNARY), _UNARY
    if isinstance(node, Add | Sub | Mul | Div):
        symbol, tight = {
            Add: (" + ", _SUM),
            Sub: (" - ", _SUM),
            Mul: (" * ", _PRODUCT),
            Div: (" / ", _PRODUCT),
        }[type(node)]
        # The right operand binds one level tighter: a - (b - c) and a*(b*c) keep their brackets.
        return f"{_wrap(node.left, tight)}{symbol}{_wrap(node.right, tight + 1)}", tight
    if isinstance(node, Pow):
        base = _wrap(node.base, _ATOM)
        if node.exponent.is_integer() and abs(node.exponent) <= 64:
            # Black's style: a simple base hugs the operator (x**2), others do not ((x - 1) ** 2).
            power = "**" if isinstance(node.base, Var) else " ** "
            return f"{base}{power}{int(node.exponent)}", _POWER
        # np.power, not **: a Python float ** a fraction would give a complex number.
        return f"np.power({_emit(node.base)[0]}, {_number(node.exponent)})", _ATOM
    if isinstance(node, Call):
        func = NUMPY_FUNCTIONS.get(node.func)
        if func is None:
            raise ArgumentError(f"cannot export the function {node.func!r}")
        return f"{func}({_emit(node.arg)[0]})", _ATOM
    raise ArgumentError(f"cannot export an expression node of type {type(node).__name__}")


def _wrap(node: Expr, tightness: int) -> str:
    text, precedence = _emit(node)
    return f"({text})" if precedence < tightness else text


def emit_expression(expr: Expr) -> str:
    """numpy source text of ``expr`` in the variables ``x`` and ``y`` (and the module ``np``).

    A constant expression gives a plain number; callers that need an array of the shape of ``x``
    wrap it (as :func:`emit_constraint_function` does).

    Raises
    ------
    ArgumentError
        A node or function outside the whitelist (cannot happen for parsed expressions).

    Examples
    --------
    >>> from terracover.expr import parse_expression
    >>> emit_expression(parse_expression("2*x**2 - y**2 - 1"))
    '2.0 * x**2 - y**2 - 1.0'
    >>> emit_expression(parse_expression("-(x - y)**0.5 + sin(x*y)"))
    '-np.power(x - y, 0.5) + np.sin(x * y)'
    """
    if not isinstance(expr, Expr):
        raise ArgumentError(f"expr must be an Expr, got {expr!r}")
    return _emit(expr)[0]


def constraint_derivatives(function: Expr) -> tuple[Expr, ...]:
    """``(g, g_x, g_y, g_xx, g_xy, g_yy)``: the function and its symbolic derivatives."""
    if not isinstance(function, Expr):
        raise ArgumentError(f"function must be an Expr, got {function!r}")
    gx, gy = function.diff("x"), function.diff("y")
    return (function, gx, gy, gx.diff("x"), gx.diff("y"), gy.diff("y"))


@dataclass(frozen=True)
class ConstraintCode:
    """The source of one emitted constraint function and what it computes.

    Attributes
    ----------
    name : str
        The Python function's name.
    text : str
        The constraint as ``g >= 0`` (for the docstring and messages).
    source : str
        ``def name(x, y): ...`` returning ``(g, g_x, g_y, g_xx, g_xy, g_yy)`` as arrays of the
        shape of ``x``.
    """

    name: str
    text: str
    source: str


def emit_constraint_function(
    name: str, inequality: Inequality, *, negate: bool = False
) -> ConstraintCode:
    """A numpy function of ``x, y`` returning ``g`` and its first and second derivatives.

    ``g`` is the inequality's function (``g >= 0`` is the allowed side), or its negative when
    ``negate`` (the outside of a forbidden region, as in
    :class:`terracover.world.species.Constraint`).

    Raises
    ------
    ArgumentError
        ``name`` is not a Python identifier (or is a keyword), ``inequality`` is not an
        :class:`~terracover.expr.Inequality`, or the expression cannot be exported.

    Examples
    --------
    >>> from terracover.expr import parse_inequality
    >>> code = emit_constraint_function("ground_0", parse_inequality("x + y**2 - 1 >= 0"))
    >>> namespace = {"np": __import__("numpy")}
    >>> exec(code.source, namespace)
    >>> [float(v) for v in namespace["ground_0"](1.0, 2.0)]
    [4.0, 1.0, 4.0, 0.0, 0.0, 2.0]
    """
    if not isinstance(name, str) or not name.isidentifier() or keyword.iskeyword(name):
        raise ArgumentError(f"{name!r} is not a valid Python function name")
    if not isinstance(inequality, Inequality):
        raise ArgumentError(f"inequality must be a parsed Inequality, got {inequality!r}")
    parts = constraint_derivatives(inequality.function)
    g = str(inequality.function)
    text = f"-({g}) >= 0" if negate else f"{g} >= 0"
    labels = ("g", "g_x", "g_y", "g_xx", "g_xy", "g_yy")
    lines = [
        f"def {name}(x, y):",
        f'    """{_docstring_text(text)}: value, gradient and Hessian of g."""',
        "    x = np.asarray(x, dtype=np.float64)",
        "    y = np.asarray(y, dtype=np.float64)",
    ]
    for label, expr in zip(labels, parts, strict=True):
        body = emit_expression(expr)
        if expr.is_constant:
            value = float(expr.evaluate(0.0, 0.0))
            body = f"np.full(np.broadcast(x, y).shape, {_number(-value if negate else value)})"
        else:
            if negate:
                body = f"-({body})"
            if not expr.variables >= {"x", "y"}:  # give it the shape of both arguments
                body = f"np.broadcast_to({body}, np.broadcast(x, y).shape)"
        lines.append(f"    {label} = {body}")
    lines.append(f"    return {', '.join(labels)}")
    return ConstraintCode(name=name, text=text, source="\n".join(lines) + "\n")


def _docstring_text(text: str) -> str:
    """The constraint text, safe inside a triple-quoted docstring."""
    return text.replace("\\", "\\\\").replace('"', "'")
