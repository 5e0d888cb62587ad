"""Symbolic GFRFs of low order, for display and as an independent check.

:func:`gfrf_symbolic` runs the symmetrised probing recursion over the subsets
of ``{1, …, n}`` with sympy objects: symbolic frequencies ``w1 … wn`` (real,
rad/s; the GFRF is written in ``s_i = j w_i``) and the model's parameters as
symbols (from the model's parsed expressions, never from user text). The
numerical engine (:mod:`ofrf.volterra.probing`) and this one share no code.

Examples
--------
>>> from ofrf.model import sdof_nondimensional
>>> import sympy
>>> H1 = gfrf_symbolic(sdof_nondimensional(), 1, output="transmitted_force", simplify=True)
>>> w1, xi = sympy.Symbol("w1", real=True), sympy.Symbol("xi", real=True)
>>> sympy.simplify(H1 - (xi*sympy.I*w1 + 1)/((sympy.I*w1)**2 + xi*sympy.I*w1 + 1))
0
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from typing import Any

from .._arrays import as_int
from ..errors import ModelError
from ..model.system import PolynomialSystem

__all__ = ["frequency_symbols", "gfrf_symbolic"]

MAX_SYMBOLIC_ORDER = 5


def frequency_symbols(n: int) -> tuple[Any, ...]:
    """The real sympy symbols ``w1 … wn`` used for the frequencies.

    Parameters
    ----------
    n
        Number of frequency symbols (the GFRF order).
    """
    import sympy

    return tuple(sympy.Symbol(f"w{i + 1}", real=True) for i in range(n))


def gfrf_symbolic(system: PolynomialSystem, order: int, *, output: str | None = None, input: str | None = None,
                  substitute: Mapping[str, float] | Sequence[str] | None = None, simplify: bool = False) -> Any:
    """Symmetrised ``H_n(jw_1, …, jw_n)`` of one output as a sympy expression.

    Parameters
    ----------
    system
        The model.
    order
        ``n`` (1 … 5: expressions grow quickly).
    output
        Output name (default: the first output).
    input
        Input name (default: the only input).
    substitute
        Parameters to replace by numbers: a mapping name → value, or a list
        of names whose current values are used. Default: every parameter
        stays a symbol.
    simplify
        Cancel common factors (``sympy.cancel``) of the result; quick for
        order 1–2, slow beyond (minutes for a third order with all
        parameters symbolic).

    Returns
    -------
    sympy.Expr
        In the symbols of :func:`frequency_symbols` and the parameter symbols
        (``sympy.Symbol(name, real=True)``). ``sympy.latex`` gives its LaTeX.
    """
    import sympy

    order = as_int(order, "order of a symbolic GFRF", ModelError, minimum=1, maximum=MAX_SYMBOLIC_ORDER)
    output = system.output(output).name
    out = system.output(output)
    u = system.input(input)
    recursion = _SymbolicRecursion(system, _substitutions(system, substitute), order)
    recursion.solve(u)
    H = recursion.output(out, u) / math.factorial(order)
    return sympy.cancel(H) if simplify else H


def _substitutions(system: PolynomialSystem, substitute: Mapping[str, float] | Sequence[str] | None) -> dict[Any, Any]:
    """Parameter symbol → exact rational value, from ``substitute`` of :func:`gfrf_symbolic`.

    Raises
    ------
    ModelError
        For an unknown parameter name or a value that is not a number (``substitute.NAME: …``).
    """
    import sympy

    subs: dict[Any, Any] = {}
    if substitute is not None:
        items = substitute.items() if isinstance(substitute, Mapping) else [
            (name, system.parameter(name).value) for name in substitute]
        for name, value in items:
            system.check_parameter_names([name])
            if isinstance(value, bool) or not isinstance(value, (int, float)) or value != value:
                raise ModelError(f"substitute.{name}: expected a number, got {value!r}")
            subs[sympy.Symbol(name, real=True)] = sympy.nsimplify(float(value), rational=True)
    return subs


def _ordered_partitions(sub: tuple[int, ...], parts: int) -> Any:
    """All ordered partitions of ``sub`` into ``parts`` non-empty blocks."""
    if parts == 1:
        yield (sub,)
        return
    for k in range(1, len(sub) - parts + 2):
        for first in itertools.combinations(sub, k):
            rest = tuple(i for i in sub if i not in first)
            for tail in _ordered_partitions(rest, parts - 1):
                yield (first,) + tail


class _SymbolicRecursion:
    """The probing recursion over the subsets of ``{0, …, order-1}`` with sympy matrices.

    Parameters
    ----------
    system
        The model.
    subs
        Parameter symbol → value substituted into every model expression.
    order
        GFRF order ``n``.
    """

    def __init__(self, system: PolynomialSystem, subs: dict[Any, Any], order: int) -> None:
        import sympy

        self.system, self.subs, self.order = system, subs, order
        dofs = system.dofs
        self.n = len(dofs)
        self.di = {d: i for i, d in enumerate(dofs)}
        self.M = sympy.Matrix([[self.sym(e) for e in row] for row in system.mass])
        self.C = sympy.Matrix([[self.sym(e) for e in row] for row in system.damping])
        self.K = sympy.Matrix([[self.sym(e) for e in row] for row in system.stiffness])
        self.coords = {d: self.vec([(d, _one())]) for d in dofs}
        for c in system.coordinates:
            self.coords[c.name] = self.vec(c.weights)
        w = frequency_symbols(order)
        self.s_of = {}
        for k in range(1, order + 1):
            for sub in itertools.combinations(range(order), k):
                self.s_of[sub] = sympy.I * sum(w[i] for i in sub)
        #: subset -> |S|! H_|S|(S) of the dofs
        self.X: dict[tuple[int, ...], Any] = {}

    def sym(self, e: Any) -> Any:
        """A model expression as sympy, with the substitutions."""
        return e.to_sympy().subs(self.subs) if self.subs else e.to_sympy()

    def vec(self, pairs: Any) -> Any:
        """A dof-weight column ``(n, 1)`` from ``(dof, expression)`` pairs."""
        import sympy

        v = sympy.zeros(self.n, 1)
        for d, e in pairs:
            v[self.di[d]] += self.sym(e)
        return v

    def signal(self, coord: str, kind: int, sub: tuple[int, ...]) -> Any:
        """Coordinate displacement (``kind`` 0) or velocity (1) coefficient of subset ``sub``."""
        z = (self.coords[coord].T * self.X[sub])[0, 0]
        return z * self.s_of[sub] if kind else z

    def term_product(self, t: Any, sub: tuple[int, ...]) -> Any:
        """Sum over the ordered partitions of ``sub`` of the products of a term's factors."""
        import sympy

        factors = [(c, 0) for c, p in t.displacement for _ in range(p)] + [
            (c, 1) for c, p in t.velocity for _ in range(p)]
        if len(factors) > len(sub):
            return sympy.Integer(0)
        total = sympy.Integer(0)
        for blocks in _ordered_partitions(sub, len(factors)):
            prod = sympy.Integer(1)
            for (c, kind), blk in zip(factors, blocks):
                prod *= self.signal(c, kind, blk)
            total += prod
        return total

    def solve(self, u: Any) -> None:
        """Fill :attr:`X` for every subset, by increasing size, driven by input ``u``."""
        import sympy

        b0, b1, b2 = self.vec(u.forcing), self.vec(u.forcing_rate), self.vec(u.forcing_acceleration)
        order = self.order
        for k in range(1, order + 1):
            for sub in itertools.combinations(range(order), k):
                s = self.s_of[sub]
                if k == 1:
                    rhs = b0 + b1 * s + b2 * s**2
                else:
                    rhs = sympy.zeros(self.n, 1)
                    for t in self.system.terms:
                        rhs -= self.vec(t.acts_on) * (self.sym(t.coefficient) * self.term_product(t, sub))
                L = self.M * s**2 + self.C * s + self.K
                self.X[sub] = L.LUsolve(rhs)

    def output(self, out: Any, u: Any) -> Any:
        """``n! H_n`` of output ``out`` over the full subset (after :meth:`solve`)."""
        full = tuple(range(self.order))
        s = self.s_of[full]
        X, sym = self.X[full], self.sym
        y = (self.vec(out.displacement).T * X)[0, 0] + (self.vec(out.velocity).T * X)[0, 0] * s + (
            self.vec(out.acceleration).T * X)[0, 0] * s**2
        if self.order == 1:
            for key, e in out.input:
                if key == u.name:
                    y += sym(e)
            for key, e in out.input_rate:
                if key == u.name:
                    y += sym(e) * s
            for key, e in out.input_acceleration:
                if key == u.name:
                    y += sym(e) * s**2
        else:
            for key, e in out.terms:
                for t in self.system.terms:
                    if key in ("*", t.name):
                        y += sym(e) * sym(t.coefficient) * self.term_product(t, full)
        return y


def _one() -> Any:
    from ..model.expr import Number

    return Number(1.0)
