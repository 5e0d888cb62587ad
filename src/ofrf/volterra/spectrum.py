"""Output spectrum of a polynomial system from its Volterra series.

For an input ``u(t) = Σ_i |A_i| cos(ω_i t + ∠A_i)`` the output spectrum is
(the method notes, ``docs/method.md``, "Volterra series and GFRFs")

    F(jω) = Σ_{n=1..N} 2^{-n} Σ_{ω_{k1}+…+ω_{kn} = ω} H_n(jω_{k1}, …, jω_{kn}) A(ω_{k1}) ⋯ A(ω_{kn}),

``F(jω)`` the complex coefficient of ``e^{jωt}`` (two-sided, the convention of
:class:`~ofrf.solve.result.SteadyState`; the amplitude of a harmonic is
``2|F|``). The excitation's :class:`~ofrf.excitation.signals.InputSpectrum`
gives the tones as harmonics ``k`` of a fundamental ``ω``; every output
frequency is then a harmonic ``h ω``, ``h = 0 … N·K`` (the mean, harmonics and
intermodulation products). A single tone uses two types ``±ω`` (the fast
path); ``T`` tones use ``2T`` types.

Examples
--------
>>> from ofrf.model import sdof_nondimensional
>>> from ofrf.excitation import Sine
>>> m1 = sdof_nondimensional(xi=0.2, xi1=0.002)
>>> spec = output_spectrum(m1, Sine(0.2, 1.0), order=7, params=["xi1"])
>>> str(spec.status[0])
'converged'
>>> spec.monomials("transmitted_force", harmonic=1, order=5)
['xi1^2']
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .._arrays import as_int
from ..errors import ExcitationError, ModelError
from ..model.system import PolynomialSystem
from ..status import Status
from .convergence import SeriesConvergence, series_convergence
from .polynomial import Monomial, monomial_str, monomial_values
from .probing import COND_LIMIT, ProbeModel, ProbeResult, check_cost, probe, state_set

if TYPE_CHECKING:  # pragma: no cover
    from ..excitation.signals import Excitation

__all__ = ["MAX_ORDER", "OutputSpectrum", "output_spectrum"]

MAX_ORDER = 40


@dataclass(frozen=True, repr=False, kw_only=True)
class OutputSpectrum:
    """Volterra-series output spectrum of ``B`` excitation points, orders 1…N.

    Attributes
    ----------
    system, excitation
        What was analysed.
    order
        Truncation order ``N``.
    params
        Nonlinear parameters kept symbolic.
    frequency
        Fundamental angular frequency, rad/s, ``(B,)``.
    outputs
        Output names analysed.
    monomial_table
        Output name → tuple of monomials (exponents over ``params``) of axis 1
        of :attr:`coefficients`.
    coefficients
        Output name → complex array ``(N, k, B, H+1)``: order, monomial,
        point, harmonic ``h = 0…H``.
    param_values
        Values of ``params`` at which :meth:`harmonics` evaluates, ``(P, B)``.
    convergence
        Output name → :class:`~ofrf.volterra.convergence.SeriesConvergence`
        at ``param_values``.
    status
        Per point, the worst over the outputs (``converged``, ``diverging``,
        ``ill-conditioned``), object array ``(B,)``.
    message
        One line per point.
    """

    system: PolynomialSystem
    excitation: Any
    order: int
    params: tuple[str, ...]
    frequency: np.ndarray
    outputs: tuple[str, ...]
    monomial_table: dict[str, tuple[Monomial, ...]]
    coefficients: dict[str, np.ndarray]
    param_values: np.ndarray
    convergence: dict[str, SeriesConvergence]
    status: np.ndarray
    message: tuple[str, ...]

    @property
    def size(self) -> int:
        """Number of points ``B``."""
        return int(self.frequency.shape[0])

    @property
    def max_harmonic(self) -> int:
        """Highest harmonic ``H`` of the fundamental present."""
        return next(iter(self.coefficients.values())).shape[-1] - 1

    def _name(self, output: str | None) -> str:
        if output is None:
            return self.outputs[0]
        if output not in self.coefficients:
            raise ModelError(f"output '{output}' was not analysed (outputs: {', '.join(self.outputs)})")
        return output

    def by_order(self, output: str | None = None) -> np.ndarray:
        """Contribution of each order at :attr:`param_values`, complex ``(B, N, H+1)``.

        Parameters
        ----------
        output
            Output name (one of :attr:`outputs`; default: the first).
        """
        name = self._name(output)
        monos = self.monomial_table[name]
        exps = np.array(monos, dtype=np.int64).reshape(len(monos), len(self.params))
        mv = np.broadcast_to(monomial_values(exps, list(self.param_values)).reshape(len(exps), -1),
                             (len(exps), self.size))  # (k, B)
        return np.einsum("nkbh,kb->bnh", self.coefficients[name], mv)

    def harmonics(self, output: str | None = None) -> np.ndarray:
        """Complex harmonics ``F(jhω)``, ``h = 0…H``, summed over orders, ``(B, H+1)``.

        Parameters
        ----------
        output
            Output name (one of :attr:`outputs`; default: the first).
        """
        return self.by_order(output).sum(axis=1)

    def amplitude(self, output: str | None = None, harmonic: int = 1) -> np.ndarray:
        """Amplitude of harmonic ``h`` (``2|F|``; the mean's magnitude for ``h = 0``), ``(B,)``.

        Parameters
        ----------
        output
            Output name (one of :attr:`outputs`; default: the first).
        harmonic
            Harmonic ``h`` of the fundamental, 0 … H (1 = fundamental, 0 = mean).
        """
        F = self.harmonics(output)[:, self._harmonic(harmonic)]
        return np.abs(F) * (1.0 if harmonic == 0 else 2.0)

    def mean(self, output: str | None = None) -> np.ndarray:
        """Mean value (harmonic 0), real ``(B,)``.

        Parameters
        ----------
        output
            Output name (one of :attr:`outputs`; default: the first).
        """
        return self.harmonics(output)[:, 0].real

    def _harmonic(self, harmonic: int) -> int:
        h = as_int(harmonic, "harmonic", ModelError)
        if not 0 <= h <= self.max_harmonic:
            raise ModelError(f"harmonic {harmonic} outside 0…{self.max_harmonic}")
        return h

    def polynomial(self, output: str | None = None, *, harmonic: int = 1, point: int = 0
                   ) -> list[tuple[Monomial, complex, int]]:
        """Terms ``(monomial, coefficient, order)`` of ``F(jhω)`` at one point, non-zero ones only.

        Sorted by order, then by total degree of the monomial.

        Parameters
        ----------
        output
            Output name (one of :attr:`outputs`; default: the first).
        harmonic
            Harmonic ``h`` of the fundamental, 0 … H (1 = fundamental, 0 = mean).
        point
            Index of the excitation point, 0 … B-1.

        Returns
        -------
        list of tuple
            ``(monomial, coefficient, order)``: exponents over :attr:`params`, complex coefficient
            (unit of the output), Volterra order 1 … N.
        """
        name = self._name(output)
        h = self._harmonic(harmonic)
        point = as_int(point, "point", ModelError, minimum=0, maximum=self.size - 1)
        C = self.coefficients[name][:, :, point, h]
        out = []
        monos = self.monomial_table[name]
        ranked = sorted(range(len(monos)), key=lambda k: (sum(monos[k]), tuple(-e for e in monos[k])))
        for n in range(C.shape[0]):
            for k in ranked:
                if C[n, k] != 0:
                    out.append((monos[k], complex(C[n, k]), n + 1))
        return out

    def monomials(self, output: str | None = None, *, harmonic: int = 1, order: int | None = None) -> list[str]:
        """Monomials (as text) with a non-zero coefficient at ``harmonic`` (at one ``order`` or any).

        The coefficients are those of the first excitation point.

        Parameters
        ----------
        output
            Output name (one of :attr:`outputs`; default: the first).
        harmonic
            Harmonic ``h`` of the fundamental, 0 … H (1 = fundamental, 0 = mean).
        order
            Only monomials of this Volterra order (default: of any order).
        """
        terms = self.polynomial(output, harmonic=harmonic)
        seen: list[str] = []
        for mono, _, n in terms:
            s = monomial_str(mono, self.params)
            if (order is None or n == order) and s not in seen:
                seen.append(s)
        return seen

    def to_xarray(self) -> Any:
        """The spectrum as an :class:`xarray.Dataset`.

        Per output: ``<output>`` (complex harmonics summed over orders, ``(point, harmonic)``) and
        ``<output>_by_order`` (``(point, order, harmonic)``); ``frequency`` (rad/s), ``status``, ``message``.
        """
        import xarray as xr

        data: dict[str, Any] = {"frequency": ("point", self.frequency),
                                "status": ("point", np.array([s.value for s in self.status])),
                                "message": ("point", np.array(self.message))}
        for name in self.outputs:
            bo = self.by_order(name)
            data[name] = (("point", "harmonic"), bo.sum(axis=1))
            data[f"{name}_by_order"] = (("point", "order", "harmonic"), bo)
        coords = {"point": np.arange(self.size), "order": np.arange(1, self.order + 1),
                  "harmonic": np.arange(self.max_harmonic + 1)}
        return xr.Dataset(data, coords=coords, attrs={"order": self.order, "params": ",".join(self.params)})

    def plot(self, output: str | None = None, *, point: int = 0, ax: Any = None) -> Any:
        """Size of each order's contribution to each harmonic (log scale): how fast the series converges.

        Parameters
        ----------
        output
            Output name (default: the first).
        point
            Batch point.
        ax
            Matplotlib axes (default: a new figure).

        Returns
        -------
        matplotlib.axes.Axes
        """
        from ..report.notebook import figure_axes

        name = self._name(output)
        point = as_int(point, "point", ModelError, minimum=0, maximum=self.size - 1)
        bo = np.abs(self.by_order(name)[point])  # (N, H+1)
        _, ax = figure_axes(ax)
        n = np.arange(1, bo.shape[0] + 1)
        for h in range(min(bo.shape[1], 4)):
            m = bo[:, h] > 0
            if m.any():
                ax.semilogy(n[m], bo[m, h], "o-", ms=3, lw=1.2, label="mean" if h == 0 else f"harmonic {h}")
        ax.set_xlabel("order n of the Volterra series")
        ax.set_ylabel(f"|contribution| to {name}")
        ax.set_title(f"{self.status[point].value}: {self.message[point]}", fontsize=8)
        ax.legend(fontsize=8)
        return ax

    def _repr_html_(self) -> str:
        from ..report.notebook import repr_html

        name = self.outputs[0]
        amp = self.amplitude(name) if self.max_harmonic >= 1 else np.abs(self.mean(name))
        rows = [{"ω (rad/s)": float(self.frequency[i]), f"{name} amplitude": float(amp[i]),
                 "status": self.status[i].value, "message": self.message[i]} for i in range(self.size)]
        return repr_html(f"OutputSpectrum to order {self.order}", rows, note=", ".join(self.outputs))

    def __repr__(self) -> str:
        counts = {s.value: int(np.sum(self.status == s)) for s in Status if np.any(self.status == s)}
        return (f"OutputSpectrum(order={self.order}, points={self.size}, outputs={list(self.outputs)}, "
                f"params={list(self.params)}, status={counts})")


def _types(U: np.ndarray, omega: np.ndarray, input_index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Types (signed harmonic, per-point frequency, formal amplitude) of the excited input."""
    others = np.delete(U, input_index, axis=1)
    if np.any(others != 0):
        raise ExcitationError("Volterra analysis needs one excited input; the excitation drives several")
    Ui = U[:, input_index, :]
    active = [k for k in range(Ui.shape[1]) if np.any(Ui[:, k] != 0)]
    if not active:
        raise ExcitationError("the excitation is zero: nothing to analyse")
    harm, eps = [], []
    for k in active:
        if k == 0:
            harm.append(0)
            eps.append(Ui[:, 0])
        else:
            harm += [k, -k]
            eps += [Ui[:, k], np.conj(Ui[:, k])]
    harm_a = np.array(harm, dtype=np.int64)
    return harm_a, omega[:, None] * harm_a[None, :], np.array(eps).T  # (r,), (B, r), (B, r)


def output_spectrum(
    system: PolynomialSystem,
    excitation: Excitation,
    *,
    order: int,
    outputs: Sequence[str] | None = None,
    params: Sequence[str] = (),
    values: Mapping[str, Any] | None = None,
    tol: float = 1e-6,
) -> OutputSpectrum:
    """Output spectrum to Volterra order ``N``, with exact parameter dependence.

    Parameters
    ----------
    system
        The model.
    excitation
        A periodic excitation of one input (:class:`~ofrf.excitation.Sine`,
        :class:`~ofrf.excitation.BaseSine`, :class:`~ofrf.excitation.Multitone`);
        batch fields give ``B`` points.
    order
        Truncation order ``N`` (1 … 40).
    outputs
        Outputs to analyse (default: all).
    params
        Nonlinear parameters kept symbolic (their current or ``values``
        values are used for :meth:`OutputSpectrum.harmonics` and the
        convergence check).
    values
        Parameter values for the batch (name → scalar or ``(B,)``).
    tol
        Relative tolerance of the convergence check.

    Returns
    -------
    OutputSpectrum
    """
    order = as_int(order, "order", ModelError, minimum=1, maximum=MAX_ORDER)
    if not (isinstance(tol, (int, float)) and 0 < tol < 1):
        raise ModelError(f"tol must be in (0, 1), got {tol!r}")
    order = int(order)
    names = _output_names(system, outputs)
    excitation.check(system)
    model = ProbeModel(system, params=params, input=excitation.input, values=values)
    spectrum = excitation.spectrum(model.numeric)
    B = spectrum.size
    harm, type_freqs, eps = _types(spectrum.U, spectrum.omega, model.input_index)
    check_cost(len(harm), order, model)
    states = state_set(len(harm), order)
    res = probe(model, type_freqs, states)
    H = order * spectrum.max_harmonic
    P = len(model.params)
    pvals = np.broadcast_to(model.param_values, (P, B)).copy()

    coefficients: dict[str, np.ndarray] = {}
    table: dict[str, tuple[Monomial, ...]] = {}
    for name in names:
        ids, coefficients[name] = _harmonic_coefficients(res, res.output(name), harm, eps, order=order, H=H, B=B)
        table[name] = tuple(model.basis.monomial(i) for i in ids)
    min_order = system.max_degree if system.terms else None
    partial = OutputSpectrum(system=system, excitation=excitation, order=order, params=model.params,
                             frequency=spectrum.omega.copy(), outputs=names, monomial_table=table,
                             coefficients=coefficients, param_values=pvals, convergence={},
                             status=np.array([]), message=())
    convergence, worst, msgs = _diagnose(partial, res.condition, tol=tol, min_order=min_order)
    return OutputSpectrum(system=system, excitation=excitation, order=order, params=model.params,
                          frequency=spectrum.omega.copy(), outputs=names, monomial_table=table,
                          coefficients=coefficients, param_values=pvals, convergence=convergence,
                          status=worst, message=tuple(msgs))


def _output_names(system: PolynomialSystem, outputs: Sequence[str] | None) -> tuple[str, ...]:
    """The outputs to analyse (one name, several, or ``None`` for all), each checked against the model."""
    if isinstance(outputs, str):
        outputs = [outputs]
    names = tuple(outputs) if outputs is not None else system.output_names
    if not names:
        raise ModelError("the model has no outputs")
    for name in names:
        system.output(name)
    return names


def _harmonic_coefficients(res: ProbeResult, per_order: dict[int, tuple[tuple[int, ...], np.ndarray]],
                           harm: np.ndarray, eps: np.ndarray, *, order: int, H: int,
                           B: int) -> tuple[tuple[int, ...], np.ndarray]:
    """One output's probing coefficients gathered by order, monomial and harmonic.

    Parameters
    ----------
    res
        The probing run.
    per_order
        ``res.output(name)``: order → ``(ids, values (ns, k, B))``.
    harm
        Signed harmonic of every type, ``(r,)``.
    eps
        Formal amplitude of every type, ``(B, r)``.
    order, H, B
        Truncation order ``N``, highest harmonic and number of points.

    Returns
    -------
    ids : tuple of int
        Monomial ids of axis 1 (``(0,)`` when nothing contributes).
    coefficients : numpy.ndarray
        Complex ``(N, k, B, H+1)``.
    """
    states, basis = res.states, res.model.basis
    ids = tuple(sorted(set().union(*[set(v[0]) for v in per_order.values()]))) or (0,)
    C = np.zeros((order, len(ids), B, H + 1), dtype=complex)
    for m, (oids, vals) in per_order.items():
        counts = states.by_order[m]
        h = counts @ harm
        keep = (h >= 0) & (h <= H)
        weight = np.prod(eps[None, :, :] ** counts[:, None, :], axis=2)  # (ns, B)
        contrib = basis.embed(oids, vals, ids, axis=1) * weight[:, None, :]  # (ns, k, B)
        for hv in np.unique(h[keep]):
            C[m - 1, :, :, hv] = contrib[h == hv].sum(axis=0)
    return ids, C


def _diagnose(partial: OutputSpectrum, condition: np.ndarray, *, tol: float,
              min_order: int | None) -> tuple[dict[str, SeriesConvergence], np.ndarray, list[str]]:
    """Convergence of every output and the worst status and message per point.

    Parameters
    ----------
    partial
        The spectrum with its coefficients (its convergence, status and message not yet filled).
    condition
        Largest condition number of ``L(jΩ)`` met by the probing run, ``(B,)``.
    tol
        Relative tolerance of the convergence check.
    min_order
        Largest degree of the nonlinear terms (``None`` for a linear model).

    Returns
    -------
    convergence : dict
        Output name → :class:`~ofrf.volterra.convergence.SeriesConvergence`.
    status : numpy.ndarray
        Worst status per point, object ``(B,)``.
    message : list of str
        One line per point.
    """
    names, B, H = partial.outputs, partial.size, partial.max_harmonic
    convergence: dict[str, SeriesConvergence] = {}
    worst = np.empty(B, dtype=object)
    worst.fill(Status.CONVERGED)
    msgs = [""] * B
    for name in names:
        Fo = partial.by_order(name)  # (B, N, H+1)
        w = np.where(np.arange(H + 1) == 0, 1.0, 2.0)
        mags = np.sqrt(np.sum(w * np.abs(Fo) ** 2, axis=2))
        total = np.sqrt(np.sum(w * np.abs(Fo.sum(axis=1)) ** 2, axis=1))
        conv = series_convergence(mags, total, tol=tol, min_order=min_order)
        convergence[name] = conv
        for b in range(B):
            if conv.status[b] != Status.CONVERGED and worst[b] == Status.CONVERGED:
                worst[b] = conv.status[b]
                msgs[b] = f"{name}: {conv.message[b]}"
    bad = ~(condition < COND_LIMIT)
    for b in np.flatnonzero(bad):
        worst[b] = Status.ILL_CONDITIONED
        msgs[b] = (f"L(jΩ) numerically singular at a combination frequency (condition {condition[b]:.3g}): "
                   "undamped resonance or zero static stiffness")
    for b in range(B):
        if not msgs[b]:
            msgs[b] = convergence[names[0]].message[b]
    return convergence, worst, msgs
