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

    subs: dict[Any, Any] = {}
    if substitute is not None:
        items = substitute.items() if isinstance(substitute, Mapping) else [
            (name, system.parameter(name).value) for name in substitute]
        for name, value in items:
            system.check_parameter_names([name])
            if isinstance(value, bool) or not isinstance(value, (int, float)) or value != value:
                raise ModelError(f"substitute.{name}: expected a number, got {value!r}")
            subs[sympy.Symbol(name, real=True)] = sympy.nsimplify(float(value), rational=True)

    def sym(e: Any) -> Any:
        return e.to_sympy().subs(subs) if subs else e.to_sympy()

    dofs = system.dofs
    n = len(dofs)
    di = {d: i for i, d in enumerate(dofs)}
    M = sympy.Matrix([[sym(e) for e in row] for row in system.mass])
    C = sympy.Matrix([[sym(e) for e in row] for row in system.damping])
    K = sympy.Matrix([[sym(e) for e in row] for row in system.stiffness])

    def vec(pairs: Any) -> Any:
        v = sympy.zeros(n, 1)
        for d, e in pairs:
            v[di[d]] += sym(e)
        return v

    b0, b1, b2 = vec(u.forcing), vec(u.forcing_rate), vec(u.forcing_acceleration)
    coords = {d: vec([(d, _one())]) for d in dofs}
    for c in system.coordinates:
        coords[c.name] = vec(c.weights)

    w = frequency_symbols(order)
    s_of = {}
    for k in range(1, order + 1):
        for sub in itertools.combinations(range(order), k):
            s_of[sub] = sympy.I * sum(w[i] for i in sub)

    def L(s: Any) -> Any:
        return M * s**2 + C * s + K

    X: dict[tuple[int, ...], Any] = {}  # subset -> |S|! H_|S|(S) of the dofs

    def signal(coord: str, kind: int, sub: tuple[int, ...]) -> Any:
        z = (coords[coord].T * X[sub])[0, 0]
        return z * s_of[sub] if kind else z

    def ordered_partitions(sub: tuple[int, ...], parts: int) -> Any:
        """All ordered partitions of ``sub`` into ``parts`` non-empty blocks."""
        if parts == 1:
            yield (sub,)
            return
        for k in range(1, len(sub) - parts + 2):
            for first in itertools.combinations(sub, k):
                rest = tuple(i for i in sub if i not in first)
                for tail in ordered_partitions(rest, parts - 1):
                    yield (first,) + tail

    def term_product(t: Any, sub: tuple[int, ...]) -> Any:
        factors = [(c, 0) for c, p in t.displacement for _ in range(p)] + [
            (c, 1) for c, p in t.velocity for _ in range(p)]
        if len(factors) > len(sub):
            return sympy.Integer(0)
        total = sympy.Integer(0)
        for blocks in ordered_partitions(sub, len(factors)):
            prod = sympy.Integer(1)
            for (c, kind), blk in zip(factors, blocks):
                prod *= signal(c, kind, blk)
            total += prod
        return total

    for k in range(1, order + 1):
        for sub in itertools.combinations(range(order), k):
            s = s_of[sub]
            if k == 1:
                rhs = b0 + b1 * s + b2 * s**2
            else:
                rhs = sympy.zeros(n, 1)
                for t in system.terms:
                    rhs -= vec(t.acts_on) * (sym(t.coefficient) * term_product(t, sub))
            X[sub] = L(s).LUsolve(rhs)

    full = tuple(range(order))
    s = s_of[full]

    def weights(pairs: Any) -> Any:
        return vec(pairs)

    y = (weights(out.displacement).T * X[full])[0, 0] + (weights(out.velocity).T * X[full])[0, 0] * s + (
        weights(out.acceleration).T * X[full])[0, 0] * s**2
    if order == 1:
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
            for t in system.terms:
                if key in ("*", t.name):
                    y += sym(e) * sym(t.coefficient) * term_product(t, full)
    H = y / math.factorial(order)
    return sympy.cancel(H) if simplify else H


def _one() -> Any:
    from ..model.expr import Number

    return Number(1.0)
