"""Parametric characteristics: which parameter monomials each Volterra order contributes.

The coefficient extraction (CE) operator of Jing, Lang & Billings applied to
the GFRF recursion gives, order by order, the monomials of the nonlinear
parameters that the order-``n`` GFRF (and hence the output spectrum) can
contain. It follows the same recursion as the numerical probing — order ``n``
collects, for every term, the term coefficient's monomials times the
products of the monomial sets of the orders its factors split ``n`` into —
with sets in place of numbers. Here the sets are those the probing engine
builds structurally (before any cancellation of numbers), so the analytic
OFRF's terms are always within them.

Examples
--------
M1 in ``ξ1…ξ4``: order ``2k+1`` contributes the degree-``k`` monomials.

>>> from ofrf.model import sdof_nondimensional
>>> pc = parametric_characteristics(sdof_nondimensional(), order=5, output="transmitted_force")
>>> pc.strings(3)
['xi1', 'xi2', 'xi3', 'xi4']
>>> len(pc.strings(5)), pc.strings(4)
(10, [])
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._arrays import as_int
from ..errors import ModelError
from ..model.system import PolynomialSystem
from .polynomial import Monomial, monomial_str
from .probing import ProbeModel, default_polynomial_parameters, probe, state_set

__all__ = ["ParametricCharacteristics", "parametric_characteristics"]


@dataclass(frozen=True)
class ParametricCharacteristics:
    """Monomials per Volterra order.

    Attributes
    ----------
    params
        Parameter names (exponent order of the monomials).
    output
        Output analysed.
    by_order
        order ``n`` → tuple of monomials (sorted by degree, then
        lexicographically); empty when order ``n`` does not contribute.
    """

    params: tuple[str, ...]
    output: str
    by_order: dict[int, tuple[Monomial, ...]]

    def strings(self, order: int) -> list[str]:
        """The monomials of one order as text.

        Parameters
        ----------
        order
            Volterra order ``n`` (an empty list when it does not contribute).
        """
        return [monomial_str(m, self.params) for m in self.by_order.get(order, ())]

    def all(self) -> tuple[Monomial, ...]:
        """Union over the orders (the monomial vector ψ of the OFRF), sorted."""
        seen = {m for ms in self.by_order.values() for m in ms}
        return tuple(sorted(seen, key=lambda m: (sum(m), tuple(-e for e in m))))

    def to_dict(self) -> dict:
        """JSON-ready: order → list of monomial strings."""
        return {"params": list(self.params), "output": self.output,
                "by_order": {str(n): self.strings(n) for n in sorted(self.by_order)}}


def parametric_characteristics(system: PolynomialSystem, *, order: int, params: Sequence[str] | None = None,
                               output: str | None = None, harmonic: int | None = None,
                               input: str | None = None) -> ParametricCharacteristics:
    """Monomials of the nonlinear parameters contributed by orders 1…``order``.

    Parameters
    ----------
    system
        The model.
    order
        Highest Volterra order.
    params
        Parameters (default: every parameter of the nonlinear terms).
    output
        Output (default: the first).
    harmonic
        For a single-tone input, keep only the orders that reach harmonic
        ``h`` (``n ≥ h`` and ``n ≡ h`` mod 2).
    input
        Input name (default: the only input).

    Returns
    -------
    ParametricCharacteristics
    """
    order = as_int(order, "order", ModelError, minimum=1, maximum=40)
    if harmonic is not None:
        harmonic = as_int(harmonic, "harmonic", ModelError, minimum=0)
    params = tuple(default_polynomial_parameters(system) if params is None else params)
    output = system.output(output).name
    model = ProbeModel(system, params=params, input=input)
    # the sets are structural: any frequency gives the same ones
    res = probe(model, np.array([[1.0, -1.0]]), state_set(2, int(order)))
    per_order = res.output(output)
    by_order: dict[int, tuple[Monomial, ...]] = {}
    for n in range(1, int(order) + 1):
        if harmonic is not None and (n < harmonic or (n - harmonic) % 2):
            by_order[n] = ()
            continue
        ids = per_order[n][0] if n in per_order else ()
        monos = [model.basis.monomial(i) for i in ids]
        by_order[n] = tuple(sorted(monos, key=lambda m: (sum(m), tuple(-e for e in m))))
    return ParametricCharacteristics(params, output, by_order)
