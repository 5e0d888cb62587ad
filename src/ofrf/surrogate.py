"""Surrogates of an output harmonic: explicit polynomials of the parameters.

At one excitation point the output spectrum is a polynomial of the nonlinear
parameters, ``F(jhω) = Σ_terms φ_term · θ^monomial`` (the method notes,
``docs/method.md``, "The OFRF"). This module holds the types every producer returns
and every consumer reads:

* :class:`Surrogate` — the interface: ``__call__(**params)``, ``amplitude``,
  ``gradient``, ``validated``, ``terms``, ``to_table``, ``to_latex``,
  ``to_dict`` / ``to_json``, ``plot``, ``to_xarray``, ``status``, ``message``,
  ``validation``;
* :class:`OFRF` — one polynomial (its terms, where it came from, how
  trustworthy it is), evaluated vectorised over parameter arrays;
* :class:`PiecewiseOFRF` — polynomial pieces on sub-boxes (the subsection
  method); :class:`FitValidation` — the error statistics of a fitted piece;
* :class:`SurrogateMixin` — the views both share (amplitude, plot, xarray,
  notebook HTML, JSON).

The producers are :func:`ofrf.volterra.analytic_ofrf` (exact, from the GFRFs:
an :class:`~ofrf.volterra.AnalyticOFRF`, which adds the series-convergence
check) and :func:`ofrf.ofrf_fit.fit_ofrf` (least squares over solver
results); :func:`ofrf.design.optimize` consumes the interface.

Examples
--------
>>> o = OFRF(params=["a"], terms=[OFRFTerm((0,), 1 + 0j), OFRFTerm((1,), 2j)], output="y", harmonic=1,
...          frequency=1.0, source="fit", defaults={"a": 0.5}, status=Status.CONVERGED, message="")
>>> complex(o(a=1.0)), complex(o.gradient(a=1.0)["a"])
((1+2j), 2j)
>>> round(float(o.amplitude()), 6)  # 2 |1 + 0.5 · 2j| at the default a = 0.5
2.828427
>>> o.to_latex(digits=2)
'F(j\\\\omega) = (1+0\\\\,j) + (0+2\\\\,j)\\\\,a'
>>> OFRF.from_dict(o.to_dict()).terms == o.terms
True
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ._monomials import Monomial, monomial_latex, monomial_str, monomial_values
from .errors import ModelError, OfrfError
from .status import Status

__all__ = [
    "FitValidation",
    "OFRF",
    "OFRFTerm",
    "PiecewiseOFRF",
    "Surrogate",
    "SurrogateMixin",
    "box_text",
    "ofrf_repr_html",
    "ofrf_to_xarray",
    "plot_ofrf",
]

# a value this far (relative to the box's scale) outside a fitted domain still counts as inside: the
# box edges come back from JSON and from arithmetic on the bounds with rounding errors
_DOMAIN_SLACK = 1e-12
# nearest-support-point search in chunks of at most this many (query, sample) pairs: bounded memory
_SUPPORT_CHUNK = 2_000_000
# OFRF subclasses by the ``source`` they produce (filled by ``class X(OFRF, source=...)``)
_SOURCES: dict[str, type[OFRF]] = {}
# sources whose class lives with a producer above this module: where to find it (error messages only)
_PRODUCERS = {"analytic": "ofrf.volterra"}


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


@dataclass(frozen=True, kw_only=True)
class FitValidation:
    """Error statistics of one fitted piece (or, aggregated, of a piecewise OFRF).

    Attributes
    ----------
    points_solved
        Solver points computed inside the piece.
    points_fit, points_holdout
        Stable points used for the least squares and for validation.
    excluded
        Status → count of points not fitted (unstable, failed, …).
    max_rel_error, rms_rel_error
        Held-out ``|F̂ - F| / |F|``: maximum and RMS.
    cond_unscaled, cond_scaled
        Condition number of the regression matrix without and with α-scaling.
    basis
        Description of the basis; ``terms`` its size.
    tol
        Requested relative error; ``met`` whether it was reached.
    history
        The refinement steps taken, one line each.
    """

    points_solved: int
    points_fit: int
    points_holdout: int
    excluded: dict[str, int]
    max_rel_error: float
    rms_rel_error: float
    cond_unscaled: float
    cond_scaled: float
    basis: str
    terms: int
    tol: float
    met: bool
    history: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        d = asdict(self)
        d["history"] = list(self.history)
        return d

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> FitValidation:
        """Inverse of :meth:`to_dict`.

        Parameters
        ----------
        data
            A mapping as written by :meth:`to_dict` (``history`` and ``excluded`` may be missing).
        """
        d = dict(data)
        d["history"] = tuple(str(h) for h in d.get("history", ()))
        d["excluded"] = {str(k): int(v) for k, v in dict(d.get("excluded", {})).items()}
        return cls(**d)


def box_text(box: Mapping[str, tuple[float, float]]) -> str:
    """A box as text, ``"a ∈ [0, 10], b ∈ [-1, 0]"``.

    Parameters
    ----------
    box
        Parameter name → ``(lo, hi)``.
    """
    return ", ".join(f"{p} ∈ [{lo:g}, {hi:g}]" for p, (lo, hi) in box.items())


# ---------------------------------------------------------------------------
@runtime_checkable
class Surrogate(Protocol):
    """What every surrogate of one output harmonic offers (:class:`OFRF`, :class:`PiecewiseOFRF`).

    Attributes
    ----------
    params
        Parameter names ``θ``.
    output, harmonic, frequency
        Output name, harmonic ``h`` of the fundamental, fundamental angular frequency in rad/s.
    source
        ``"analytic"`` or ``"fit"``.
    defaults
        Values used for parameters not given.
    domain
        Parameter → ``(lo, hi)`` where the polynomial is valid (``None``: anywhere).
    status, message
        Trustworthiness (series convergence, validation error).
    terms
        The polynomial's terms (:class:`OFRFTerm`).
    validation
        :class:`FitValidation` of a fitted surrogate, else ``None``.
    """

    params: tuple[str, ...]
    output: str
    harmonic: int
    frequency: float
    source: str
    defaults: dict[str, float]
    domain: dict[str, tuple[float, float]] | None
    status: Status
    message: str
    terms: tuple[OFRFTerm, ...]
    validation: FitValidation | None

    def __call__(self, **values: Any) -> np.ndarray:
        """Complex ``F(jhω)`` at parameter values (arrays broadcast); NaN where it is not a valid answer."""
        ...

    def amplitude(self, **values: Any) -> np.ndarray:
        """Amplitude ``2|F|`` (``|F|`` for the mean), broadcast shape of the values.

        Parameters
        ----------
        **values
            Parameter name → value (scalars or arrays); omitted parameters take :attr:`defaults`.
        """
        ...

    def gradient(self, **values: Any) -> dict[str, np.ndarray]:
        """``∂F/∂θ_i`` for every parameter (complex arrays, broadcast shape of the values).

        Parameters
        ----------
        **values
            Parameter name → value (scalars or arrays); omitted parameters take :attr:`defaults`.
        """
        ...

    def validated(self, **values: Any) -> np.ndarray:
        """Whether the surrogate is validated at parameter values, broadcast shape.

        Parameters
        ----------
        **values
            Parameter name → value (scalars or arrays); omitted parameters take :attr:`defaults`.
        """
        ...

    def to_table(self, *, digits: int = 8) -> str:
        """The terms as a Markdown table.

        Parameters
        ----------
        digits
            Significant digits of the coefficients.
        """
        ...

    def to_latex(self, *, digits: int = 6) -> str:
        """The polynomial in LaTeX.

        Parameters
        ----------
        digits
            Significant digits of the coefficients.
        """
        ...

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description (read back by the class's ``from_dict``)."""
        ...

    def to_json(self) -> str:
        """:meth:`to_dict` as a JSON string."""
        ...

    def plot(self, param: str | None = None, *, span: tuple[float, float] | None = None, points: int = 201,
             ax: Any = None) -> Any:
        """Amplitude along one parameter, the others at their defaults.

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
        ...

    def to_xarray(self) -> Any:
        """The terms as an :class:`xarray.Dataset`."""
        ...


class SurrogateMixin:
    """The views shared by the surrogates: amplitude, JSON, plot, xarray and notebook HTML.

    A class using it provides ``__call__(**values)``, ``harmonic`` and ``to_dict()`` (and, for the plot, the
    rest of :class:`Surrogate`).
    """

    harmonic: int

    def amplitude(self, **values: Any) -> np.ndarray:
        """Amplitude of the harmonic, ``2|F|`` (``|F|`` for the mean).

        Parameters
        ----------
        **values
            Parameter name → value (scalars or arrays, broadcast together); parameters not given take
            the ``defaults``. NaN where the surrogate is not a valid answer.

        Returns
        -------
        numpy.ndarray
            Real amplitudes (unit of the output), broadcast shape of ``values``.
        """
        return np.abs(self(**values)) * (1.0 if self.harmonic == 0 else 2.0)  # type: ignore[operator]

    def to_json(self) -> str:
        """``to_dict()`` as a JSON string."""
        return json.dumps(self.to_dict(), indent=2)  # type: ignore[attr-defined]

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
        """The terms (of every piece) as an :class:`xarray.Dataset` (see :func:`ofrf_to_xarray`)."""
        return ofrf_to_xarray(self)

    def _repr_html_(self) -> str:
        return ofrf_repr_html(self)


def _format_complex(c: complex, digits: int) -> str:
    return f"{c.real:.{digits}g}{c.imag:+.{digits}g}j"


# ---------------------------------------------------------------------------
class OFRF(SurrogateMixin):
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
        ``"fit"`` (or another producer's name; ``"analytic"`` OFRFs are
        :class:`~ofrf.volterra.AnalyticOFRF`, built by
        :func:`~ofrf.volterra.analytic_ofrf`).
    defaults
        Values used for parameters not given to :meth:`__call__`.
    status, message
        Trustworthiness at ``defaults`` (series convergence for an analytic
        OFRF, validation error for a fitted one).
    info
        Further details (order, tolerance, excitation).
    domain
        Parameter → ``(lo, hi)`` where the polynomial is valid (a fitted
        OFRF); evaluating outside raises :class:`~ofrf.errors.ModelError`.
    validation
        Error statistics of a fitted OFRF (:class:`FitValidation`).
    support
        Where a fitted OFRF is validated, when part of its domain is not: the
        solver's sample points in the domain (``"points"``, shape ``(S, P)``)
        and whether each was a valid (stable, converged) solution
        (``"valid"``, ``(S,)``). A value is validated where the nearest sample
        point (in coordinates scaled by the domain's widths) was valid;
        elsewhere :meth:`__call__`, :meth:`amplitude` and :meth:`gradient`
        give NaN. ``None``: validated on the whole domain.

    Attributes
    ----------
    convergence
        The producer's convergence diagnostic at ``defaults`` (analytic OFRF), else ``None``.
    """

    convergence: Any = None

    def __init_subclass__(cls, *, source: str | None = None, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if source is not None:
            _SOURCES[source] = cls

    def __init__(self, *, params: Sequence[str], terms: Sequence[OFRFTerm], output: str, harmonic: int,
                 frequency: float, source: str, defaults: Mapping[str, float], status: Status, message: str,
                 info: Mapping[str, Any] | None = None, domain: Mapping[str, tuple[float, float]] | None = None,
                 validation: FitValidation | None = None, support: Mapping[str, Any] | None = None) -> None:
        kind = _SOURCES.get(source)
        if kind is not None and not isinstance(self, kind):
            raise ModelError(f"source: '{source}' OFRFs are {kind.__name__} objects (built by their producer)")
        self.params = tuple(params)
        self.terms = tuple(terms)
        self.output = output
        self.harmonic = int(harmonic)
        self.frequency = float(frequency)
        self.source = source
        self.defaults = {p: float(defaults[p]) for p in self.params}
        self.status = status
        self.message = message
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
                span = _DOMAIN_SLACK * max(abs(lo), abs(hi), hi - lo)
                bad = (a < lo - span) | (a > hi + span)
                if np.any(bad):
                    raise ModelError(f"parameter {p} = {a[bad].flat[0]:g} outside the fitted range [{lo:g}, {hi:g}]")
            out.append(a)
        return list(np.broadcast_arrays(*out)) if out else []

    def _monomials(self, vals: list[np.ndarray], exps: np.ndarray | None = None) -> np.ndarray:
        return monomial_values(self._exps if exps is None else exps, vals)

    def _valid(self, vals: list[np.ndarray]) -> np.ndarray | None:
        """Where the polynomial is a valid answer at checked values (broadcast shape); ``None``: everywhere.

        A subclass whose producer has its own criterion (the analytic OFRF: series convergence) overrides it.
        """
        return None if self.support is None else self._validated(vals)

    def _value(self, vals: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray | None]:
        """``F`` at checked values and where it is valid (see :meth:`_valid`)."""
        return np.tensordot(self._coef, self._monomials(vals), axes=(0, 0)), self._valid(vals)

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
        step = max(1, _SUPPORT_CHUNK // max(pts.shape[0], 1))
        for i in range(0, q.shape[0], step):  # (nearest sample point, in chunks)
            d = ((q[i:i + step, None, :] - pts[None, :, :]) ** 2).sum(axis=2)
            out[i:i + step] = self.support["valid"][np.argmin(d, axis=1)]
        return out.reshape(shape)

    def __call__(self, **values: Any) -> np.ndarray:
        """Complex ``F(jhω)`` at parameter values (arrays broadcast; missing ones take :attr:`defaults`).

        NaN where the value is not a valid answer: where a fitted OFRF is not
        validated (see :attr:`support`), and where the truncated Volterra
        series of an analytic OFRF does not converge (its ``check``; the
        polynomial itself is in :attr:`terms`).
        """
        out, ok = self._value(self._values(values))
        return out if ok is None else np.where(ok, out, np.nan + 0j)

    def gradient(self, **values: Any) -> dict[str, np.ndarray]:
        """``∂F/∂θ_i`` for every parameter (complex arrays, broadcast shape of the values).

        Parameters
        ----------
        **values
            Parameter name → value (scalars or arrays, broadcast together); parameters not given take
            :attr:`defaults`. NaN where :meth:`__call__` gives NaN.
        """
        vals = self._values(values)
        out = {}
        for i, p in enumerate(self.params):
            e = self._exps[:, i]
            d = self._exps.copy()
            d[:, i] = np.maximum(e - 1, 0)
            mv = self._monomials(vals, d)
            out[p] = np.tensordot(self._coef * e, mv, axes=(0, 0))
        ok = self._valid(vals)
        if ok is not None:
            out = {p: np.where(ok, g, np.nan + 0j) for p, g in out.items()}
        return out

    def by_order(self, **values: Any) -> np.ndarray:
        """Contribution of each Volterra order, complex ``(*shape, N)`` (terms without an order count as none).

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

    def check(self, **values: Any) -> Any:
        """Convergence of the truncated series at parameter values (an analytic OFRF only).

        Parameters
        ----------
        **values
            Parameter name → value (scalars or arrays, broadcast together).

        Raises
        ------
        ModelError
            Always here: a fitted OFRF has no series to check
            (:meth:`ofrf.volterra.AnalyticOFRF.check` has).
        """
        raise ModelError("check() needs an analytic OFRF; a fitted OFRF carries its validation error instead")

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

        The class follows the description's ``source``: an analytic description gives an
        :class:`~ofrf.volterra.AnalyticOFRF` (with ``ofrf.volterra`` imported, as ``ofrf.OFRF`` and
        ``ofrf.volterra.OFRF`` do).

        Parameters
        ----------
        data
            A mapping as written by :meth:`to_dict` (``status``, ``message``, ``info``, ``domain`` and
            ``validation`` may be missing).

        Raises
        ------
        ModelError
            When a field is missing or malformed, or the producer of an analytic description is not loaded.
        """
        try:
            source = str(data["source"])
        except (KeyError, TypeError) as exc:
            raise ModelError(f"not an OFRF description: {exc}") from None
        kind = _SOURCES.get(source, OFRF)
        if kind is OFRF and source in _PRODUCERS:
            raise ModelError(f"source: reading an {source} OFRF needs its producer: import {_PRODUCERS[source]}")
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
                validation = FitValidation.from_dict(validation)
            return kind(params=params, terms=terms, output=str(data["output"]), harmonic=int(data["harmonic"]),
                        frequency=float(data["frequency_rad_s"]), source=source,
                        defaults={p: float(data["defaults"][p]) for p in params}, status=status,
                        message=str(data.get("message", "")), info=dict(data.get("info", {})),
                        domain=None if domain is None else {p: tuple(domain[p]) for p in params},
                        validation=validation, support=data.get("support"))
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelError(f"not an OFRF description: {exc}") from None

    def __repr__(self) -> str:
        return (f"OFRF({self.source}, output={self.output!r}, harmonic={self.harmonic}, params={list(self.params)}, "
                f"terms={len(self.terms)}, status={self.status.value})")


# ---------------------------------------------------------------------------
class PiecewiseOFRF(SurrogateMixin):
    """An OFRF made of polynomial pieces on sub-boxes (the subsection method).

    Same interface as :class:`OFRF` (:class:`Surrogate`); a point is evaluated
    with the piece whose box contains it (the first one on a shared edge).

    Parameters
    ----------
    pieces
        The pieces, each an :class:`OFRF` with its ``domain`` and ``validation``.

    Attributes
    ----------
    pieces
        The pieces, in order (``term.piece`` of their terms is their index).
    """

    source = "fit"

    def __init__(self, pieces: Sequence[OFRF]) -> None:
        if not pieces:
            raise OfrfError("a piecewise OFRF needs at least one piece")
        self.pieces = tuple(pieces)
        first = self.pieces[0]
        self.params, self.output, self.harmonic = first.params, first.output, first.harmonic
        self.frequency, self.defaults = first.frequency, dict(first.defaults)
        self.domain = {p: (min(o.domain[p][0] for o in self.pieces), max(o.domain[p][1] for o in self.pieces))
                       for p in self.params}
        worst = max(self.pieces, key=lambda o: o.validation.max_rel_error)
        met = all(o.validation.met and o.status is Status.CONVERGED for o in self.pieces)
        self.status = Status.CONVERGED if met else Status.FAILED
        self.message = (f"{len(self.pieces)} pieces; worst held-out max relative error "
                        f"{worst.validation.max_rel_error:.3g} ({box_text(worst.domain)})")
        partial = [o for o in self.pieces if o.support is not None]
        if partial:
            self.message += (f"; {len(partial)} of them validated only near their valid solver points (NaN "
                             "elsewhere)")
        self.info = dict(first.info, pieces=len(self.pieces))

    @property
    def terms(self) -> tuple[OFRFTerm, ...]:
        """Terms of every piece (``term.piece`` says which)."""
        return tuple(t for o in self.pieces for t in o.terms)

    @property
    def validation(self) -> FitValidation:
        """Aggregated statistics: worst error over the pieces, summed point counts."""
        vals = [o.validation for o in self.pieces]
        excluded: dict[str, int] = {}
        for v in vals:
            for k, n in v.excluded.items():
                excluded[k] = excluded.get(k, 0) + n
        return FitValidation(
            points_solved=sum(v.points_solved for v in vals), points_fit=sum(v.points_fit for v in vals),
            points_holdout=sum(v.points_holdout for v in vals), excluded=excluded,
            max_rel_error=max(v.max_rel_error for v in vals),
            rms_rel_error=float(np.sqrt(np.mean([v.rms_rel_error**2 for v in vals]))),
            cond_unscaled=max(v.cond_unscaled for v in vals), cond_scaled=max(v.cond_scaled for v in vals),
            basis=f"{len(vals)} pieces: " + "; ".join(sorted({v.basis for v in vals})),
            terms=sum(v.terms for v in vals), tol=vals[0].tol, met=all(v.met for v in vals),
            history=tuple(dict.fromkeys(h for v in vals for h in v.history)))

    def _which(self, vals: dict[str, np.ndarray]) -> np.ndarray:
        shape = np.broadcast(*vals.values()).shape if vals else ()
        which = np.full(shape, -1)
        for i, o in enumerate(self.pieces):
            inside = np.ones(shape, dtype=bool)
            for p in self.params:
                lo, hi = o.domain[p]
                inside &= (vals[p] >= lo) & (vals[p] <= hi)
            which = np.where((which < 0) & inside, i, which)
        return which

    def _dispatch(self, method: str, values: Mapping[str, Any]) -> Any:
        for k in values:
            if k not in self.params:
                raise OfrfError(f"unknown OFRF parameter '{k}' (params: {', '.join(self.params)})")
        vals = {p: np.asarray(values.get(p, self.defaults[p]), dtype=float) for p in self.params}
        vals = dict(zip(vals, np.broadcast_arrays(*vals.values())))
        which = self._which(vals)
        if np.any(which < 0):
            bad = np.flatnonzero(which.reshape(-1) < 0)[0]
            point = ", ".join(f"{p}={vals[p].reshape(-1)[bad]:g}" for p in self.params)
            raise OfrfError(f"({point}) is outside the fitted space ({box_text(self.domain)})")
        out: Any = None
        for i, o in enumerate(self.pieces):
            sel = which == i
            if not np.any(sel):
                continue
            r = getattr(o, method)(**{p: vals[p][sel] for p in self.params})
            if out is None:
                out = ({k: np.zeros(which.shape, dtype=complex) for k in r} if isinstance(r, dict)
                       else np.zeros(which.shape, dtype=complex))
            if isinstance(r, dict):
                for k, v in r.items():
                    out[k][sel] = v
            else:
                out[sel] = r
        return out

    def __call__(self, **values: Any) -> np.ndarray:
        """Complex ``F`` at parameter values (arrays broadcast); NaN where not validated."""
        return self._dispatch("__call__", values)

    def validated(self, **values: Any) -> np.ndarray:
        """Whether the piece a value falls in is validated there (see :attr:`OFRF.support`).

        Parameters
        ----------
        **values
            Parameter name → value (scalars or arrays, broadcast together).
        """
        return self._dispatch("validated", values).real.astype(bool)

    def gradient(self, **values: Any) -> dict[str, np.ndarray]:
        """``∂F/∂θ_i`` of the piece containing each point.

        Parameters
        ----------
        **values
            Parameter name → value (scalars or arrays, broadcast together); omitted parameters take
            their ``defaults``. Every point must lie inside one piece's box.

        Returns
        -------
        dict of str to numpy.ndarray
            Parameter name → complex derivative, with the broadcast shape of ``values``.
        """
        return self._dispatch("gradient", values)

    def to_table(self, *, digits: int = 8) -> str:
        """Markdown table of every piece's terms, with its box.

        Parameters
        ----------
        digits
            Significant digits of the coefficients.
        """
        parts = []
        for i, o in enumerate(self.pieces):
            parts.append(f"piece {i}: {box_text(o.domain)} — held-out max error {o.validation.max_rel_error:.3g}")
            parts.append(o.to_table(digits=digits))
        return "\n\n".join(parts)

    def to_latex(self, *, digits: int = 6) -> str:
        """One LaTeX line per piece, with its box.

        Parameters
        ----------
        digits
            Significant digits of the coefficients.
        """
        return "\n".join(f"{o.to_latex(digits=digits)} \\quad ({box_text(o.domain)})" for o in self.pieces)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description; :meth:`from_dict` reads it back."""
        return {"source": "fit", "kind": "piecewise", "pieces": [o.to_dict() for o in self.pieces]}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> PiecewiseOFRF:
        """Inverse of :meth:`to_dict`.

        Parameters
        ----------
        data
            A mapping as written by :meth:`to_dict`: ``"pieces"``, a list of
            :meth:`OFRF.to_dict <ofrf.surrogate.OFRF.to_dict>` descriptions.
        """
        try:
            return cls([OFRF.from_dict(p) for p in data["pieces"]])
        except (KeyError, TypeError) as exc:
            raise OfrfError(f"not a piecewise OFRF description: {exc}") from None

    def __repr__(self) -> str:
        return (f"PiecewiseOFRF(output={self.output!r}, harmonic={self.harmonic}, params={list(self.params)}, "
                f"pieces={len(self.pieces)}, status={self.status.value})")


# ---------------------------------------------------------------------------
def plot_ofrf(ofrf: Surrogate, param: str | None = None, *, span: tuple[float, float] | None = None,
              points: int = 201, ax: Any = None, label: str | None = None) -> Any:
    """Amplitude of a surrogate along one parameter, the others at their defaults.

    Parameters
    ----------
    ofrf
        An :class:`OFRF` or :class:`PiecewiseOFRF`.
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
    from .report.notebook import figure_axes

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


def ofrf_to_xarray(ofrf: Surrogate) -> Any:
    """The terms of an OFRF (or of every piece of a piecewise one) as an :class:`xarray.Dataset`.

    Dimension ``term`` (and ``param``): ``coefficient`` (complex), ``order`` (−1 when unknown), ``piece``
    (−1 for a single polynomial), ``exponent`` ``(term, param)`` and ``monomial`` (text).

    Parameters
    ----------
    ofrf
        An :class:`OFRF` or :class:`PiecewiseOFRF`.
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


def ofrf_repr_html(ofrf: Surrogate) -> str:
    """Notebook view of an OFRF: status and the first terms.

    Parameters
    ----------
    ofrf
        An :class:`OFRF` or :class:`PiecewiseOFRF`.

    Returns
    -------
    str
        An HTML fragment (see :func:`~ofrf.report.notebook.repr_html`).
    """
    from .report.notebook import repr_html

    polys = list(getattr(ofrf, "pieces", [ofrf]))
    rows = [{"piece": i if len(polys) > 1 else "", "order": t.order, "monomial": t.text(ofrf.params),
             "coefficient": complex(t.coefficient)} for i, o in enumerate(polys) for t in o.terms]
    note = f"{ofrf.status.value}: {ofrf.message}"
    return repr_html(f"OFRF ({ofrf.source}) of {ofrf.output}, harmonic {ofrf.harmonic}", rows, note=note)
