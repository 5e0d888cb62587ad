"""Whitelisted arithmetic expressions of named parameters.

Model coefficients may be numbers, parameter names or arithmetic of both, such
as ``"3*a*b**2"`` or ``"-m"``. Text from users and files is parsed here by a
small recursive-descent parser that accepts only

* numbers (``12``, ``0.5``, ``1e-3``),
* names (``a``, ``xi_1``),
* the operators ``+ - * / **`` and parentheses.

Nothing is ever passed to ``eval``, ``exec`` or ``sympy.sympify``; a function
call, an attribute, an unknown character or ``^`` is rejected with a one-line
:class:`~ofrf.errors.ExpressionError` that says where.

Examples
--------
>>> e = parse_expression("3*a*b**2")
>>> sorted(e.symbols())
['a', 'b']
>>> float(e.evaluate({"a": 2.0, "b": -0.5}))
1.5
>>> str(parse_expression("-(a + b)*c"))
'-(a + b)*c'
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Union

import numpy as np

from ..errors import ExpressionError

__all__ = [
    "Expr",
    "Number",
    "Symbol",
    "BinaryOp",
    "Negate",
    "parse_expression",
    "as_expr",
    "ExprLike",
]

_MAX_LENGTH = 2000
_MAX_DEPTH = 100

# precedence levels used for parsing and printing
_PREC_ADD = 1
_PREC_MUL = 2
_PREC_UNARY = 3
_PREC_POW = 4
_PREC_ATOM = 5


class Expr:
    """An immutable arithmetic expression of named parameters.

    Build one with :func:`parse_expression`, :func:`as_expr` or arithmetic on
    existing expressions (``Symbol("a") * 3``).
    """

    __slots__ = ()

    # -- interface -------------------------------------------------------
    def evaluate(self, values: Mapping[str, Any]) -> np.ndarray:
        """Evaluate numerically.

        Parameters
        ----------
        values
            Parameter name → value (a float or an array; arrays broadcast).

        Returns
        -------
        numpy.ndarray
            The value, shape of the broadcast of the values used (0-d for
            scalars).

        Raises
        ------
        ExpressionError
            If a name has no value or the result is not finite.
        """
        with np.errstate(all="ignore"):
            out = np.asarray(self._eval(values), dtype=float)
        if not (math.isfinite(out) if out.ndim == 0 else np.isfinite(out).all()):
            raise ExpressionError(f"expression '{self}' is not finite for the given parameter values")
        return out

    def symbols(self) -> frozenset[str]:
        """Names of the parameters the expression uses."""
        raise NotImplementedError

    def to_sympy(self) -> Any:
        """The same expression as a sympy object (built node by node, no parsing)."""
        raise NotImplementedError

    @property
    def is_constant(self) -> bool:
        """True when the expression uses no parameter."""
        return not self.symbols()

    # -- internals -------------------------------------------------------
    def _eval(self, values: Mapping[str, Any]) -> Any:
        raise NotImplementedError

    @property
    def _prec(self) -> int:
        raise NotImplementedError

    # -- arithmetic ------------------------------------------------------
    def __add__(self, other: ExprLike) -> Expr:
        return BinaryOp("+", self, as_expr(other))

    def __radd__(self, other: ExprLike) -> Expr:
        return BinaryOp("+", as_expr(other), self)

    def __sub__(self, other: ExprLike) -> Expr:
        return BinaryOp("-", self, as_expr(other))

    def __rsub__(self, other: ExprLike) -> Expr:
        return BinaryOp("-", as_expr(other), self)

    def __mul__(self, other: ExprLike) -> Expr:
        return BinaryOp("*", self, as_expr(other))

    def __rmul__(self, other: ExprLike) -> Expr:
        return BinaryOp("*", as_expr(other), self)

    def __truediv__(self, other: ExprLike) -> Expr:
        return BinaryOp("/", self, as_expr(other))

    def __rtruediv__(self, other: ExprLike) -> Expr:
        return BinaryOp("/", as_expr(other), self)

    def __pow__(self, other: ExprLike) -> Expr:
        return BinaryOp("**", self, as_expr(other))

    def __neg__(self) -> Expr:
        return Negate(self)


@dataclass(frozen=True, slots=True)
class Number(Expr):
    """A numeric constant."""

    value: float

    def __post_init__(self) -> None:
        v = float(self.value)
        if not math.isfinite(v):
            raise ExpressionError(f"number {self.value!r} is not finite")
        object.__setattr__(self, "value", v)

    def symbols(self) -> frozenset[str]:
        return frozenset()

    def to_sympy(self) -> Any:
        import sympy

        v = self.value
        if v.is_integer() and abs(v) < 2**53:
            return sympy.Integer(int(v))
        return sympy.Float(v)

    def _eval(self, values: Mapping[str, Any]) -> Any:
        return np.float64(self.value)

    @property
    def _prec(self) -> int:
        return _PREC_UNARY if self.value < 0 else _PREC_ATOM

    def __str__(self) -> str:
        return _format_number(self.value)


@dataclass(frozen=True, slots=True)
class Symbol(Expr):
    """A named parameter."""

    name: str

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _NAME_RE.fullmatch(self.name):
            raise ExpressionError(f"invalid parameter name {self.name!r}")

    def symbols(self) -> frozenset[str]:
        return frozenset((self.name,))

    def to_sympy(self) -> Any:
        import sympy

        return sympy.Symbol(self.name, real=True)

    def _eval(self, values: Mapping[str, Any]) -> Any:
        try:
            return np.asarray(values[self.name], dtype=float)
        except KeyError:
            raise ExpressionError(f"no value for parameter '{self.name}'") from None

    @property
    def _prec(self) -> int:
        return _PREC_ATOM

    def __str__(self) -> str:
        return self.name


_BINARY_PREC = {"+": _PREC_ADD, "-": _PREC_ADD, "*": _PREC_MUL, "/": _PREC_MUL, "**": _PREC_POW}


@dataclass(frozen=True, slots=True)
class BinaryOp(Expr):
    """``left op right`` with ``op`` one of ``+ - * / **``."""

    op: str
    left: Expr
    right: Expr

    def __post_init__(self) -> None:
        if self.op not in _BINARY_PREC:
            raise ExpressionError(f"operator {self.op!r} is not allowed")

    def symbols(self) -> frozenset[str]:
        return self.left.symbols() | self.right.symbols()

    def to_sympy(self) -> Any:
        a, b = self.left.to_sympy(), self.right.to_sympy()
        if self.op == "+":
            return a + b
        if self.op == "-":
            return a - b
        if self.op == "*":
            return a * b
        if self.op == "/":
            return a / b
        return a**b

    def _eval(self, values: Mapping[str, Any]) -> Any:
        a, b = self.left._eval(values), self.right._eval(values)
        if self.op == "+":
            return np.add(a, b)
        if self.op == "-":
            return np.subtract(a, b)
        if self.op == "*":
            return np.multiply(a, b)
        if self.op == "/":
            return np.divide(a, b)
        return np.power(a, b)

    @property
    def _prec(self) -> int:
        return _BINARY_PREC[self.op]

    def __str__(self) -> str:
        p = self._prec
        left, right = str(self.left), str(self.right)
        if self.op == "**":
            # right associative: the left operand needs parentheses at equal precedence
            if self.left._prec <= p:
                left = f"({left})"
            if self.right._prec < p:
                right = f"({right})"
            return f"{left}**{right}"
        if self.left._prec < p:
            left = f"({left})"
        if self.right._prec < p or (self.right._prec == p and self.op in "-/"):
            right = f"({right})"
        if self.op in "+-":
            return f"{left} {self.op} {right}"
        return f"{left}{self.op}{right}"


@dataclass(frozen=True, slots=True)
class Negate(Expr):
    """Unary minus."""

    operand: Expr

    def symbols(self) -> frozenset[str]:
        return self.operand.symbols()

    def to_sympy(self) -> Any:
        return -self.operand.to_sympy()

    def _eval(self, values: Mapping[str, Any]) -> Any:
        return np.negative(self.operand._eval(values))

    @property
    def _prec(self) -> int:
        return _PREC_UNARY

    def __str__(self) -> str:
        inner = str(self.operand)
        if self.operand._prec < _PREC_UNARY or (
            isinstance(self.operand, Number) and self.operand.value < 0
        ):
            inner = f"({inner})"
        return f"-{inner}"


ExprLike = Union[Expr, str, int, float]


def _format_number(v: float) -> str:
    if v.is_integer() and abs(v) < 1e16:
        return str(int(v))
    return repr(v)


# ---------------------------------------------------------------------------
# parser
# ---------------------------------------------------------------------------
_NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_TOKEN_RE = re.compile(
    r"""
    (?P<ws>\s+)
  | (?P<number>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)
  | (?P<name>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<op>\*\*|[+\-*/()])
    """,
    re.VERBOSE,
)


def _tokenize(text: str) -> list[tuple[str, str, int]]:
    tokens: list[tuple[str, str, int]] = []
    pos = 0
    while pos < len(text):
        m = _TOKEN_RE.match(text, pos)
        if m is None:
            ch = text[pos]
            if ch == "^":
                hint = "use ** for powers"
            elif ch == "." or ch == "[":
                hint = "attributes and indexing are not allowed"
            else:
                hint = "only numbers, names, + - * / ** and parentheses are allowed"
            raise ExpressionError(
                f"invalid expression '{text}': unexpected character {ch!r} at position {pos} ({hint})"
            )
        kind = m.lastgroup
        assert kind is not None
        if kind != "ws":
            tokens.append((kind, m.group(), pos))
        pos = m.end()
    return tokens


class _Parser:
    def __init__(self, text: str) -> None:
        self.text = text
        self.tokens = _tokenize(text)
        self.i = 0
        self.depth = 0

    def error(self, what: str, pos: int | None = None) -> ExpressionError:
        where = f" at position {pos}" if pos is not None else ""
        return ExpressionError(f"invalid expression '{self.text}': {what}{where}")

    def peek(self) -> tuple[str, str, int] | None:
        return self.tokens[self.i] if self.i < len(self.tokens) else None

    def take(self) -> tuple[str, str, int]:
        tok = self.tokens[self.i]
        self.i += 1
        return tok

    def parse(self) -> Expr:
        if not self.tokens:
            raise ExpressionError("invalid expression: empty")
        e = self.expr()
        tok = self.peek()
        if tok is not None:
            raise self.error(f"unexpected {tok[1]!r}", tok[2])
        return e

    def expr(self) -> Expr:
        self.depth += 1
        if self.depth > _MAX_DEPTH:
            raise self.error("nested too deeply")
        e = self.term()
        while (tok := self.peek()) is not None and tok[1] in ("+", "-"):
            self.take()
            e = BinaryOp(tok[1], e, self.term())
        self.depth -= 1
        return e

    def term(self) -> Expr:
        e = self.unary()
        while (tok := self.peek()) is not None and tok[1] in ("*", "/"):
            self.take()
            e = BinaryOp(tok[1], e, self.unary())
        return e

    def unary(self) -> Expr:
        tok = self.peek()
        if tok is not None and tok[1] in ("+", "-"):
            self.take()
            self.depth += 1
            if self.depth > _MAX_DEPTH:
                raise self.error("nested too deeply")
            operand = self.unary()
            self.depth -= 1
            if tok[1] == "+":
                return operand
            if isinstance(operand, Number):
                return Number(-operand.value)
            return Negate(operand)
        return self.power()

    def power(self) -> Expr:
        base = self.atom()
        tok = self.peek()
        if tok is not None and tok[1] == "**":
            self.take()
            return BinaryOp("**", base, self.unary())
        return base

    def atom(self) -> Expr:
        tok = self.peek()
        if tok is None:
            raise self.error("unexpected end")
        kind, value, pos = self.take()
        if kind == "number":
            return Number(float(value))
        if kind == "name":
            nxt = self.peek()
            if nxt is not None and nxt[1] == "(":
                raise self.error(f"function calls are not allowed ('{value}(')", pos)
            return Symbol(value)
        if value == "(":
            e = self.expr()
            close = self.peek()
            if close is None or close[1] != ")":
                raise self.error("missing ')'", pos)
            self.take()
            return e
        raise self.error(f"unexpected {value!r}", pos)


def parse_expression(text: str) -> Expr:
    """Parse an arithmetic expression of numbers and parameter names.

    Parameters
    ----------
    text
        The expression, e.g. ``"3*a*b"`` or ``"-m"``.

    Returns
    -------
    Expr

    Raises
    ------
    ExpressionError
        On anything outside the whitelist (function calls, attributes,
        ``^``, unknown characters), with the offending position.

    Examples
    --------
    >>> parse_expression("a*b**3")
    BinaryOp(op='*', left=Symbol(name='a'), right=BinaryOp(op='**', left=Symbol(name='b'), right=Number(value=3.0)))
    >>> parse_expression("sin(a)")
    Traceback (most recent call last):
    ...
    ofrf.errors.ExpressionError: invalid expression 'sin(a)': function calls are not allowed ('sin(') at position 0
    """
    if not isinstance(text, str):
        raise ExpressionError(f"expected an expression string, got {type(text).__name__}")
    if len(text) > _MAX_LENGTH:
        raise ExpressionError(f"invalid expression: longer than {_MAX_LENGTH} characters")
    return _Parser(text).parse()


def as_expr(value: ExprLike) -> Expr:
    """Convert a number, an expression string or an :class:`Expr` to an :class:`Expr`.

    Parameters
    ----------
    value
        A number (not a boolean), an expression string (parsed with :func:`parse_expression`) or an
        :class:`Expr` (returned as it is).

    Raises
    ------
    ExpressionError
        For a boolean, another type, or an invalid expression string.

    Examples
    --------
    >>> as_expr(2.5)
    Number(value=2.5)
    >>> str(as_expr("a + 1"))
    'a + 1'
    """
    if isinstance(value, Expr):
        return value
    if isinstance(value, bool):
        raise ExpressionError(f"expected a number or an expression, got {value!r}")
    if isinstance(value, (int, float, np.integer, np.floating)):
        return Number(float(value))
    if isinstance(value, str):
        return parse_expression(value)
    raise ExpressionError(f"expected a number or an expression, got {type(value).__name__} {value!r}")
