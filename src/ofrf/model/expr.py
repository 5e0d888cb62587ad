"""Whitelisted arithmetic expressions of named parameters.

Model coefficients may be numbers, parameter names or arithmetic of both, such
as ``"3*a*b**2"`` or ``"-m"``. Text from users and files is parsed here by a
small operator-precedence parser (explicit stacks, no recursion) that accepts
only

* numbers (``12``, ``0.5``, ``1e-3``; ASCII digits),
* names (``a``, ``xi_1``),
* the operators ``+ - * / **`` and parentheses.

Nothing is ever passed to ``eval``, ``exec`` or ``sympy.sympify``; a function
call, an attribute, an unknown character or ``^`` is rejected with a one-line
:class:`~ofrf.errors.ExpressionError` that says where.

Budgets
-------
No text can hang the program, exhaust its memory or overflow Python's stack:
the parser refuses, with a one-line message, text longer than
:data:`MAX_LENGTH`, nesting deeper than :data:`MAX_DEPTH`, a degree above
:data:`MAX_DEGREE` (``v**1e300``, ``(v*x)**40``, ``v**n``) and expressions
whose expansion as a polynomial would take more than
:data:`MAX_EXPANSION_COST` monomial products (``(v + x + 1)**60``) — before
anything is expanded (:func:`check_expression`).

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
    "check_expression",
    "as_expr",
    "ExprLike",
    "MAX_LENGTH",
    "MAX_DEPTH",
    "MAX_DEGREE",
    "MAX_EXPANSION_COST",
    "SHORT_TEXT_LIMIT",
    "short_text",
]

MAX_LENGTH = 2000
"""Longest expression text, characters (a damper law or a coefficient is a line, not a document)."""

MAX_DEPTH = 100
"""Deepest nesting: levels of parentheses, signs and powers in text, and the height of an expression tree.

Evaluation, printing, conversion to sympy and the polynomial expansion walk the tree recursively, about
one Python frame per level; 100 keeps them an order of magnitude below Python's default recursion limit
(1000) even when called deep inside a study, a command or a test runner. Hand-written coefficients nest a
few levels; long flat sums and products are built balanced, so ``"v + v + … + v"`` (999 terms) is only
about 10 levels deep.
"""

MAX_DEGREE = 64
"""Largest total degree of a monomial: of an expression (every name counted as a variable) and of a model term.

The thesis models and the Volterra engine use degrees up to about 10; above that a polynomial
characteristic in SI units is ill-conditioned in double precision (``0.5**64 ≈ 5e-20`` against
``2**64 ≈ 2e19``) and its expansion, its coefficient arrays and the solvers' work grow with the degree.
64 leaves ample room for any realistic law while bounding every loop and array that a degree sizes (an
exponent of ``1e300`` used to loop ``range(int(1e300))``).
"""

MAX_EXPANSION_COST = 100_000
"""Most monomial products (an upper bound, names counted as variables) that expanding one expression may take.

