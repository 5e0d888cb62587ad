"""Generalised frequency response functions (GFRFs) of polynomial systems.

:func:`gfrf` evaluates the symmetrised ``H_n(jω_1, …, jω_n)`` of any output of
a :class:`~ofrf.model.system.PolynomialSystem` at given frequency tuples, by
harmonic probing (:mod:`ofrf.volterra.probing`), with the dependence on the
chosen nonlinear parameters kept as an exact polynomial.

Examples
--------
Duffing ``y'' + 0.2 y' + y + k2 y² = u``: ``H2 = -k2 H1(ω1) H1(ω2) H1(ω1+ω2)``.

>>> from ofrf.model import Input, Output, Parameter, PolynomialSystem, Term
>>> duff = PolynomialSystem(
...     dofs=("y",), mass=1, damping=0.2, stiffness=1,
...     inputs=(Input("u", forcing={"y": 1}),), terms=(Term("k2", displacement={"y": 2}),),
...     outputs=(Output("y", displacement={"y": 1}),), parameters=(Parameter("k2", 0.5),))
>>> H1 = lambda w: 1 / (1 - w**2 + 0.2j * w)
>>> g = gfrf(duff, [0.7, 1.1])
>>> bool(abs(g.value[0] - (-0.5 * H1(0.7) * H1(1.1) * H1(1.8))) < 1e-14)
True
>>> gfrf(duff, [0.7, 1.1], params=["k2"]).monomials()
['k2']
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._arrays import as_batch_array
from ..errors import ModelError
from ..model.system import PolynomialSystem
from ..status import Status
from .polynomial import Monomial, monomial_str, monomial_values
from .probing import COND_LIMIT, ProbeModel, all_subsets, probe

__all__ = ["GFRF", "gfrf"]


@dataclass(frozen=True, repr=False, kw_only=True)
class GFRF:
    """Values of one symmetrised GFRF at ``B`` frequency tuples.

    Attributes
    ----------
    order
        ``n``.
    output, input
        Names of the output and the input.
    frequencies
        The tuples ``(ω_1, …, ω_n)``, rad/s, shape ``(B, n)``.
    params
        Names kept symbolic.
    polynomial
        Monomial (exponents over ``params``) → complex coefficient array ``(B,)``:
        ``H_n = Σ coef · θ^monomial``. Without ``params`` the only key is ``()``.
    value
        ``H_n`` at the model's parameter values, complex ``(B,)``.
    status
        ``converged``, or ``ill-conditioned`` where ``L(jΣω)`` (or that of a
        sub-sum) was numerically singular; object array ``(B,)``.
    message
        One line per tuple.
    """

    order: int
    output: str
    input: str
    frequencies: np.ndarray
    params: tuple[str, ...]
    polynomial: dict[Monomial, np.ndarray]
    value: np.ndarray
    status: np.ndarray
    message: tuple[str, ...]

    def monomials(self) -> list[str]:
        """The monomials present, as text."""
        return [monomial_str(m, self.params) for m in self.polynomial]

    def evaluate(self, **values: Any) -> np.ndarray:
        """``H_n`` at other values of the symbolic parameters (scalars broadcast), complex ``(B,)``.

        Parameters
        ----------
        **values
            Value of every name in ``params`` (model units): a scalar, or one value per tuple ``(B,)``.

        Raises
        ------
        ModelError
            For an unknown or missing parameter, or a value array of the wrong length.
        """
        unknown = set(values) - set(self.params)
        if unknown:
            known = ", ".join(self.params) or "none"
            raise ModelError(f"unknown symbolic parameter '{sorted(unknown)[0]}' (params: {known})")
        missing = [p for p in self.params if p not in values]
        if missing:
            raise ModelError(f"no value for parameter '{missing[0]}'")
        B = self.frequencies.shape[0]
        for p in self.params:
            a = as_batch_array(values[p], f"parameter {p}", ModelError)
            if a.size not in (1, B):
                raise ModelError(f"parameter {p}: {a.size} values for {B} frequency tuples")
            values = {**values, p: a if a.size == B else a[0]}
        exps = np.array(list(self.polynomial), dtype=np.int64).reshape(len(self.polynomial), len(self.params))
        mv = monomial_values(exps, [values[p] for p in self.params])
        if mv.ndim == 1:
            mv = mv[:, None]
        coef = np.array(list(self.polynomial.values()))
        return np.sum(coef * mv, axis=0)

    def to_xarray(self) -> Any:
        """The GFRF as an :class:`xarray.Dataset` over the batch of tuples (``point``).

        Variables: ``value`` (complex, ``(point,)``), ``frequencies`` (rad/s, ``(point, n)``), ``status``,
        ``message`` and, with symbolic parameters, ``coefficient`` (complex, ``(point, monomial)``).
        """
        import xarray as xr

        data: dict[str, Any] = {"value": ("point", self.value),
                                "frequencies": (("point", "n"), self.frequencies),
                                "status": ("point", np.array([s.value for s in self.status])),
                                "message": ("point", np.array(self.message))}
        coords: dict[str, Any] = {"point": np.arange(self.frequencies.shape[0]),
                                  "n": np.arange(1, self.order + 1)}
        if self.params:
            data["coefficient"] = (("point", "monomial"), np.array(list(self.polynomial.values())).T)
            coords["monomial"] = self.monomials()
        return xr.Dataset(data, coords=coords, attrs={"order": self.order, "output": self.output,
                                                     "input": self.input, "params": ",".join(self.params)})

    def plot(self, *, ax: Any = None) -> Any:
        """``|H_n|`` over the batch, against the first frequency of each tuple (e.g. ``H1(jω)``, or
        ``H2(jω, jω)`` along the diagonal).

        Parameters
        ----------
        ax
            Matplotlib axes (default: a new figure).

        Returns
        -------
        matplotlib.axes.Axes
        """
        from ..report.notebook import figure_axes

        _, ax = figure_axes(ax)
        w = self.frequencies[:, 0]
        order = np.argsort(w)
        ax.semilogy(w[order], np.abs(self.value[order]), "-" if w.size > 1 else "o", lw=1.4)
        ax.set_xlabel("ω1 (rad/s)")
        ax.set_ylabel(f"|H{self.order}| of {self.output}")
        return ax

    def _repr_html_(self) -> str:
        from ..report.notebook import repr_html

        rows = [{"frequencies (rad/s)": ", ".join(f"{x:g}" for x in self.frequencies[i]),
                 "value": complex(self.value[i]), "|H|": float(abs(self.value[i])), "status": self.status[i].value}
                for i in range(self.frequencies.shape[0])]
        poly = ", ".join(self.monomials()) if self.params else "no symbolic parameters"
        return repr_html(f"GFRF H{self.order} of {self.output}", rows, note=f"polynomial in: {poly}")

    def __repr__(self) -> str:
        counts = {s.value: int(np.sum(self.status == s)) for s in Status if np.any(self.status == s)}
        return (f"GFRF(order={self.order}, output={self.output!r}, points={self.frequencies.shape[0]}, "
                f"monomials={len(self.polynomial)}, status={counts})")


def _tuples(frequencies: Any) -> np.ndarray:
    try:
        w = np.asarray(frequencies, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"frequencies must be numbers (rad/s), got {frequencies!r}") from None
    if w.ndim == 1:
        w = w[None, :]
    if w.ndim != 2 or w.shape[1] == 0 or w.shape[0] == 0:
        raise ModelError(f"frequencies must have shape (n,) or (B, n), got {np.shape(frequencies)}")
    if not np.all(np.isfinite(w)):
        raise ModelError("frequencies must be finite")
    return w


def gfrf(
    system: PolynomialSystem,
    frequencies: Any,
    *,
    output: str | None = None,
    params: Sequence[str] = (),
    input: str | None = None,
    values: Mapping[str, Any] | None = None,
) -> GFRF:
    """Symmetrised GFRF ``H_n(jω_1, …, jω_n)`` of one output.

    Parameters
    ----------
    system
        The model.
    frequencies
        Angular frequencies, rad/s (signed): one tuple ``(n,)`` or a batch
        ``(B, n)``; the order ``n`` is the tuple length. Repeated values are
        allowed (``(ω, ω, -ω)`` for the single-tone fundamental).
    output
        Output name (default: the model's first output).
    params
        Nonlinear parameters kept symbolic; the result is an exact
        polynomial in them (they must occur only in nonlinear-term
        coefficients).
    input
        Input name (default: the only input).
    values
        Other parameter values (name → scalar or ``(B,)``), e.g. a linear
        parameter varied along the batch.

    Returns
    -------
    GFRF

    Notes
    -----
    Every subset of the tuple is a state of the recursion, and the products
    of a term of degree ``d`` run over the splits of each subset, so the cost
    grows like ``3^n`` per factor product (order 9: about 2·10⁴ vectorised
    pair products) times the number of monomial pairs when ``params`` are
    given; a single tone is much cheaper through
    :func:`~ofrf.volterra.spectrum.output_spectrum`.
    """
    w = _tuples(frequencies)
    n = w.shape[1]
    if n > 12:
        raise ModelError(f"order {n}: GFRFs at general tuples are limited to order 12 (cost grows like 3^n)")
    output = system.output(output).name
    model = ProbeModel(system, params=params, input=input, values=values)
    if w.shape[0] == 1 and model.size > 1:  # one tuple for a batch of parameter points
        w = np.repeat(w, model.size, axis=0)
    res = probe(model, w, all_subsets(n))
    out = res.output(output)
    B = w.shape[0]
    if n in out:
        ids, vals = out[n]
        coef = vals[0] / math.factorial(n)  # (k, B)
        poly = {model.basis.monomial(i): coef[j] for j, i in enumerate(ids)}
    else:
        poly = {(0,) * len(model.params): np.zeros(B, dtype=complex)}
    exps = np.array(list(poly), dtype=np.int64).reshape(len(poly), len(model.params))
    mv = monomial_values(exps, list(np.broadcast_to(model.param_values, (len(model.params), B))))
    value = np.sum(np.array(list(poly.values())) * mv, axis=0)
    bad = ~(res.condition < COND_LIMIT)
    status = np.empty(B, dtype=object)
    status.fill(Status.CONVERGED)
    status[bad] = Status.ILL_CONDITIONED
    message = tuple(
        f"L(jΩ) numerically singular on the way (condition {c:.3g}): a sum of the frequencies hits an "
        "undamped resonance or a zero-stiffness direction" if b else "exact to rounding"
        for b, c in zip(bad, res.condition)
    )
    return GFRF(order=n, output=output, input=model.input_name, frequencies=w, params=model.params,
                polynomial=poly, value=value, status=status, message=message)
