"""Monomial bases for the numerical OFRF and their (scaled) regression matrices.

Examples
--------
>>> b = total_degree_basis(("a", "b"), 2)
>>> b.strings()
['1', 'a', 'b', 'a^2', 'a*b', 'b^2']
>>> regression_matrix(b, {"a": [2.0], "b": [3.0]}).tolist()
[[1.0, 2.0, 3.0, 4.0, 6.0, 9.0]]
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._arrays import as_int
from ..errors import OfrfError
from .._monomials import Monomial, monomial_str, monomial_values

__all__ = ["Basis", "total_degree_basis", "characteristic_basis", "regression_matrix"]


def _rank(m: Monomial) -> tuple:
    return (sum(m), tuple(-e for e in m))


@dataclass(frozen=True)
class Basis:
    """Monomials of the parameters.

    Attributes
    ----------
    params
        Parameter names.
    monomials
        Exponent tuples, sorted by total degree.
    orders
        Lowest Volterra order at which each monomial appears (characteristic
        bases), else ``None`` per monomial.
    label
        How the basis was made (for reports).
    """

    params: tuple[str, ...]
    monomials: tuple[Monomial, ...]
    orders: tuple[int | None, ...]
    label: str

    @property
    def size(self) -> int:
        """Number of monomials ``k``."""
        return len(self.monomials)

    def exponents(self) -> np.ndarray:
        """Exponent array ``(k, P)``."""
        return np.array(self.monomials, dtype=np.int64).reshape(self.size, len(self.params))

    def strings(self) -> list[str]:
        """The monomials as text."""
        return [monomial_str(m, self.params) for m in self.monomials]


def total_degree_basis(params: Sequence[str], degree: int) -> Basis:
    """All monomials of total degree ≤ ``degree``.

    Parameters
    ----------
    params
        Parameter names, ``P`` of them.
    degree
        Largest total degree (≥ 0).

    Returns
    -------
    Basis
        Monomials sorted by total degree.
    """
    degree = as_int(degree, "degree", minimum=0)
    P = len(params)
    monos = [m for m in itertools.product(range(int(degree) + 1), repeat=P) if sum(m) <= degree]
    monos.sort(key=_rank)
    return Basis(tuple(params), tuple(monos), (None,) * len(monos), f"total degree {degree}")


def characteristic_basis(system: Any, params: Sequence[str], order: int, *, output: str | None = None,
                         harmonic: int = 1, input: str | None = None) -> Basis:
    """The parametric characteristics up to Volterra order ``order`` (the OFRF's monomial vector ψ).

    Parameters
    ----------
    system
        The model (a :class:`~ofrf.model.system.PolynomialSystem`).
    params
        Parameters of the monomials.
    order
        Highest Volterra order.
    output
        Output (default: the first).
    harmonic
        Keep only the orders that reach this harmonic of a single-tone input.
    input
        Input name (default: the only input).

    Returns
    -------
    Basis
        Monomials sorted by total degree, each with the lowest order at which it appears.

    Raises
    ------
    OfrfError
        When no order up to ``order`` reaches ``harmonic``.
    """
    from ..volterra.characteristics import parametric_characteristics

    pc = parametric_characteristics(system, order=order, params=params, output=output, harmonic=harmonic,
                                    input=input)
    first: dict[Monomial, int] = {}
    for n in sorted(pc.by_order):
        for m in pc.by_order[n]:
            first.setdefault(m, n)
    if not first:
        raise OfrfError(f"no Volterra order up to {order} reaches harmonic {harmonic} of {pc.output}")
    monos = sorted(first, key=_rank)
    return Basis(tuple(params), tuple(monos), tuple(first[m] for m in monos),
                 f"parametric characteristics to order {order}")


def regression_matrix(basis: Basis, values: Mapping[str, Any], scale: Mapping[str, float] | None = None) -> np.ndarray:
    """Regression matrix ``Ψ`` with columns ``Π (θ_i/α_i)^{e_i}``, shape ``(M, k)``.

    Parameters
    ----------
    basis
        The monomials.
    values
        Parameter → ``(M,)`` values.
    scale
        Parameter → ``α`` (default 1: unscaled).
    """
    scale = scale or {}
    vals = [np.asarray(values[p], dtype=float) / float(scale.get(p, 1.0)) for p in basis.params]
    return monomial_values(basis.exponents(), vals).reshape(basis.size, -1).T