Each product costs about a microsecond in :func:`~ofrf.volterra.polynomial.expr_polynomial`, so an accepted
expression expands in well under a second; ``(v + x + 1)**60`` (about 1e5 products on 1891 monomials) is
refused before it is expanded, ``(v + x + 1)**12`` (about 1e3) is not.
"""

_MAX_LENGTH = MAX_LENGTH  # former private names
_MAX_DEPTH = MAX_DEPTH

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
        if isinstance(self.value, bool):
            raise ExpressionError(f"expected a number, got {self.value!r}")
        try:
            v = float(self.value)
        except (TypeError, ValueError, OverflowError):
            raise ExpressionError(f"number {short_text(repr(self.value))} is not a finite float") from None
        if not math.isfinite(v):
            raise ExpressionError(f"number {short_text(repr(self.value))} is not finite")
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
# messages
# ---------------------------------------------------------------------------
SHORT_TEXT_LIMIT = 60
"""Longest text, characters, that :func:`short_text` quotes in a message before cutting it."""


def short_text(text: str, limit: int = SHORT_TEXT_LIMIT) -> str:
    """``text`` for a one-line message: control and other non-printable characters escaped, long text cut.

    Parameters
    ----------
    text
        The text to quote (an expression, a file name, a value's ``repr``).
    limit
        Longest result, characters; longer text is cut and ends in ``...``.

    Returns
    -------
    str

    Examples
    --------
    >>> short_text("x" * 100, 10)
    'xxxxxxx...'
    """
    shown = "".join(ch if ch.isprintable() else ascii(ch)[1:-1] for ch in text[: limit + 1])
    return shown if len(shown) <= limit and len(text) <= limit else shown[: limit - 3] + "..."


class _BudgetError(Exception):
    """Internal: an expression exceeds a budget; the text says which (turned into an ExpressionError)."""


# ---------------------------------------------------------------------------
# parser
# ---------------------------------------------------------------------------
_NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
# ASCII only: ``\d`` and ``\s`` would also match other scripts' digits and spaces, which float() reads
_TOKEN_RE = re.compile(
    r"""
    (?P<ws>[ \t\r\n\f\v]+)
  | (?P<number>(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?)
  | (?P<name>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<op>\*\*|[+\-*/()])
    """,
    re.VERBOSE,
)

# binary operators: precedence and associativity; prefix signs bind between ``* /`` and ``**``
_BINARY = {"+": (_PREC_ADD, True), "-": (_PREC_ADD, True), "*": (_PREC_MUL, True), "/": (_PREC_MUL, True),
           "**": (_PREC_POW, False)}
_SIGNS = {"+": "pos", "-": "neg"}
# chains of up to this many operands stay left-deep (``a - b - c`` prints as it was written); longer
# ones are rebuilt balanced so that their depth grows with the logarithm of their length
_CHAIN_FLAT = 16


class _Chain:
    """A left-associative run ``first op1 t1 op2 t2 …`` of one precedence group, still being parsed."""

    __slots__ = ("group", "first", "rest")

    def __init__(self, group: int, first: Expr, rest: list[tuple[str, Expr]]) -> None:
        self.group = group
        self.first = first
        self.rest = rest


def _balanced(op: str, items: list[Expr]) -> Expr:
    """``items[0] op items[1] op …`` for an associative ``op`` (``+`` or ``*``), as a balanced tree."""
    if len(items) == 1:
        return items[0]
    mid = len(items) // 2
    return BinaryOp(op, _balanced(op, items[:mid]), _balanced(op, items[mid:]))


def _finish(value: Expr | _Chain) -> Expr:
    """The expression of a finished operand (a chain becomes a tree)."""
    if not isinstance(value, _Chain):
        return value
    if len(value.rest) < _CHAIN_FLAT:
        e = value.first
        for op, t in value.rest:
            e = BinaryOp(op, e, t)
        return e
    # t0 - t1 + t2 - t3 - t4 … = (t0 - t1) + (t2 - t3 - t4) + …: split at every + (or *), then each
    # long segment t - u - w … = t - (u + w + …), or t / u / w … = t / (u*w*…); every piece is balanced
    up, down = ("+", "-") if value.group == _PREC_ADD else ("*", "/")
    segments: list[list[Expr]] = [[value.first]]
    for op, t in value.rest:
        if op == up:
            segments.append([t])
        else:
            segments[-1].append(t)
    pieces = []
    for seg in segments:
        if len(seg) <= _CHAIN_FLAT:
            e = seg[0]
            for t in seg[1:]:
                e = BinaryOp(down, e, t)
        else:
            e = BinaryOp(down, seg[0], _balanced(up, seg[1:]))
        pieces.append(e)
    return _balanced(up, pieces)


class _Parser:
    """Operator-precedence parser with explicit stacks (no recursion, so no ``RecursionError``).

    Nesting (open parentheses, prefix signs and the right operands of ``**``) is counted and bounded by
    :data:`MAX_DEPTH`; runs of ``+ -`` or ``* /`` are collected and built balanced when long.
    """

    def __init__(self, text: str) -> None:
        self.text = text
        self.tokens = self.tokenize(text)

    def error(self, what: str, pos: int | None = None) -> ExpressionError:
        where = f" at position {pos}" if pos is not None else ""
        return ExpressionError(f"invalid expression '{short_text(self.text)}': {what}{where}")

    def tokenize(self, text: str) -> list[tuple[str, str, int]]:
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
                raise ExpressionError(f"invalid expression '{short_text(text)}': unexpected character {ch!r} at "
                                      f"position {pos} ({hint})")
            kind = m.lastgroup
            assert kind is not None
            if kind != "ws":
                tokens.append((kind, m.group(), pos))
            pos = m.end()
        return tokens

    def number(self, value: str, pos: int) -> Number:
        v = float(value)
        if not math.isfinite(v):
            raise self.error(f"number {value[:20]}{'...' if len(value) > 20 else ''} is too large for a float",
                             pos)
        return Number(v)

    def parse(self) -> Expr:
        tokens = self.tokens
        if not tokens:
            raise ExpressionError("invalid expression: empty")
        ops: list[tuple[str, int]] = []  # "(", "pos", "neg", or a binary operator; with its position
        vals: list[Expr | _Chain] = []
        nesting = 0
        expect_operand = True
        for i, (kind, value, pos) in enumerate(tokens):
            if expect_operand:
                if kind == "number":
                    vals.append(self.number(value, pos))
                    expect_operand = False
                elif kind == "name":
                    if i + 1 < len(tokens) and tokens[i + 1][1] == "(":
                        raise self.error(f"function calls are not allowed ('{value}(')", pos)
                    vals.append(Symbol(value))
                    expect_operand = False
                elif value == "(" or value in _SIGNS:
                    nesting += 1
                    if nesting > MAX_DEPTH:
                        raise self.nested()
                    ops.append((value if value == "(" else _SIGNS[value], pos))
                else:
                    raise self.error(f"unexpected {value!r}", pos)
            elif kind == "op" and value in _BINARY:
                prec, left_assoc = _BINARY[value]
                while ops and ops[-1][0] != "(":
                    top = ops[-1][0]
                    top_prec = _PREC_UNARY if top in ("pos", "neg") else _BINARY[top][0]
                    if top_prec > prec or (top_prec == prec and left_assoc):
                        nesting -= self.reduce(ops.pop()[0], vals)
                    else:
                        break
                if value == "**":
                    nesting += 1
                    if nesting > MAX_DEPTH:
                        raise self.nested()
                ops.append((value, pos))
                expect_operand = True
            elif value == ")":
                while ops and ops[-1][0] != "(":
                    nesting -= self.reduce(ops.pop()[0], vals)
                if not ops:
                    raise self.error("unexpected ')'", pos)
                ops.pop()
                nesting -= 1
            else:
                raise self.error(f"unexpected {value!r}", pos)
        if expect_operand:
            raise self.error("unexpected end")
        while ops:
            op, pos = ops.pop()
            if op == "(":
                raise self.error("missing ')'", pos)
            self.reduce(op, vals)
        assert len(vals) == 1
        return _finish(vals[0])

    def nested(self) -> ExpressionError:
        return self.error(f"nested too deeply (more than {MAX_DEPTH} levels of parentheses, signs and powers)")

    @staticmethod
    def reduce(op: str, vals: list[Expr | _Chain]) -> int:
        """Apply ``op`` to the operands on top of ``vals``; return 1 for a nesting operator, else 0."""
        right = _finish(vals.pop())
        if op == "neg":
            vals.append(Number(-right.value) if isinstance(right, Number) else Negate(right))
            return 1
        if op == "pos":
            vals.append(right)
            return 1
        left = vals.pop()
        if op == "**":
            vals.append(BinaryOp("**", _finish(left), right))
            return 1
        group = _BINARY[op][0]
        if isinstance(left, _Chain) and left.group == group:
            left.rest.append((op, right))
            vals.append(left)
        else:
            vals.append(_Chain(group, _finish(left), [(op, right)]))
        return 0


# ---------------------------------------------------------------------------
# budgets
# ---------------------------------------------------------------------------
def _children(e: Expr) -> tuple[Expr, ...]:
    if isinstance(e, BinaryOp):
        return (e.left, e.right)
    if isinstance(e, Negate):
        return (e.operand,)
    if isinstance(e, (Number, Symbol)):
        return ()
    raise _BudgetError(f"unsupported expression node {type(e).__name__}")


@dataclass(frozen=True, slots=True)
class _Size:
    """Bounds of one node: tree height, degree, monomial count and expansion cost (see :func:`check_expression`)."""

    height: int
    degree: int
    names: frozenset[str]
    monomials: int
    cost: int
    value: float | None  # the value of a node without names


def _monomial_bound(structural: int, names: frozenset[str], degree: int) -> int:
    """At most ``structural`` monomials, and no more than there are of degree ≤ ``degree`` in ``names``."""
    if degree > MAX_DEGREE**2:  # only in a divisor (see _size); the structural count bounds it
        return structural
    return min(structural, math.comb(len(names) + degree, degree))


def _size(e: Expr, kids: list[_Size], strict: bool = True) -> _Size:
    """The bounds of ``e`` from those of its children (raises :class:`_BudgetError`).

    ``strict=False`` for a node inside a divisor: a polynomial needs a constant divisor, so its degree is no
    monomial's degree and is not bounded (``a/b/c/…`` is built as ``a/(b*c*…)``); exponents and the expansion
    cost still are.
    """
    if isinstance(e, Number):
        return _Size(1, 0, frozenset(), 1, 0, e.value)
    if isinstance(e, Symbol):
        return _Size(1, 1, frozenset((e.name,)), 1, 0, None)
    height = 1 + max(k.height for k in kids)
    if isinstance(e, Negate):
        (a,) = kids
        value = None if a.value is None else -a.value
        return _Size(height, a.degree, a.names, a.monomials, a.cost + a.monomials, value)
    a, b = kids
    names = a.names | b.names
    cost = a.cost + b.cost
    with np.errstate(all="ignore"):
        if a.value is not None and b.value is not None:
            fa, fb = np.float64(a.value), np.float64(b.value)
            v = {"+": fa + fb, "-": fa - fb, "*": fa * fb, "/": np.divide(fa, fb), "**": np.power(fa, fb)}[e.op]
            return _Size(height, 0, names, 1, cost, float(v))
    if e.op in ("+", "-"):
        degree = max(a.degree, b.degree)
        return _Size(height, degree, names, _monomial_bound(a.monomials + b.monomials, names, degree),
                     cost + a.monomials + b.monomials, None)
    if e.op == "*":
        degree = a.degree + b.degree
        if strict:
            _check_degree(degree)
        return _Size(height, degree, names, _monomial_bound(a.monomials * b.monomials, names, degree),
                     cost + a.monomials * b.monomials, None)
    if e.op == "/":
        # polynomial only when the divisor is a constant: it adds no degree
        return _Size(height, a.degree, names, a.monomials, cost + a.monomials, None)
    # power
    if a.value is not None:  # a constant base: a number, whatever the exponent
        return _Size(height, 0, names, 1, cost, None)
    if b.value is None:
        raise _BudgetError(f"a name in the exponent of '{short_text(str(e.left))}' is not allowed (the exponent of an "
                           f"expression with names must be a number, at most the maximum degree {MAX_DEGREE})")
    p = b.value
    if not math.isfinite(p):
        raise _BudgetError(f"exponent of '{short_text(str(e.left))}' is not finite ({p})")
    if abs(p) > MAX_DEGREE:
        raise _BudgetError(f"exponent {p:g} of '{short_text(str(e.left))}' is out of range (more than the maximum "
                           f"degree {MAX_DEGREE})")
    degree = a.degree * math.ceil(abs(p))
    if strict:
        _check_degree(degree)
    if p < 0 or p != int(p):  # not a polynomial: expanding it stops at once; numerically a plain power
        return _Size(height, degree, names, a.monomials, cost, None)
    # repeated multiplication: result so far (k - 1 factors) times the base, for k = 1 … p
    monomials = 1
    for k in range(1, int(p) + 1):
        cost += monomials * a.monomials
        monomials = _monomial_bound(monomials * a.monomials, a.names, a.degree * k)
        if cost > MAX_EXPANSION_COST:
            break
    return _Size(height, degree, names, monomials, cost, None)


def _check_degree(degree: int) -> None:
    if degree > MAX_DEGREE:
        raise _BudgetError(f"degree {degree} is more than the maximum degree {MAX_DEGREE}")


def _measure(expr: Expr) -> _Size:
    """The bounds of ``expr``, node by node without recursion; shared sub-expressions are measured once.

    Raises
    ------
    _BudgetError
        As soon as a node exceeds a budget.
    """
    sizes: dict[int, _Size] = {}
    # (node, depth, children already pushed, inside a divisor)
    stack: list[tuple[Expr, int, bool, bool]] = [(expr, 1, False, False)]
    while stack:
        node, depth, expanded, divisor = stack.pop()
        key = id(node)
        if key in sizes:
            continue
        if depth > MAX_DEPTH:
            raise _BudgetError(f"nested too deeply (more than {MAX_DEPTH} levels)")
        kids = _children(node)
        if not expanded and kids:
            stack.append((node, depth, True, divisor))
            for i, k in enumerate(kids):
                if id(k) not in sizes:
                    in_divisor = divisor or (i == 1 and isinstance(node, BinaryOp) and node.op == "/")
                    stack.append((k, depth + 1, False, in_divisor))
            continue
        size = _size(node, [sizes[id(k)] for k in kids], strict=not divisor)
        if size.height > MAX_DEPTH:
            raise _BudgetError(f"nested too deeply (more than {MAX_DEPTH} levels)")
        if not divisor:
            _check_degree(size.degree)
        if size.cost > MAX_EXPANSION_COST:
            raise _BudgetError(f"expanding it as a polynomial takes up to {size.cost} monomial products (more than "
                               f"{MAX_EXPANSION_COST}); expand it by hand or lower the powers")
        sizes[key] = size
    return sizes[id(expr)]


def check_expression(expr: Expr) -> Expr:
    """Check an expression against the parser's budgets (depth, degree, expansion cost).

    :func:`parse_expression` applies this to every expression it returns; expressions built by arithmetic
    on :class:`Expr` objects are checked when they enter a model (:class:`~ofrf.model.system.Term`).

    * depth: at most :data:`MAX_DEPTH` levels, so that every walk over the tree (evaluation, printing,
      polynomial expansion) stays far from Python's recursion limit;
    * degree: the total degree, counting every name as a variable, is at most :data:`MAX_DEGREE`; an
      exponent of an expression with names must be a finite number with ``|p| ≤ MAX_DEGREE`` (a name
      in such an exponent is refused: its value, and so the cost, would only be known when expanding);
    * cost: an upper bound of the monomial products that expanding it as a polynomial in its names
      takes is at most :data:`MAX_EXPANSION_COST`.

    Parameters
    ----------
    expr
        The expression.

    Returns
    -------
    Expr
        ``expr`` itself.

    Raises
    ------
    ExpressionError
        Naming the budget that is exceeded (one line).

    Examples
    --------
    >>> v = Symbol("v")
    >>> str(check_expression(3*v**2 + v))
    '3*v**2 + v'
    >>> check_expression(v**100)
    Traceback (most recent call last):
    ...
    ofrf.errors.ExpressionError: expression 'v**100': exponent 100 of 'v' is out of range (... maximum degree 64)
    """
    if not isinstance(expr, Expr):
        raise ExpressionError(f"expected an expression, got {type(expr).__name__}")
    try:
        _measure(expr)
    except _BudgetError as exc:
        raise ExpressionError(f"expression {_describe(expr)}: {exc}") from None
    return expr


def _describe(expr: Expr) -> str:
    """``'text'`` of an expression for a message, or ``(too deep to print)`` when printing would recurse too far."""
    stack, seen = [(expr, 1)], 0
    while stack:
        node, depth = stack.pop()
        seen += 1
        if depth > MAX_DEPTH or seen > 10 * _MAX_LENGTH:
            return "(too large to print)"
        try:
            stack.extend((k, depth + 1) for k in _children(node))
        except _BudgetError:
            return f"of type {type(node).__name__}"
    return f"'{short_text(str(expr))}'"


def parse_expression(text: str) -> Expr:
    """Parse an arithmetic expression of numbers and parameter names.

    The text is at most :data:`MAX_LENGTH` characters of ASCII numbers, names, ``+ - * / **``,
    parentheses and spaces, nested at most :data:`MAX_DEPTH` levels; the result is checked with
    :func:`check_expression` (degree at most :data:`MAX_DEGREE`, expansion cost at most
    :data:`MAX_EXPANSION_COST`). Long sums and products such as ``"v + v + … + v"`` are fine: they are
    built as balanced trees.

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
        On anything outside the whitelist (function calls, attributes, ``^``, unknown characters), with
        the offending position, and on text beyond a budget; the message is one line.

    Examples
    --------
    >>> parse_expression("a*b**3")
    BinaryOp(op='*', left=Symbol(name='a'), right=BinaryOp(op='**', left=Symbol(name='b'), right=Number(value=3.0)))
    >>> parse_expression("sin(a)")
    Traceback (most recent call last):
    ...
    ofrf.errors.ExpressionError: invalid expression 'sin(a)': function calls are not allowed ('sin(') at position 0
    >>> parse_expression("v**1e300")
    Traceback (most recent call last):
    ...
    ofrf.errors.ExpressionError: invalid expression 'v**1e300': exponent 1e+300 of 'v' is out of range (...)
    """
    if not isinstance(text, str):
        raise ExpressionError(f"expected an expression string, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"invalid expression: longer than {MAX_LENGTH} characters")
    expr = _Parser(text).parse()
    try:
        _measure(expr)
    except _BudgetError as exc:
        raise ExpressionError(f"invalid expression '{short_text(text)}': {exc}") from None
    return expr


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
        For a boolean, another type, a number that is not a finite float (``10**400``), or an invalid
        expression string.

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
        return Number(value)
    if isinstance(value, str):
        return parse_expression(value)
    raise ExpressionError(f"expected a number or an expression, got {type(value).__name__} "
                          f"{short_text(repr(value))}")
