"""Monomials of named parameters: exponent tuples, their text, LaTeX and values (a shared internal).

A monomial of the parameters ``θ = (θ_1, …, θ_P)`` is its exponent tuple
``(e_1, …, e_P)``. The Volterra engine (:mod:`ofrf.volterra.polynomial`), the
surrogates (:mod:`ofrf.surrogate`) and the fitted bases
(:mod:`ofrf.ofrf_fit.basis`) print and evaluate them with these helpers.

Examples
--------
>>> monomial_str((1, 2), ("a", "b"))
'a*b^2'
>>> monomial_latex((2, 0, 1), ("xi1", "xi2", "xi3"))
'\\\\xi_{1}^{2} \\\\xi_{3}'
>>> monomial_values([[1, 2], [0, 0]], [2.0, 3.0]).tolist()
[18.0, 1.0]
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["Monomial", "monomial_latex", "monomial_str", "monomial_values"]

Monomial = tuple[int, ...]

# parameter names written as Greek letters in LaTeX
_GREEK = {"xi": r"\xi", "alpha": r"\alpha", "beta": r"\beta", "zeta": r"\zeta", "mu": r"\mu", "eta": r"\eta"}


def monomial_str(mono: Monomial, params: Sequence[str]) -> str:
    """A monomial as text, ``"a*b^2"``; the empty monomial is ``"1"``.

    Parameters
    ----------
    mono
        Exponent tuple, one exponent per parameter, shape ``(P,)``.
    params
        Parameter names, ``P`` of them.
    """
    parts = [p + (f"^{e}" if e > 1 else "") for p, e in zip(params, mono) if e > 0]
    return "*".join(parts) or "1"


def _latex_name(name: str) -> str:
    base, digits = name.rstrip("0123456789"), name[len(name.rstrip("0123456789")):]
    base = base.rstrip("_")
    body = _GREEK.get(base, base if len(base) == 1 else rf"\mathrm{{{base}}}")
    return body + (f"_{{{digits}}}" if digits else "")


def monomial_latex(mono: Monomial, params: Sequence[str]) -> str:
    r"""A monomial in LaTeX, ``"\xi_{1}^{2} \xi_{3}"``; the empty monomial is ``"1"``.

    Parameters
    ----------
    mono
        Exponent tuple, one exponent per parameter, shape ``(P,)``.
    params
        Parameter names, ``P`` of them.
    """
    parts = [_latex_name(p) + (f"^{{{e}}}" if e > 1 else "") for p, e in zip(params, mono) if e > 0]
    return " ".join(parts) or "1"


def monomial_values(exponents: np.ndarray, values: Sequence[Any]) -> np.ndarray:
    """Evaluate monomials.

    Parameters
    ----------
    exponents
        Integer array ``(k, P)``.
    values
        ``P`` parameter values, each a scalar or an array (arrays broadcast).

    Returns
    -------
    numpy.ndarray
        Shape ``(k, *batch)``.
    """
    exponents = np.asarray(exponents, dtype=np.int64)
    arrays = np.broadcast_arrays(*[np.asarray(v, dtype=float) for v in values]) if len(values) else []
    shape = arrays[0].shape if arrays else ()
    out = np.ones((exponents.shape[0], *shape))
    for j, v in enumerate(arrays):
        e = exponents[:, j]
        if np.any(e):
            out *= v[None, ...] ** e.reshape((-1,) + (1,) * v.ndim)
    return out
