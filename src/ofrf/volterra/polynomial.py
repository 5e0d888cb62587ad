"""Exact polynomials in named parameters.

A monomial of the parameters ``θ = (θ_1, …, θ_P)`` is its exponent tuple
``(e_1, …, e_P)``; a polynomial maps monomials to coefficients. Model
coefficients (parsed :class:`~ofrf.model.expr.Expr`) are converted here, and
:class:`MonomialBasis` multiplies polynomials stored as dense coefficient
arrays over a list of monomial ids, with the product tables cached. The
monomial helpers (``monomial_str``, ``monomial_latex``, ``monomial_values``)
live in the shared internal ``ofrf._monomials`` and are re-exported here.

Examples
--------
>>> from ofrf.model.expr import parse_expression
>>> poly = expr_polynomial(parse_expression("3*a*b**2 - a"), ("a", "b"), {}, 1)
>>> sorted((m, float(c[0])) for m, c in poly.items())
[((1, 0), -1.0), ((1, 2), 3.0)]
>>> monomial_str((1, 2), ("a", "b"))
'a*b^2'
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._monomials import Monomial, monomial_latex, monomial_str, monomial_values
from ..errors import ModelError
from ..model.expr import MAX_DEGREE, BinaryOp, Expr, Negate, Number, Symbol

__all__ = [
    "Monomial",
    "MonomialBasis",
    "expr_polynomial",
    "monomial_latex",
    "monomial_str",
    "monomial_values",
]

Poly = dict[Monomial, np.ndarray]


def _const(value: Any, size: int) -> Poly:
    return {(): np.broadcast_to(np.asarray(value, dtype=float), (size,)).copy()}


def expr_polynomial(expr: Expr, params: Sequence[str], values: Mapping[str, Any], size: int) -> Poly:
    """An expression as a polynomial in ``params``; other symbols take numeric ``values``.

    Parameters
    ----------
    expr
        Parsed expression.
    params
        Names kept symbolic, length ``P``.
    values
        Values of every other symbol, scalars or arrays of shape ``(size,)``.
    size
        Batch size ``B`` of the coefficient arrays.

    Returns
    -------
    dict
        Exponent tuple (length ``P``) → real coefficient array ``(B,)``; zero
        coefficients are dropped.

    Raises
    ------
    ModelError
        When ``expr`` is not a polynomial in ``params`` (a parameter in a
        denominator or under a non-integer power).
    """
    poly = _Converter(params, values, size).rec(expr)
    return {m: c for m, c in poly.items() if np.any(c != 0)}


def _add(a: Poly, b: Poly, sign: float = 1.0) -> Poly:
    """``a + sign·b``."""
    out = {m: c.copy() for m, c in a.items()}
    for m, c in b.items():
        out[m] = out[m] + sign * c if m in out else sign * c
    return out


def _mul(a: Poly, b: Poly) -> Poly:
    """``a·b``."""
    out: Poly = {}
    for ma, ca in a.items():
        for mb, cb in b.items():
            m = tuple(x + y for x, y in zip(ma, mb))
            out[m] = out[m] + ca * cb if m in out else ca * cb
    return out


def _is_const(a: Poly) -> bool:
    """Whether ``a`` has no monomial of positive degree."""
    return all(not any(m) for m in a)


class _Converter:
    """Recursive conversion of an expression tree for :func:`expr_polynomial` (same parameters)."""

    def __init__(self, params: Sequence[str], values: Mapping[str, Any], size: int) -> None:
        self.params, self.values, self.size = params, values, size
        self.P = len(params)
        self.index = {p: i for i, p in enumerate(params)}

    def full(self, poly: Poly) -> Poly:
        """Constant monomials ``()`` widened to the ``P`` zero exponents."""
        P = self.P
        return {(m if len(m) == P else (0,) * P): c for m, c in poly.items()}

    def const_value(self, a: Poly) -> np.ndarray:
        """The constant coefficient of ``a``, ``(size,)``."""
        return a.get((0,) * self.P, np.zeros(self.size))

    def rec(self, e: Expr) -> Poly:
        """The polynomial of ``e`` (zero coefficients kept)."""
        size = self.size
        if isinstance(e, Number):
            return self.full(_const(e.value, size))
        if isinstance(e, Symbol):
            if e.name in self.index:
                m = [0] * self.P
                m[self.index[e.name]] = 1
                return {tuple(m): np.ones(size)}
            if e.name not in self.values:
                raise ModelError(f"no value for parameter '{e.name}'")
            return self.full(_const(self.values[e.name], size))
        if isinstance(e, Negate):
            return {m: -c for m, c in self.rec(e.operand).items()}
        if isinstance(e, BinaryOp):
            return self.binary(e, self.rec(e.left), self.rec(e.right))
        raise ModelError(f"unsupported expression {e!r}")  # pragma: no cover - closed set of node types

    def binary(self, e: BinaryOp, a: Poly, b: Poly) -> Poly:
        """``a op b`` for the operator of ``e`` (``a``, ``b``: its converted operands)."""
        if e.op == "+":
            return _add(a, b)
        if e.op == "-":
            return _add(a, b, -1.0)
        if e.op == "*":
            return _mul(a, b)
        if e.op == "/":
            if not _is_const(b):
                raise ModelError(
                    f"'{e}' is not a polynomial in {', '.join(self.params)}: a parameter is in a denominator"
                )
            return {m: c / self.const_value(b) for m, c in a.items()}
        return self.power(e, a, b)

    def power(self, e: BinaryOp, a: Poly, b: Poly) -> Poly:
        """``a ** b``: ``b`` constant, and a non-negative integer unless ``a`` is constant too."""
        params, size = self.params, self.size
        if not _is_const(b):
            raise ModelError(f"'{e}' is not a polynomial in {', '.join(params)}: a parameter is in an exponent")
        if _is_const(a):
            return self.full(_const(np.power(self.const_value(a), self.const_value(b)), size))
        p = np.unique(self.const_value(b))
        if p.size != 1 or not np.isfinite(p[0]) or p[0] != int(p[0]) or p[0] < 0:
            raise ModelError(
                f"'{str(e)[:60]}' is not a polynomial in {', '.join(params)}: exponent must be a non-negative "
                "integer"
            )
        if p[0] > MAX_DEGREE:  # (an Expr built in code, not through the parser's checks)
            raise ModelError(f"'{str(e)[:60]}': power {p[0]:g} is more than the maximum degree {MAX_DEGREE}")
        out = self.full(_const(1.0, size))
        for _ in range(int(p[0])):
            out = _mul(out, a)
        return out


@dataclass(frozen=True)
class _Product:
    ia: np.ndarray  # (npairs,) positions in the left id list
    ib: np.ndarray  # (npairs,) positions in the right id list
    reduce: np.ndarray  # (kout, npairs) 0/1 matrix onto the output ids
    out: tuple[int, ...]


class MonomialBasis:
    """Registry of monomials over ``P`` parameters, with cached product tables.

    Polynomial values are stored as arrays whose axis ``-2`` runs over a tuple
    of monomial ids (``(…, k, X)``); :meth:`multiply` multiplies two such arrays
    exactly (every pair of monomials, summed onto the product monomials).

    Parameters
    ----------
    params
        Parameter names.
    """

    def __init__(self, params: Sequence[str]) -> None:
        self.params = tuple(params)
        zero = (0,) * len(self.params)
        self._exps: list[Monomial] = [zero]
        self._ids: dict[Monomial, int] = {zero: 0}
        self._products: dict[tuple[tuple[int, ...], tuple[int, ...]], _Product] = {}

    @property
    def size(self) -> int:
        """Number of registered monomials."""
        return len(self._exps)

    def id(self, mono: Monomial) -> int:
        """Id of a monomial (registered on first use).

        Parameters
        ----------
        mono
            Exponent tuple, one exponent per parameter.
        """
        i = self._ids.get(mono)
        if i is None:
            i = len(self._exps)
            self._exps.append(mono)
            self._ids[mono] = i
        return i

    def exponents(self, ids: Sequence[int]) -> np.ndarray:
        """Exponent array ``(k, P)`` of monomial ids.

        Parameters
        ----------
        ids
            ``k`` registered monomial ids.
        """
        return np.array([self._exps[i] for i in ids], dtype=np.int64).reshape(len(ids), len(self.params))

    def monomial(self, i: int) -> Monomial:
        """Exponent tuple of id ``i``.

        Parameters
        ----------
        i
            A registered monomial id.
        """
        return self._exps[i]

    def product_ids(self, a: tuple[int, ...], b: tuple[int, ...]) -> tuple[int, ...]:
        """Sorted ids of all products of a monomial of ``a`` with one of ``b``.

        Parameters
        ----------
        a, b
            Monomial ids of the two factors.
        """
        return self._product(a, b).out

    def _product(self, a: tuple[int, ...], b: tuple[int, ...]) -> _Product:
        key = (a, b)
        prod = self._products.get(key)
        if prod is None:
            ea, eb = self.exponents(a), self.exponents(b)
            ia, ib = np.meshgrid(np.arange(len(a)), np.arange(len(b)), indexing="ij")
            ia, ib = ia.ravel(), ib.ravel()
            ids = np.array([self.id(tuple(int(x) for x in e)) for e in ea[ia] + eb[ib]], dtype=np.int64)
            out = tuple(sorted(set(ids.tolist())))
            pos = {m: k for k, m in enumerate(out)}
            reduce = np.zeros((len(out), ia.size))
            reduce[[pos[m] for m in ids.tolist()], np.arange(ia.size)] = 1.0
            prod = _Product(ia, ib, reduce, out)
            self._products[key] = prod
        return prod

    def multiply(self, a_ids: tuple[int, ...], a: np.ndarray, b_ids: tuple[int, ...], b: np.ndarray,
                 out_ids: tuple[int, ...] | None = None) -> tuple[tuple[int, ...], np.ndarray]:
        """Product of two polynomial arrays.

        Parameters
        ----------
        a_ids, b_ids
            Monomial ids of axis ``-2`` of ``a`` and ``b``.
        a, b
            Arrays ``(…, ka, X)`` and ``(…, kb, X)`` (leading axes broadcast).
        out_ids
            Ids to express the product on (a superset of
            :meth:`product_ids`); default the product ids themselves.

        Returns
        -------
        ids, values
            The output ids and an array ``(…, kout, X)``.
        """
        if a_ids == (0,) and b_ids == (0,) and out_ids in (None, (0,)):
            return (0,), a * b
        prod = self._product(a_ids, b_ids)
        values = np.matmul(prod.reduce, a[..., prod.ia, :] * b[..., prod.ib, :])
        if out_ids is None:
            return prod.out, values
        return tuple(out_ids), self.embed(prod.out, values, tuple(out_ids))

    def embed(self, ids: tuple[int, ...], values: np.ndarray, out_ids: tuple[int, ...], *,
              axis: int = -2) -> np.ndarray:
        """Re-express an array over monomial ids ``ids`` (along ``axis``) on the superset ``out_ids``.

        Parameters
        ----------
        ids
            Monomial ids of ``values`` along ``axis``, ``k`` of them.
        values
            Array with ``k`` entries along ``axis``.
        out_ids
            Superset of ``ids``; monomials not in ``ids`` get zeros.
        axis
            Axis of ``values`` that runs over the monomials.

        Returns
        -------
        numpy.ndarray
            ``values`` with ``len(out_ids)`` entries along ``axis``.
        """
        if ids == out_ids:
            return values
        pos = {m: k for k, m in enumerate(out_ids)}
        v = np.moveaxis(values, axis, 0)
        full = np.zeros((len(out_ids),) + v.shape[1:], dtype=values.dtype)
        full[[pos[m] for m in ids]] = v
        return np.moveaxis(full, 0, axis)
