"""The Output Frequency Response Function (OFRF).

At one excitation point the output spectrum is a polynomial of the nonlinear
parameters, ``F(jhω) = Σ_terms φ_term · θ^monomial`` (method.md §4).
:class:`OFRF` holds such a polynomial — its terms, where it came from, and how
trustworthy it is — and evaluates it, its gradient and its amplitude,
vectorised over parameter arrays. :meth:`OFRF.analytic` builds it exactly
from the GFRFs; the numerical fit (least squares over solver results) gives
objects of the same class.

Examples
--------
>>> from ofrf.model import sdof_nondimensional
>>> from ofrf.excitation import Sine
>>> m1 = sdof_nondimensional(xi=0.2, form="ab", a=0.002, b=-0.5)
>>> ofrf = OFRF.analytic(m1, Sine(0.2, 1.0), params=["a", "b"], order=7)
>>> [t.text(ofrf.params) for t in ofrf.terms if t.order == 3]
['a', 'a*b', 'a*b^2', 'a*b^3']
>>> str(ofrf.status)
'converged'
>>> bool(abs(ofrf(a=0.0, b=0.0) - ofrf.terms[0].coefficient) < 1e-15)
True
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .._arrays import as_int
from ..errors import ModelError
from ..status import Status
from .convergence import SeriesConvergence, series_convergence
from .polynomial import Monomial, monomial_latex, monomial_str, monomial_values
from .probing import default_polynomial_parameters

if TYPE_CHECKING:  # pragma: no cover
    from ..excitation.signals import Excitation
    from ..model.system import PolynomialSystem

__all__ = ["OFRF", "OFRFTerm", "plot_ofrf", "ofrf_to_xarray", "ofrf_repr_html"]


@dataclass(frozen=True)
class OFRFTerm:
    """One term ``coefficient · θ^monomial`` of an OFRF.

    Attributes
    ----------
    monomial
        Exponents over the OFRF's ``params``.
    coefficient
        Complex coefficient (unit of the output).
    order
        Volterra order the term comes from (analytic OFRF; for a fitted
        term built on the parametric characteristics, the lowest order the
        monomial appears at), else ``None``.
    piece
        Index of the piece of a piecewise OFRF, else ``None``.
    """

    monomial: Monomial
    coefficient: complex
    order: int | None = None
    piece: int | None = None

    def text(self, params: Sequence[str]) -> str:
        """The monomial as text (``"a*b^2"``).

        Parameters
        ----------
        params
            The OFRF's parameter names, one per exponent of :attr:`monomial`.
        """
        return monomial_str(self.monomial, params)


def _format_complex(c: complex, digits: int) -> str:
    return f"{c.real:.{digits}g}{c.imag:+.{digits}g}j"


class OFRF:
    """An output spectrum component as an explicit polynomial of parameters.

    Parameters
    ----------
    params
        Parameter names ``θ``.
    terms
        The terms.
    output
        Output name.
    harmonic
        Harmonic ``h`` of the fundamental the OFRF describes (1: the
        fundamental, 0: the mean).
    frequency
        Fundamental angular frequency, rad/s.
    source
        ``"analytic"`` or ``"fit"``.
    defaults
        Values used for parameters not given to :meth:`__call__`.
    status, message
        Trustworthiness at ``defaults`` (series convergence for an analytic
        OFRF, validation error for a fitted one).
    convergence
        Diagnostic at ``defaults`` (analytic).
    info
        Further details (order, tolerance, excitation).
    domain
        Parameter → ``(lo, hi)`` where the polynomial is valid (a fitted
        OFRF); evaluating outside raises :class:`~ofrf.errors.ModelError`.
    validation
        Error statistics of a fitted OFRF
        (:class:`~ofrf.ofrf_fit.fit.FitValidation`).
    support
        Where a fitted OFRF is validated, when part of its domain is not: the
        solver's sample points in the domain (``"points"``, shape ``(S, P)``)
        and whether each was a valid (stable, converged) solution
        (``"valid"``, ``(S,)``). A value is validated where the nearest sample
        point (in coordinates scaled by the domain's widths) was valid;
        elsewhere :meth:`__call__`, :meth:`amplitude` and :meth:`gradient`
        give NaN. ``None``: validated on the whole domain.
    """

    def __init__(self, *, params: Sequence[str], terms: Sequence[OFRFTerm], output: str, harmonic: int,
                 frequency: float, source: str, defaults: Mapping[str, float], status: Status, message: str,
                 convergence: SeriesConvergence | None = None, info: Mapping[str, Any] | None = None,
                 domain: Mapping[str, tuple[float, float]] | None = None, validation: Any = None,
                 support: Mapping[str, Any] | None = None) -> None:
        self.params = tuple(params)
        self.terms = tuple(terms)
        self.output = output
        self.harmonic = int(harmonic)
        self.frequency = float(frequency)
        self.source = source
        self.defaults = {p: float(defaults[p]) for p in self.params}
        self.status = status
        self.message = message
        self.convergence = convergence
        self.info = dict(info or {})
        self.domain = None if domain is None else {p: (float(domain[p][0]), float(domain[p][1])) for p in self.params}
        self.validation = validation
        self.support = None
        if support is not None:
            pts = np.asarray(support["points"], dtype=float).reshape(-1, len(self.params))
            valid = np.asarray(support["valid"], dtype=bool).reshape(-1)
            if pts.shape[0] != valid.shape[0] or self.domain is None or pts.shape[0] == 0:
                raise ModelError("OFRF support: points and valid flags must match, inside a domain")
            self.support = {"points": pts, "valid": valid}
        exps = np.array([t.monomial for t in self.terms], dtype=np.int64)
        self._exps = exps.reshape(len(self.terms), len(self.params))
        self._coef = np.array([t.coefficient for t in self.terms], dtype=complex)
        self._orders = np.array([t.order if t.order is not None else 0 for t in self.terms], dtype=np.int64)

    # ------------------------------------------------------------------
    @classmethod
    def analytic(cls, system: PolynomialSystem, excitation: Excitation, *, params: Sequence[str] | None = None,
                 order: int = 7, output: str | None = None, harmonic: int = 1, tol: float = 1e-6) -> OFRF:
        """The OFRF from the Volterra series, exactly, to a truncation order.

        Parameters
        ----------
        system
            The model.
        excitation
            One excitation point (scalar amplitude and frequency).
        params
            Nonlinear parameters ``θ`` (default: every parameter of the
            nonlinear terms).
        order
            Truncation order ``N`` of the Volterra series.
        output
            Output name (default: the model's first output).
        harmonic
            Harmonic of the fundamental (1 = fundamental, 0 = mean).
        tol
            Relative tolerance of the convergence check.

        Returns
        -------
        OFRF
            With ``status`` ``converged`` or ``diverging`` at the model's
            parameter values (see :meth:`check` for other values).
        """
        from .spectrum import output_spectrum

        harmonic = as_int(harmonic, "harmonic", ModelError, minimum=0)
        if params is None:
            params = default_polynomial_parameters(system)
        output = system.output(output).name
        spec = output_spectrum(system, excitation, order=order, outputs=[output], params=params, tol=tol)
        if spec.size != 1:
            raise ModelError(f"OFRF.analytic needs one excitation point, got {spec.size} (loop over the batch)")
        terms = [OFRFTerm(m, c, n) for m, c, n in spec.polynomial(output, harmonic=harmonic)]
        if not terms:
            terms = [OFRFTerm((0,) * len(spec.params), 0j, 1)]
        defaults = dict(zip(spec.params, spec.param_values[:, 0]))
        min_order = system.max_degree if system.terms else None
        obj = cls(params=spec.params, terms=terms, output=output, harmonic=harmonic,
                  frequency=float(spec.frequency[0]), source="analytic", defaults=defaults,
                  status=Status.CONVERGED, message="",
                  info={"order": int(order), "tol": float(tol), "min_order": min_order})
        conv = obj.check()
        obj.convergence = conv
        obj.status = conv.status[0]
        obj.message = conv.message[0]
        if spec.status[0] == Status.ILL_CONDITIONED:  # a singular L(jΩ) makes every coefficient unreliable
            obj.status, obj.message = Status.ILL_CONDITIONED, spec.message[0]
        return obj

    @classmethod
    def fit(cls, system: PolynomialSystem, excitation: Excitation, space: Mapping[str, tuple[float, float]],
            **options: Any) -> Any:
        """The numerical OFRF over a box of parameters: see :func:`ofrf.ofrf_fit.fit_ofrf` (same options).

        Parameters
        ----------
        system
            The model.
        excitation
            One excitation point (scalar amplitude and frequency).
        space
            Parameter → ``(lo, hi)``: the box to fit over.
        **options
            Passed on to :func:`~ofrf.ofrf_fit.fit_ofrf` (``output``, ``harmonic``, ``basis``, ``tol``, …).

        Returns
        -------
        OFRF or PiecewiseOFRF
            The fitted polynomial (several pieces when one did not meet ``tol``).
        """
        from ..ofrf_fit.fit import fit_ofrf

        return fit_ofrf(system, excitation, space, **options)

    # ------------------------------------------------------------------
    def _values(self, values: Mapping[str, Any]) -> list[np.ndarray]:
        unknown = [k for k in values if k not in self.params]
        if unknown:
            raise ModelError(f"unknown OFRF parameter '{unknown[0]}' (params: {', '.join(self.params) or 'none'})")
        out = []
        for p in self.params:
            v = values.get(p, self.defaults[p])
            try:
                a = np.asarray(v, dtype=float)
            except (TypeError, ValueError):
                raise ModelError(f"parameter {p}: expected numbers, got {v!r}") from None
            if not np.all(np.isfinite(a)):
                raise ModelError(f"parameter {p}: values must be finite")
            if self.domain is not None:
                lo, hi = self.domain[p]
                span = 1e-12 * max(abs(lo), abs(hi), hi - lo)
                bad = (a < lo - span) | (a > hi + span)
                if np.any(bad):
                    raise ModelError(f"parameter {p} = {a[bad].flat[0]:g} outside the fitted range [{lo:g}, {hi:g}]")
            out.append(a)
        return list(np.broadcast_arrays(*out)) if out else []

    def _monomials(self, vals: list[np.ndarray], exps: np.ndarray | None = None) -> np.ndarray:
        exps = self._exps if exps is None else exps
        mv = monomial_values(exps, vals)
        return mv

    def validated(self, **values: Any) -> np.ndarray:
        """Whether the OFRF is validated at parameter values (see :attr:`support`), broadcast shape.

        Parameters
        ----------
        **values
            Parameter name → value (scalars or arrays); parameters not given take :attr:`defaults`.
        """
        vals = self._values(values)
        return self._validated(vals)

    def _validated(self, vals: list[np.ndarray]) -> np.ndarray:
        shape = vals[0].shape if vals else ()
        if self.support is None:
            return np.ones(shape, dtype=bool)
        width = np.array([max(self.domain[p][1] - self.domain[p][0], 1e-300) for p in self.params])
        q = np.stack([v.reshape(-1) for v in vals], axis=1) / width  # (N, P)
        pts = self.support["points"] / width  # (S, P)
        out = np.empty(q.shape[0], dtype=bool)
        step = max(1, 2_000_000 // max(pts.shape[0], 1))
        for i in range(0, q.shape[0], step):  # (nearest sample point, in chunks)
            d = ((q[i:i + step, None, :] - pts[None, :, :]) ** 2).sum(axis=2)
            out[i:i + step] = self.support["valid"][np.argmin(d, axis=1)]
        return out.reshape(shape)

    def __call__(self, **values: Any) -> np.ndarray:
        """Complex ``F(jhω)`` at parameter values (arrays broadcast; missing ones take :attr:`defaults`).

        NaN where the value is not a valid answer: where a fitted OFRF is not
        validated (see :attr:`support`), and where the truncated Volterra
        series of an analytic OFRF does not converge (:meth:`check`; the
        polynomial itself is in :attr:`terms`).
        """
        vals = self._values(values)
        if self.source == "analytic":
            contrib = self._by_order(vals)
            return np.where(self._converges(contrib), contrib.sum(axis=-1), np.nan + 0j)
        mv = self._monomials(vals)
        out = np.tensordot(self._coef, mv, axes=(0, 0))
        if self.support is not None:
            out = np.where(self._validated(vals), out, np.nan + 0j)
        return out

    def _converges(self, contrib: np.ndarray) -> np.ndarray:
        """Where the series with per-order contributions ``contrib (*shape, N)`` converges, ``shape``."""
        if self.status is Status.ILL_CONDITIONED:  # every coefficient is unreliable
            return np.zeros(contrib.shape[:-1], dtype=bool)
        flat = contrib.reshape(-1, contrib.shape[-1])
        conv = series_convergence(np.abs(flat), np.abs(flat.sum(axis=1)), tol=float(self.info.get("tol", 1e-6)),
                                  min_order=self.info.get("min_order"))
        return (np.asarray(conv.status, dtype=object) == Status.CONVERGED).reshape(contrib.shape[:-1])

    def amplitude(self, **values: Any) -> np.ndarray:
        """Amplitude of the harmonic, ``2|F|`` (``|F|`` for the mean).

        Parameters
        ----------
        **values
            Parameter name → value (scalars or arrays, broadcast together); parameters not given take
            :attr:`defaults`.

        Returns
        -------
        numpy.ndarray
            Real amplitudes (unit of the output), broadcast shape of ``values``.
        """
        return np.abs(self(**values)) * (1.0 if self.harmonic == 0 else 2.0)

    def gradient(self, **values: Any) -> dict[str, np.ndarray]:
        """``∂F/∂θ_i`` for every parameter (complex arrays, broadcast shape of the values).

        Parameters
        ----------
        **values
            Parameter name → value (scalars or arrays, broadcast together); parameters not given take
            :attr:`defaults`.
        """
        vals = self._values(values)
        out = {}
        for i, p in enumerate(self.params):
            e = self._exps[:, i]
            d = self._exps.copy()
            d[:, i] = np.maximum(e - 1, 0)
            mv = self._monomials(vals, d)
            out[p] = np.tensordot(self._coef * e, mv, axes=(0, 0))
        ok = None
        if self.source == "analytic":
            ok = self._converges(self._by_order(vals))
        elif self.support is not None:
            ok = self._validated(vals)
        if ok is not None:
            out = {p: np.where(ok, g, np.nan + 0j) for p, g in out.items()}
        return out

    def by_order(self, **values: Any) -> np.ndarray:
        """Contribution of each Volterra order, complex ``(*shape, N)`` (analytic OFRF).

        Parameters
        ----------
        **values
            Parameter name → value (scalars or arrays, broadcast together); parameters not given take
            :attr:`defaults`. ``shape`` is their broadcast shape; ``N`` the highest order of the terms.
        """
        return self._by_order(self._values(values))

    def _by_order(self, vals: list[np.ndarray]) -> np.ndarray:
        mv = self._monomials(vals)
        N = int(self._orders.max(initial=1))
        out = np.zeros((N,) + mv.shape[1:], dtype=complex)
        for n in range(1, N + 1):
            sel = self._orders == n
            if np.any(sel):
                out[n - 1] = np.tensordot(self._coef[sel], mv[sel], axes=(0, 0))
        return np.moveaxis(out, 0, -1)

    def check(self, **values: Any) -> SeriesConvergence:
        """Convergence of the truncated series at parameter values (flattened batch).

        Parameters
        ----------
        **values
            Parameter name → value (scalars or arrays, broadcast together); parameters not given take
            :attr:`defaults`.

        Raises
        ------
        ModelError
            For a fitted OFRF (it has no orders).
        """
        if self.source != "analytic":
            raise ModelError("check() needs an analytic OFRF; a fitted OFRF carries its validation error instead")
        contrib = self.by_order(**values)
        N = contrib.shape[-1]
        flat = contrib.reshape(-1, N)
        return series_convergence(np.abs(flat), np.abs(flat.sum(axis=1)), tol=float(self.info.get("tol", 1e-6)),
                                  min_order=self.info.get("min_order"))

    # ------------------------------------------------------------------
    def combined(self) -> dict[Monomial, complex]:
        """Monomial → coefficient with the orders summed (the polynomial itself)."""
        out: dict[Monomial, complex] = {}
        for t in self.terms:
            out[t.monomial] = out.get(t.monomial, 0j) + t.coefficient
        return out

    def to_table(self, *, digits: int = 8) -> str:
        """The terms as a Markdown table (order, monomial, coefficient).

        Parameters
        ----------
        digits
            Significant digits of the coefficients.
        """
        lines = ["| order | monomial | Re φ | Im φ | abs φ |", "|---:|---|---:|---:|---:|"]
        for t in self.terms:
            c = complex(t.coefficient)
            order = "" if t.order is None else str(t.order)
            lines.append(f"| {order} | {t.text(self.params)} | {c.real:.{digits}g} | {c.imag:.{digits}g} | "
                         f"{abs(c):.{digits}g} |")
        return "\n".join(lines)

    def to_latex(self, *, digits: int = 6) -> str:
        r"""The polynomial in LaTeX, ``F(j\omega) = (…) + (…)\,\xi_{1} + …``.

        Parameters
        ----------
        digits
            Significant digits of the coefficients.
        """
        parts = []
        for mono, c in self.combined().items():
            coef = "(" + _format_complex(c, digits).replace("j", r"\,j") + ")"
            m = monomial_latex(mono, self.params)
            parts.append(coef if m == "1" else rf"{coef}\,{m}")
        lhs = "F(j\\omega)" if self.harmonic == 1 else f"F(j{self.harmonic}\\omega)"
        return f"{lhs} = " + (" + ".join(parts) if parts else "0")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description (terms with real and imaginary parts); :meth:`from_dict` reads it back."""
        out = {
            "source": self.source,
            "output": self.output,
            "harmonic": self.harmonic,
            "frequency_rad_s": self.frequency,
            "params": list(self.params),
            "defaults": self.defaults,
            "status": str(self.status.value),
            "message": self.message,
            "info": self.info,
            "terms": [
                {"monomial": list(t.monomial), "text": t.text(self.params), "order": t.order,
                 "re": float(complex(t.coefficient).real), "im": float(complex(t.coefficient).imag)}
                for t in self.terms
            ],
        }
        if self.domain is not None:
            out["domain"] = {p: list(v) for p, v in self.domain.items()}
        if self.validation is not None:
            out["validation"] = self.validation.to_dict()
        if self.support is not None:
            out["support"] = {"points": self.support["points"].tolist(),
                              "valid": [bool(v) for v in self.support["valid"]]}
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> OFRF:
        """Rebuild an OFRF from :meth:`to_dict` output (plain data only; no code is run).

        Parameters
        ----------
        data
            A mapping as written by :meth:`to_dict` (``status``, ``message``, ``info``, ``domain`` and
            ``validation`` may be missing).

        Raises
        ------
        ModelError
            When a field is missing or malformed.
        """
        try:
            params = [str(p) for p in data["params"]]
            terms = []
            for t in data["terms"]:
                mono = tuple(int(e) for e in t["monomial"])
                if len(mono) != len(params) or min(mono, default=0) < 0:
                    raise ValueError(f"monomial {t['monomial']!r} does not match params {params}")
                order = t.get("order")
                terms.append(OFRFTerm(mono, complex(float(t["re"]), float(t["im"])),
                                      None if order is None else int(order)))
            status = Status(str(data.get("status", "converged")))
            domain = data.get("domain")
            validation = data.get("validation")
            if validation is not None:
                from ..ofrf_fit.fit import FitValidation

                validation = FitValidation.from_dict(validation)
            return cls(params=params, terms=terms, output=str(data["output"]), harmonic=int(data["harmonic"]),
                       frequency=float(data["frequency_rad_s"]), source=str(data["source"]),
                       defaults={p: float(data["defaults"][p]) for p in params}, status=status,
                       message=str(data.get("message", "")), info=dict(data.get("info", {})),
                       domain=None if domain is None else {p: tuple(domain[p]) for p in params},
                       validation=validation, support=data.get("support"))
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelError(f"not an OFRF description: {exc}") from None

    def to_json(self) -> str:
        """:meth:`to_dict` as a JSON string."""
        return json.dumps(self.to_dict(), indent=2)

    def plot(self, param: str | None = None, *, span: tuple[float, float] | None = None, points: int = 201,
             ax: Any = None) -> Any:
        """Amplitude along one parameter, the others at their defaults (see :func:`plot_ofrf`).

        Parameters
        ----------
        param
            Parameter to vary (default: the first).
        span
            Its range (default: the domain, or 0 … 2× its default).
        points
            Samples.
        ax
            Matplotlib axes (default: a new figure).
        """
        return plot_ofrf(self, param, span=span, points=points, ax=ax)

    def to_xarray(self) -> Any:
        """The terms as an :class:`xarray.Dataset` (see :func:`ofrf_to_xarray`)."""
        return ofrf_to_xarray(self)

    def _repr_html_(self) -> str:
        return ofrf_repr_html(self)

    def __repr__(self) -> str:
        return (f"OFRF({self.source}, output={self.output!r}, harmonic={self.harmonic}, params={list(self.params)}, "
                f"terms={len(self.terms)}, status={self.status.value})")


def plot_ofrf(ofrf: Any, param: str | None = None, *, span: tuple[float, float] | None = None, points: int = 201,
              ax: Any = None, label: str | None = None) -> Any:
    """Amplitude of an OFRF along one parameter, the others at their defaults.

    Parameters
    ----------
    ofrf
        An :class:`OFRF` or :class:`~ofrf.ofrf_fit.PiecewiseOFRF`.
    param
        The parameter along which to draw (default: the first).
    span
        ``(lo, hi)`` of that parameter (default: the OFRF's domain, or 0 … 2× its default value).
    points
        Number of samples.
    ax
        Matplotlib axes to draw into (default: a new figure).
    label
        Legend label.

    Returns
    -------
    matplotlib.axes.Axes
    """
    from ..report.notebook import figure_axes

    if not ofrf.params:
        raise ModelError("the OFRF has no parameters to plot against")
    p = ofrf.params[0] if param is None else param
    if p not in ofrf.params:
        raise ModelError(f"unknown parameter '{p}' (params: {', '.join(ofrf.params)})")
    if span is None:
        dom = getattr(ofrf, "domain", None)
        d = float(ofrf.defaults[p])
        span = tuple(dom[p]) if dom else (min(0.0, 2 * d), max(0.0, 2 * d) if d else 1.0)
    x = np.linspace(float(span[0]), float(span[1]), int(points))
    vals = {q: (x if q == p else np.full_like(x, float(ofrf.defaults[q]))) for q in ofrf.params}
    _, ax = figure_axes(ax)
    ax.plot(x, ofrf.amplitude(**vals), lw=1.4, label=label or f"{ofrf.source} OFRF")
    others = ", ".join(f"{q} = {ofrf.defaults[q]:.4g}" for q in ofrf.params if q != p)
    ax.set_xlabel(p)
    ax.set_ylabel(f"{ofrf.output} amplitude (harmonic {ofrf.harmonic})")
    ax.set_title(f"ω = {ofrf.frequency:g} rad/s" + (f"; {others}" if others else ""), fontsize=9)
    ax.legend(fontsize=8)
    return ax


def ofrf_to_xarray(ofrf: Any) -> Any:
    """The terms of an OFRF (or of every piece of a piecewise one) as an :class:`xarray.Dataset`.

    Dimension ``term`` (and ``param``): ``coefficient`` (complex), ``order`` (−1 when unknown), ``piece``
    (−1 for a single polynomial), ``exponent`` ``(term, param)`` and ``monomial`` (text).

    Parameters
    ----------
    ofrf
        An :class:`OFRF` or :class:`~ofrf.ofrf_fit.PiecewiseOFRF`.
    """
    import xarray as xr

    polys = list(getattr(ofrf, "pieces", [ofrf]))
    rows = [(i if len(polys) > 1 else -1, t) for i, o in enumerate(polys) for t in o.terms]
    P = len(ofrf.params)
    return xr.Dataset(
        {"coefficient": ("term", np.array([complex(t.coefficient) for _, t in rows], dtype=complex)),
         "order": ("term", np.array([-1 if t.order is None else t.order for _, t in rows], dtype=np.int64)),
         "piece": ("term", np.array([i for i, _ in rows], dtype=np.int64)),
         "exponent": (("term", "param"), np.array([t.monomial for _, t in rows], dtype=np.int64).reshape(-1, P)),
         "monomial": ("term", np.array([t.text(ofrf.params) for _, t in rows]))},
        coords={"param": list(ofrf.params)},
        attrs={"output": ofrf.output, "harmonic": ofrf.harmonic, "frequency_rad_s": ofrf.frequency,
               "source": ofrf.source, "status": str(ofrf.status.value), "message": ofrf.message})


def ofrf_repr_html(ofrf: Any) -> str:
    """Notebook view of an OFRF: status and the first terms.

    Parameters
    ----------
    ofrf
        An :class:`OFRF` or :class:`~ofrf.ofrf_fit.PiecewiseOFRF`.

    Returns
    -------
    str
        An HTML fragment (see :func:`~ofrf.report.notebook.repr_html`).
    """
    from ..report.notebook import repr_html

    polys = list(getattr(ofrf, "pieces", [ofrf]))
    rows = [{"piece": i if len(polys) > 1 else "", "order": t.order, "monomial": t.text(ofrf.params),
             "coefficient": complex(t.coefficient)} for i, o in enumerate(polys) for t in o.terms]
    note = f"{ofrf.status.value}: {ofrf.message}"
    return repr_html(f"OFRF ({ofrf.source}) of {ofrf.output}, harmonic {ofrf.harmonic}", rows, note=note)
