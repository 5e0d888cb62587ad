"""Constrained design on an OFRF surrogate, verified by the solvers.

``optimize(system, excitation, space)`` minimises the amplitude of one output
harmonic over a box of parameters:

1. a surrogate — the numerical OFRF fitted over the box (or one given);
2. global search on the surrogate (Sobol starts, vectorised), then local
   descent from the best starts: the thesis's steepest descent with a
   backtracking line search (``method="steepest"``), or scipy's L-BFGS-B /
   SLSQP (with user constraints ``g(θ) ≥ 0``);
3. verification of the surrogate optimum by harmonic balance (with Floquet
   stability) and by the time domain; unstable candidates are rejected and the
   next-best local optimum is tried;
4. when surrogate and solver disagree beyond ``tol``, a local surrogate is
   fitted on a shrunken box around the optimum and the search repeats — the
   result says how often;
5. a check against the best stable point the solver saw while fitting: the
   verified optimum must not be worse than a point already computed.

The surrogate is anything with the :class:`~ofrf.surrogate.Surrogate`
interface. The steps are separate functions: ``_search`` (multi-start on the
surrogate), ``_verify`` (the solver's judgement of the candidates, with the
boundary search), ``_surrogate_search`` (the two, with local refits),
``_refine`` (the design points re-judged and the solver's compass search) and
``_confirm`` (the time-domain check and the result).

The solver runs on the compiled kernels throughout, and batches of more than
a thousand points or so (the fit's draws, the band checks) are solved in the
chunks of :func:`~ofrf.solve.steady_state_chunked`: with ``compute`` naming a
``dask.distributed`` cluster the chunks run on its workers, and the result is
the same bit for bit as in this process.

Examples
--------
>>> from ofrf.model import quarter_car_1dof
>>> from ofrf.excitation import BaseSine
>>> qc = quarter_car_1dof()
>>> res = optimize(qc, BaseSine(0.05, 7.6), {"b": (0.0, 4000.0)}, starts=8, seed=0)
>>> str(res.status), res.x["b"] > 3000
('converged', True)
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .._arrays import as_int
from ..compute import Compute, cluster, run_tasks
from ..errors import OfrfError
from ..ofrf_fit import fit_ofrf
from ..ofrf_fit.doe import check_space, design_points
from ..solve import kernel_tier
from ..status import Status
from ..surrogate import Surrogate, box_text

if TYPE_CHECKING:  # pragma: no cover
    from ..excitation.signals import Excitation
    from ..model.system import PolynomialSystem

__all__ = ["DesignResult", "optimize", "optimize_conditions", "steepest_descent"]

Constraint = Callable[..., Any]

# the surrogate objective where the surrogate gives NaN (not validated): far above any real amplitude
_PLATEAU = 1e300


@dataclass(frozen=True, kw_only=True)
class DesignResult:
    """A verified optimum.

    Attributes
    ----------
    x
        Parameter → optimal value.
    surrogate_amplitude
        Objective (harmonic amplitude, unit of the output) predicted by the
        surrogate at ``x``.
    hb_amplitude, time_amplitude
        The same point recomputed by harmonic balance and by the time domain.
    disagreement
        ``|surrogate - HB| / HB``; ``solver_disagreement``: ``|time - HB| / HB``.
    stability
        HB status at ``x`` (``converged`` = stable periodic orbit,
        ``unstable``, …); ``max_multiplier`` the largest Floquet multiplier
        modulus.
    margins
        Constraint name → value of ``g(x)`` (≥ 0 satisfied), and the distance
        to each bound (``"<p> lower"``/``"<p> upper"``).
    best_sampled
        The best stable point the solver computed while fitting, with its HB
        amplitude (the optimum is never worse than it).
    refinements
        Local surrogate refits done because of a surrogate/solver gap.
    status, message
        ``converged`` when verified within ``tol`` and stable; else
        ``failed``/``unstable`` with the reason.
    history
        One line per step.
    surrogate
        The (last) surrogate used.
    """

    x: dict[str, float]
    surrogate_amplitude: float
    hb_amplitude: float
    time_amplitude: float
    disagreement: float
    solver_disagreement: float
    stability: Status
    max_multiplier: float
    margins: dict[str, float]
    best_sampled: dict[str, float]
    refinements: int
    status: Status
    message: str
    history: tuple[str, ...] = ()
    surrogate: Any = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (without the surrogate)."""
        return {
            "x": self.x, "surrogate_amplitude": self.surrogate_amplitude, "hb_amplitude": self.hb_amplitude,
            "time_amplitude": self.time_amplitude, "disagreement": self.disagreement,
            "solver_disagreement": self.solver_disagreement, "stability": str(self.stability.value),
            "max_multiplier": self.max_multiplier, "margins": self.margins, "best_sampled": self.best_sampled,
            "refinements": self.refinements, "status": str(self.status.value), "message": self.message,
            "history": list(self.history),
        }

    def to_xarray(self) -> Any:
        """The optimum as an :class:`xarray.Dataset`: ``x`` and ``best_sampled`` over ``param``, ``margin`` over
        ``constraint``; amplitudes, multiplier, status and message as attributes."""
        import xarray as xr

        names = list(self.x)
        data: dict[str, Any] = {"x": ("param", np.array([self.x[p] for p in names], dtype=float)),
                                "best_sampled": ("param", np.array([self.best_sampled.get(p, np.nan)
                                                                    for p in names], dtype=float))}
        if self.margins:
            data["margin"] = ("constraint", np.array(list(self.margins.values()), dtype=float))
        coords: dict[str, Any] = {"param": names}
        if self.margins:
            coords["constraint"] = list(self.margins)
        attrs = {k: v for k, v in self.to_dict().items()
                 if isinstance(v, str | float | int) and not isinstance(v, bool)}
        return xr.Dataset(data, coords=coords, attrs=attrs)

    def plot(self, *, points: int = 101, ax: Any = None) -> Any:
        """The surrogate objective through the optimum along each design variable (unit-scaled over its bound),
        with the optimum's harmonic-balance value marked.

        Parameters
        ----------
        points
            Samples per variable.
        ax
            Matplotlib axes (default: a new figure).

        Returns
        -------
        matplotlib.axes.Axes
        """
        from ..report.notebook import figure_axes

        if self.surrogate is None:
            raise OfrfError("this design result carries no surrogate to plot (read back from JSON?)")
        _, ax = figure_axes(ax)
        dom = getattr(self.surrogate, "domain", None) or {}
        t = np.linspace(0.0, 1.0, int(points))
        for p, v in self.x.items():
            lo, hi = dom.get(p, (min(0.0, 2 * v), max(0.0, 2 * v) or 1.0))
            vals = {q: (lo + t * (hi - lo) if q == p else np.full_like(t, self.x[q])) for q in self.x}
            for q in self.surrogate.params:
                vals.setdefault(q, np.full_like(t, self.surrogate.defaults[q]))
            ax.plot(t, self.surrogate.amplitude(**vals), lw=1.4, label=f"{p} ∈ [{lo:.4g}, {hi:.4g}]")
            ax.plot([(v - lo) / (hi - lo) if hi > lo else 0.5], [self.hb_amplitude], "k*", ms=9)
        ax.set_xlabel("design variable, scaled to its bounds")
        ax.set_ylabel(f"{self.surrogate.output} amplitude (surrogate; ★ HB at the optimum)")
        ax.set_title(f"{self.status.value}: {self.message}"[:110], fontsize=8)
        ax.legend(fontsize=8)
        return ax

    def _repr_html_(self) -> str:
        from ..report.notebook import repr_html

        rows = [{**{k: float(v) for k, v in self.x.items()}, "HB": self.hb_amplitude,
                 "time domain": self.time_amplitude, "surrogate": self.surrogate_amplitude,
                 "max |μ|": self.max_multiplier, "status": self.status.value}]
        return repr_html("DesignResult", rows, note=self.message)



def steepest_descent(fun: Callable[[np.ndarray], float], grad: Callable[[np.ndarray], np.ndarray], x0: np.ndarray,
                     lo: np.ndarray, hi: np.ndarray, *, max_iter: int = 200, tol: float = 1e-10) -> np.ndarray:
    """Projected steepest descent with a backtracking (Armijo) line search on a box.

    Parameters
    ----------
    fun, grad
        Objective and its gradient (in the box's unit-scaled coordinates).
    x0
        Start, shape ``(P,)``.
    lo, hi
        Bounds.
    max_iter, tol
        Iteration limit; stop when a step changes ``fun`` by less than ``tol``
        relative.

    Returns
    -------
    numpy.ndarray
        The final point.
    """
    x = np.clip(np.asarray(x0, dtype=float), lo, hi)
    f = fun(x)
    step = 0.1 * float(np.max(hi - lo))
    for _ in range(max_iter):
        g = grad(x)
        gn = float(np.linalg.norm(g))
        if gn == 0 or not np.isfinite(gn):
            break
        d = -g / gn
        t = step
        while t > 1e-12 * float(np.max(hi - lo)):
            xn = np.clip(x + t * d, lo, hi)
            fn = fun(xn)
            if fn <= f - 1e-4 * gn * float(np.linalg.norm(xn - x)):
                break
            t *= 0.5
        else:
            break
        if abs(f - fn) <= tol * max(abs(f), 1e-300):
            x, f = xn, fn
            break
        x, f = xn, fn
        step = min(2 * t, float(np.max(hi - lo)))
    return x


def _amplitude_and_grad(surrogate: Surrogate, names: Sequence[str],
                        harmonic: int) -> tuple[Callable[[np.ndarray], float], Callable[[np.ndarray], np.ndarray]]:
    k = 1.0 if harmonic == 0 else 2.0

    # where a fitted surrogate is not validated it gives NaN: a plateau far above any value there
    def fun(x: np.ndarray) -> float:
        v = float(k * abs(surrogate(**dict(zip(names, x)))))
        return v if np.isfinite(v) else _PLATEAU

    def grad(x: np.ndarray) -> np.ndarray:
        vals = dict(zip(names, x))
        F = complex(surrogate(**vals))
        g = surrogate.gradient(**vals)
        mag = abs(F)
        if mag == 0 or not np.isfinite(mag):
            return np.zeros(len(names))
        return np.array([k * (np.conj(F) * complex(g[p])).real / mag for p in names])

    return fun, grad


def _local(method: str, fun: Callable[[np.ndarray], float], grad: Callable[[np.ndarray], np.ndarray],
           x0: np.ndarray, lo: np.ndarray, hi: np.ndarray, constraints: Sequence[Constraint],
           names: Sequence[str]) -> np.ndarray:
    """One local descent on the surrogate from ``x0`` (steepest descent, L-BFGS-B, or SLSQP with constraints)."""
    if method == "steepest":
        return steepest_descent(fun, grad, x0, lo, hi)
    from scipy.optimize import minimize

    bounds = list(zip(lo, hi))
    if constraints:
        cons = [{"type": "ineq", "fun": (lambda x, c=c: float(c(**dict(zip(names, x)))))} for c in constraints]
        r = minimize(fun, x0, jac=grad, bounds=bounds, constraints=cons, method="SLSQP",
                     options={"maxiter": 200, "ftol": 1e-12})
    else:
        r = minimize(fun, x0, jac=grad, bounds=bounds, method="L-BFGS-B", options={"maxiter": 500})
    return np.clip(r.x, lo, hi)


# --- the design problem -----------------------------------------------------------------------------------
# a constraint value down to this (negative) counts as satisfied: rounding at an active constraint
_FEASIBLE_SLACK = 1e-12
# the surrogate's best points the solver computed while fitting that join the candidates of a search
_SAMPLED_CANDIDATES = 8
# solver points verified per batch while walking down them, best first, for an admissible start
_WALK_BATCH = 32
# the design points re-judged on the response that are checked over the band per batch, best first
_BAND_BATCH = 8
# each local refit shrinks the box's half-width around the optimum by this factor (half, a quarter, …)
_REFIT_SHRINK = 0.25
# the time domain confirms harmonic balance at the optimum when they differ by at most this, relatively
_SOLVER_AGREEMENT = 1e-4
# time-domain settings of the confirmation: Newton tolerance on the period map and RK4 steps per period
_TIME_TOL = 1e-10
_TIME_STEPS = 256
# amplitudes below this count as zero in relative differences
_TINY = 1e-300


class _Bounds:
    """The ``lo`` and ``hi`` arrays of a ``box`` over ``names`` (for the classes below)."""

    box: Any
    names: Any

    @property
    def lo(self) -> np.ndarray:
        """Lower bounds, ``(P,)``."""
        return np.array([self.box[p][0] for p in self.names])

    @property
    def hi(self) -> np.ndarray:
        """Upper bounds, ``(P,)``."""
        return np.array([self.box[p][1] for p in self.names])


@dataclass(kw_only=True)
class _Problem(_Bounds):
    """A checked design problem and the solver's judgement of candidate designs.

    Every row :meth:`verify` judges (with the band) is recorded in ``seen`` (``(X, amplitude, admissible)``):
    the solver search and the best sampled point start from them.
    """

    system: Any
    excitation: Any
    names: tuple[str, ...]
    output: str
    harmonic: int
    box: dict[str, tuple[float, float]]
    constraints: dict[str, Constraint]
    method: str
    starts: int
    local_starts: int
    tol: float
    max_refinements: int
    stability_margin: float
    band: np.ndarray | None
    response: str
    seed: int
    fit_options: dict[str, Any]
    seen: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=list)

    @property
    def k(self) -> float:
        """Amplitude per ``|F|``: 2 for a harmonic, 1 for the mean."""
        return 1.0 if self.harmonic == 0 else 2.0

    def feasible(self, x: np.ndarray) -> bool:
        """Whether every constraint ``g(x) ≥ 0`` holds at ``x``."""
        return all(float(c(**dict(zip(self.names, x)))) >= -_FEASIBLE_SLACK for c in self.constraints.values())

    def band_ok(self, X: np.ndarray) -> np.ndarray:
        """Each row has a converged, stable periodic response at every band frequency (swept upwards)."""
        from ..solve import steady_state_chunked

        if self.band is None:
            return np.ones(len(X), dtype=bool)
        nb = self.band.size
        vals = {p: np.repeat(X[:, i], nb) for i, p in enumerate(self.names)}
        chain = np.ones(len(X) * nb, dtype=bool)
        chain[::nb] = False
        freq = np.tile(self.band, len(X))
        r = steady_state_chunked(self.system, self.excitation.with_fields(frequency=freq), values=vals,
                                 method="hb", chain=chain, group=nb, outputs=[self.output])
        good = r.status == Status.CONVERGED
        if self.response != "hb" and not good.all():
            # where HB's own orbit is not a stable one, look for a stable orbit there (the resolver's starts)
            bad = np.flatnonzero(~good)
            again = steady_state_chunked(self.system, self.excitation.with_fields(frequency=freq[bad]),
                                         values={p: v[bad] for p, v in vals.items()}, method="hb",
                                         outputs=[self.output], response="stable")
            good[bad] = again.status == Status.CONVERGED
        return np.all(good.reshape(len(X), nb), axis=1)

    def verify(self, X: np.ndarray, band: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray, Any]:
        """The response at rows of X: amplitude, admissible (stable with margin, and over the band), max |μ|.

        With ``band`` False the band is not checked and the rows are not recorded as verified.
        """
        from ..solve import steady_state_chunked

        res = steady_state_chunked(self.system, self.excitation,
                                   values={p: X[:, i] for i, p in enumerate(self.names)}, method="hb",
                                   outputs=[self.output], response=self.response, objective=self.output)
        amp = res.amplitude(self.output, self.harmonic) if self.harmonic else np.abs(res.mean(self.output))
        mu = np.abs(res.floquet_multipliers).max(axis=1) if res.floquet_multipliers is not None else np.zeros(len(X))
        ok = (res.status == Status.CONVERGED) & (mu <= 1.0 - self.stability_margin)
        ok &= np.array([self.feasible(x) for x in X], dtype=bool)
        if not band:
            return np.asarray(amp, dtype=float), ok, mu, res
        if self.band is not None and np.any(ok):
            ok[ok] = self.band_ok(X[ok])
        self.seen.append((np.array(X, dtype=float), np.asarray(amp, dtype=float), ok.copy()))
        return np.asarray(amp, dtype=float), ok, mu, res

    def surrogate_amp(self, sur: Surrogate, x: np.ndarray) -> float:
        """The surrogate's amplitude at ``x`` (NaN outside its domain)."""
        try:
            return float(self.k * abs(sur(**dict(zip(self.names, x)))))
        except OfrfError:
            return float("nan")

    def fit(self, box: Mapping[str, tuple[float, float]], **options: Any) -> Surrogate:
        """A fitted surrogate of the objective over ``box`` (:func:`~ofrf.ofrf_fit.fit_ofrf`)."""
        return fit_ofrf(self.system, self.excitation, box, output=self.output, harmonic=self.harmonic,
                        **{**self.fit_options, **options})


@dataclass
class _Best:
    """The best admissible design verified so far (``x`` None: none yet)."""

    x: np.ndarray | None = None
    amp: float = np.inf
    mu: float = np.nan

    def offer(self, x: np.ndarray, amp: float, mu: float) -> None:
        """Keep ``x`` when its amplitude is lower."""
        if amp < self.amp:
            self.x, self.amp, self.mu = x, float(amp), float(mu)


def _problem(system: PolynomialSystem, excitation: Excitation, space: Mapping[str, tuple[float, float]], *,
             output: str | None, harmonic: int, method: str, constraints: Mapping[str, Constraint] | None,
             stability_margin: float, band: Sequence[float] | np.ndarray | None, starts: int, local_starts: int,
             tol: float, max_refinements: int, seed: int, fit_options: Mapping[str, Any] | None,
             response: str) -> _Problem:
    """The checked arguments of :func:`optimize`."""
    from ..solve.resolve import RESPONSES

    box = check_space(space)
    system.check_parameter_names(box)
    output = system.output(output).name
    if method not in ("lbfgs", "steepest"):
        raise OfrfError(f"method must be 'lbfgs' or 'steepest', got {method!r}")
    if method == "steepest" and constraints:
        raise OfrfError("method='steepest' handles bounds only; use method='lbfgs' (SLSQP) with constraints")
    cons = dict(constraints or {})
    for name, c in cons.items():
        if not callable(c):
            raise OfrfError(f"constraint {name}: expected a callable g(**params) >= 0")
    starts = as_int(starts, "starts", minimum=1)
    if not (isinstance(tol, (int, float)) and 0 < tol < 1):
        raise OfrfError(f"tol must be in (0, 1), got {tol!r}")
    if not (isinstance(stability_margin, (int, float)) and 0 <= stability_margin < 1):
        raise OfrfError(f"stability_margin must be in [0, 1), got {stability_margin!r}")
    if response not in RESPONSES:
        raise OfrfError(f"response must be one of {', '.join(RESPONSES)}, got {response!r}")
    band_w = None
    if band is not None:
        from ..excitation.signals import Sine

        if not isinstance(excitation, Sine):
            raise OfrfError("band: needs a single-tone excitation (Sine or BaseSine)")
        band_w = np.sort(np.asarray(band, dtype=float).reshape(-1))
        if band_w.size < 1 or not np.all(np.isfinite(band_w)) or np.any(band_w <= 0):
            raise OfrfError("band: expected positive, finite frequencies")
    return _Problem(system=system, excitation=excitation, names=tuple(box), output=output,
                    harmonic=harmonic, box=box, constraints=cons, method=method, starts=starts,
                    local_starts=local_starts, tol=tol, max_refinements=max_refinements,
                    stability_margin=stability_margin, band=band_w, response=response, seed=seed,
                    fit_options={"tol": 0.01, "seed": seed, **dict(fit_options or {})})


# --- search: multi-start on the surrogate -------------------------------------------------------------------
def _search(prob: _Problem, box: Mapping[str, tuple[float, float]], sur: Surrogate, sampled: np.ndarray,
            refinements: int) -> np.ndarray:
    """Candidate designs in ``box``: local optima of the surrogate from its best Sobol starts, and the best
    stable points the solver computed there; only feasible ones, rows of ``(C, P)``."""
    names = prob.names
    clo = np.array([box[p][0] for p in names])
    chi = np.array([box[p][1] for p in names])
    fun, grad = _amplitude_and_grad(sur, names, prob.harmonic)
    pts = design_points(box, prob.starts, kind="sobol", seed=prob.seed + refinements)
    X = np.stack([pts[p] for p in names], axis=1)
    vals = prob.k * np.abs(sur(**{p: X[:, i] for i, p in enumerate(names)}))
    cands = [_local(prob.method, fun, grad, X[i], clo, chi, list(prob.constraints.values()), names)
             for i in np.argsort(vals)[: max(1, prob.local_starts)]]
    cands = [x for x in cands if prob.feasible(x)]
    # the best stable points the solver computed so far join the candidates
    if sampled.shape[0]:
        inside = np.all((sampled[:, :-1].real >= clo) & (sampled[:, :-1].real <= chi), axis=1)
        sp = sampled[inside]
        for j in np.argsort(prob.k * np.abs(sp[:, -1]))[:_SAMPLED_CANDIDATES]:
            if prob.feasible(sp[j, :-1].real):
                cands.append(sp[j, :-1].real)
    if not cands:
        raise OfrfError("no candidate satisfies the constraints")
    return np.array(cands)


# --- verify: the solver's judgement of the candidates --------------------------------------------------------
def _walk_sampled(prob: _Problem, sampled: np.ndarray) -> tuple[int, np.ndarray, tuple] | None:
    """The first batch of the solver's own points (best first) holding an admissible one: its rank, rows and
    :meth:`_Problem.verify` output; ``None`` when there is none."""
    order_s = np.argsort(prob.k * np.abs(sampled[:, -1]))
    for start in range(0, order_s.size, _WALK_BATCH):
        S = sampled[order_s[start:start + _WALK_BATCH], :-1].real
        S = S[[prob.feasible(x) for x in S]]
        if not S.shape[0]:
            continue
        checked = prob.verify(S)
        if np.any(checked[1]):
            return start, S, checked
    return None


def _verify(prob: _Problem, C: np.ndarray, sur: Surrogate, sampled: np.ndarray, best: _Best,
            history: list[str]) -> None:
    """Judge the candidates by the solver and keep the best admissible one in ``best``; when the surrogate's
    favourite is inadmissible but better, search the admissible boundary towards it."""
    names = prob.names
    fun, _ = _amplitude_and_grad(sur, names, prob.harmonic)
    amp, ok, mu, _ = prob.verify(C)
    sur_vals = np.array([fun(x) for x in C])
    n_bad = int(np.sum(~ok))
    if n_bad:
        history.append(f"{n_bad} of {len(C)} candidates rejected by HB (unstable, |μ| > "
                       f"{1 - prob.stability_margin:g}" + (", or no stable response over the band)"
                                                           if prob.band is not None else ")"))
    if not np.any(ok) and best.x is None and sampled.shape[0]:
        # walk down the solver's own points, best first, until one is admissible
        found = _walk_sampled(prob, sampled)
        if found is not None:
            start, S, (a_s, ok_s, mu_s, _) = found
            C = np.concatenate([C, S])
            amp, ok, mu = np.concatenate([amp, a_s]), np.concatenate([ok, ok_s]), np.concatenate([mu, mu_s])
            sur_vals = np.concatenate([sur_vals, [fun(x) for x in S]])
            history.append(f"admissible start found among the solver's points (rank {start + 1}…)")
    if np.any(ok):
        i = int(np.flatnonzero(ok)[np.argmin(amp[ok])])
        best.offer(C[i], amp[i], mu[i])
    # the surrogate's favourite is inadmissible but better: the optimum is on the admissible boundary
    j = int(np.argmin(sur_vals))
    if not ok[j] and best.x is not None and sur_vals[j] < best.amp:
        xb, ab, mb = _boundary_search(prob.verify, best.x, C[j])
        history.append(f"surrogate optimum {_fmt(names, C[j])} is inadmissible (|μ| = {mu[j]:.3g}); "
                       f"boundary search from {_fmt(names, best.x)} → {_fmt(names, xb)}, HB {ab:.6g}")
        best.offer(xb, ab, mb)
    if best.x is None:
        raise OfrfError("no admissible (stable, feasible) point found in the box")


def _local_box(prob: _Problem, x: np.ndarray, refinements: int) -> dict[str, tuple[float, float]]:
    """The box of the ``refinements``-th local refit: shrunken around ``x``, inside the design box."""
    half = 0.5 * _REFIT_SHRINK**refinements * (prob.hi - prob.lo)
    return {p: (max(prob.box[p][0], float(x[i] - half[i])), min(prob.box[p][1], float(x[i] + half[i])))
            for i, p in enumerate(prob.names)}


def _surrogate_search(prob: _Problem, sur: Surrogate, best: _Best,
                      history: list[str]) -> tuple[Surrogate, int, float]:
    """Search and verify on the surrogate, refitting it locally while it disagrees with the solver beyond
    ``tol``. Returns the last surrogate, the number of refits and the final surrogate/solver gap."""
    sampled = _sampled_points(sur, prob.names)
    cur_box, cur_sur, refinements = prob.box, sur, 0
    while True:
        C = _search(prob, cur_box, cur_sur, sampled, refinements)
        _verify(prob, C, cur_sur, sampled, best, history)
        s_amp = prob.surrogate_amp(cur_sur, best.x)
        gap = abs(s_amp - best.amp) / max(best.amp, _TINY) if np.isfinite(s_amp) else np.inf
        history.append(f"best admissible {_fmt(prob.names, best.x)}: HB {best.amp:.6g}, surrogate {s_amp:.6g} "
                       f"(gap {gap:.2g}), max |μ| {best.mu:.3g}")
        if gap <= prob.tol or refinements >= prob.max_refinements or getattr(cur_sur, "source", "fit") != "fit":
            return cur_sur, refinements, gap
        refinements += 1
        new_box = _local_box(prob, best.x, refinements)
        try:
            local = prob.fit(new_box, tol=min(prob.fit_options["tol"], prob.tol))
        except OfrfError as exc:
            history.append(f"gap {gap:.2g} > {prob.tol:g}: no local surrogate on [{box_text(new_box)}] ({exc})")
            return cur_sur, refinements, gap
        cur_box, cur_sur = new_box, local
        history.append(f"gap {gap:.2g} > {prob.tol:g}: local surrogate on [{box_text(cur_box)}] ({local.message})")
        sampled = np.concatenate([sampled, _sampled_points(local, prob.names)])


# --- refine: the solver's own search ----------------------------------------------------------------------------
def _refine(prob: _Problem, last: Surrogate, first: Surrogate, best: _Best, history: list[str]) -> dict[str, float]:
    """Judge every design point the surrogates were fitted on, then polish the best by a compass search on the
    solver; returns the best verified point (``best_sampled``)."""
    doe = _design_rows(last, first, prob.names)
    if doe.shape[0]:
        # the objective at every design point first; the band (the costly part) best first, only for points
        # that would improve on the best so far, until one passes
        amp_d, ok_d, _, _ = prob.verify(doe, band=False)
        order = np.flatnonzero(ok_d)[np.argsort(amp_d[ok_d])]
        order = order[amp_d[order] < best.amp]
        for c in range(0, order.size, _BAND_BATCH):
            rows = order[c:c + _BAND_BATCH]
            good = prob.band_ok(doe[rows])
            prob.seen.append((doe[rows], amp_d[rows], good))
            if good.any():
                break
    best.x, best.amp, best.mu, note = _solver_polish(prob.verify, prob.seen, prob.lo, prob.hi, best.x, best.amp,
                                                     best.mu)
    if note:
        history.append(note)
    X_all = np.concatenate([v[0] for v in prob.seen])
    a_all = np.concatenate([v[1] for v in prob.seen])
    ok_all = np.concatenate([v[2] for v in prob.seen])
    if not np.any(ok_all):
        return {}
    j = int(np.flatnonzero(ok_all)[np.argmin(a_all[ok_all])])
    return {**dict(zip(prob.names, X_all[j].tolist())), "hb_amplitude": float(a_all[j])}


def _confirm(prob: _Problem, best: _Best, sur: Surrogate, gap: float, refinements: int,
             best_sampled: dict[str, float], history: list[str]) -> DesignResult:
    """The optimum recomputed by HB and by the time domain (from the chosen orbit), with its margins."""
    from ..solve import steady_state

    names, xi, output, harmonic = prob.names, best.x, prob.output, prob.harmonic
    res = prob.verify(xi[None, :])[3]
    # the time domain: from the chosen orbit for a stable response (it must stay there), else from rest
    start = res.dof_harmonics if prob.response in ("stable", "worst-stable") else None
    td = steady_state(prob.system, prob.excitation, values={p: np.array([v]) for p, v in zip(names, xi)},
                      method="time", tol=_TIME_TOL, steps_per_period=_TIME_STEPS, initial=start, outputs=[output])
    td_amp = float(td.amplitude(output, harmonic)[0]) if harmonic else float(abs(td.mean(output)[0]))
    solver_gap = abs(td_amp - best.amp) / max(best.amp, _TINY)
    margins = {name: float(c(**dict(zip(names, xi)))) for name, c in prob.constraints.items()}
    margins["stability (1 - max |μ|)"] = 1.0 - best.mu
    if prob.band is not None:
        margins["band checked (frequencies)"] = float(prob.band.size)
    lo, hi = prob.lo, prob.hi
    for i, p in enumerate(names):
        margins[f"{p} lower"] = float(xi[i] - lo[i])
        margins[f"{p} upper"] = float(hi[i] - xi[i])
    s_amp = prob.surrogate_amp(sur, xi)
    if td.status[0] is not Status.CONVERGED or solver_gap > _SOLVER_AGREEMENT:
        status = Status.FAILED
        where = "from the chosen orbit" if start is not None else "from rest"
        msg = (f"time domain {where} does not confirm HB at the optimum (time {td_amp:.6g} vs HB {best.amp:.6g}, "
               f"status {td.status[0].value}): coexisting orbits or a slow transient")
    elif gap > prob.tol:
        status = Status.CONVERGED
        msg = (f"verified by HB {best.amp:.6g} and time domain {td_amp:.6g}; the surrogate is off by {gap:.2g} "
               f"(> {prob.tol:g}) there after {refinements} local refits — the solver values are the answer")
    else:
        status = Status.CONVERGED
        msg = (f"verified: HB {best.amp:.6g}, time domain {td_amp:.6g} (differ {solver_gap:.1g}), surrogate gap "
               f"{gap:.1g}; stable (max |μ| = {best.mu:.3g})")
    return DesignResult(x=dict(zip(names, (float(v) for v in xi))), surrogate_amplitude=s_amp,
                        hb_amplitude=best.amp, time_amplitude=td_amp, disagreement=float(gap),
                        solver_disagreement=float(solver_gap), stability=res.status[0], max_multiplier=best.mu,
                        margins=margins, best_sampled=best_sampled, refinements=refinements, status=status,
                        message=msg, history=tuple(history), surrogate=sur)


def optimize(
    system: PolynomialSystem,
    excitation: Excitation,
    space: Mapping[str, tuple[float, float]],
    *,
    output: str | None = None,
    harmonic: int = 1,
    surrogate: Surrogate | None = None,
    method: str = "lbfgs",
    constraints: Mapping[str, Constraint] | None = None,
    stability_margin: float = 0.05,
    band: Sequence[float] | np.ndarray | None = None,
    starts: int = 32,
    local_starts: int = 4,
    tol: float = 1e-3,
    max_refinements: int = 3,
    seed: int = 0,
    fit_options: Mapping[str, Any] | None = None,
    response: str = "worst-stable",
    compute: Compute | None = None,
) -> DesignResult:
    """Minimise the amplitude of an output harmonic over a box, verified by HB and the time domain.

    The objective of a design is evaluated on the periodic response named by
    ``response`` (default: the worst of its stable orbits), so a design is
    infeasible only where no stable periodic response exists or a constraint
    fails. After the surrogate-guided search, every design point the solver
    has seen is re-evaluated on that response and a compass search on the
    solver itself polishes the best one: the result is never worse than a
    point the solver verified.

    Parameters
    ----------
    system
        The model.
    excitation
        One excitation point.
    space
        Parameter → ``(lo, hi)`` bounds.
    output
        Output (default: the first).
    harmonic
        Harmonic whose amplitude is minimised (1 = fundamental, 0 = mean).
    surrogate
        An OFRF (analytic or fitted) of that output harmonic to use; default:
        fit one over ``space`` (``fit_options`` passed to
        :func:`~ofrf.ofrf_fit.fit_ofrf`).
    method
        Local optimiser: ``"lbfgs"`` (scipy L-BFGS-B; SLSQP when there are
        constraints) or ``"steepest"`` (steepest descent with line search).
    constraints
        Name → callable ``g(**params) ≥ 0`` (e.g. a realisability margin).
    stability_margin
        Admissible designs have Floquet multipliers ``|μ| ≤ 1 - margin`` (a
        design on the stability boundary is not robust, and the time domain
        settles on it only very slowly).
    band
        Frequencies (rad/s, or Ω) at which an admissible design must also have
        a converged, stable periodic response (HB swept upwards by
        continuation): the design is then checked across the input range,
        not only where it is optimised (a softening spring that cannot carry
        the quasi-static load fails at low frequency).
    starts
        Sobol starts of the global search on the surrogate.
    local_starts
        How many of the best starts are refined locally.
    tol
        Relative surrogate/solver agreement required at the optimum.
    max_refinements
        Local refits allowed when the surrogate and the solver disagree.
    seed
        Seed of the designs.
    fit_options
        Options for the surrogate fit (default held-out tolerance 1 %: the
        surrogate guides the search; the optimum's value comes from the
        solvers, and local refits close any gap larger than ``tol``).
    response
        Which periodic response a design is judged on (see
        :func:`~ofrf.solve.steady_state`): ``"worst-stable"`` (default),
        ``"stable"``, ``"from-rest"`` or ``"hb"`` (harmonic balance's own
        orbit, as the thesis does).
    compute
        Where the large batches run (:class:`~ofrf.compute.Compute`; default this process): the fit's
        draws and the band checks are solved in chunks on the cluster's workers. The result is the same.

    Returns
    -------
    DesignResult
    """
    prob = _problem(system, excitation, space, output=output, harmonic=harmonic, method=method,
                    constraints=constraints, stability_margin=stability_margin, band=band, starts=starts,
                    local_starts=local_starts, tol=tol, max_refinements=max_refinements, seed=seed,
                    fit_options=fit_options, response=response)
    history: list[str] = []
    with cluster(compute), kernel_tier("compiled"):
        sur = surrogate
        if sur is None:
            sur = prob.fit(prob.box)
            history.append(f"surrogate over the box: {sur.message}")
        best = _Best()
        cur_sur, refinements, gap = _surrogate_search(prob, sur, best, history)  # search + verify (+ local refits)
        best_sampled = _refine(prob, cur_sur, sur, best, history)  # the solver's own search
        return _confirm(prob, best, cur_sur, gap, refinements, best_sampled, history)


def _boundary_search(verify: Callable, good: np.ndarray, bad: np.ndarray, rounds: int = 3,
                     n: int = 33) -> tuple[np.ndarray, float, float]:
    """Best admissible point on the segment from an admissible point towards an inadmissible one."""
    x0, x1 = np.asarray(good, dtype=float), np.asarray(bad, dtype=float)
    amp0, _, mu0, _ = verify(x0[None, :])
    best = (x0, float(amp0[0]), float(mu0[0]))
    for _ in range(rounds):
        T = np.linspace(0.0, 1.0, n)
        X = x0 + T[:, None] * (x1 - x0)
        amp, ok, mu, _ = verify(X)
        if not np.any(ok):
            break
        i = int(np.flatnonzero(ok)[np.argmin(amp[ok])])
        if amp[i] < best[1]:
            best = (X[i], float(amp[i]), float(mu[i]))
        x0, x1 = X[i], X[min(i + 1, n - 1)]
        if np.allclose(x0, x1):
            break
    return best


def _design_rows(last: Any, first: Any, names: Sequence[str]) -> np.ndarray:
    """The design points (any status) the two surrogates were fitted on, as rows of parameter values."""
    rows = []
    for sur in {id(last): last, id(first): first}.values():
        samples = getattr(sur, "samples", None)
        if samples is not None and list(samples["params"]) == list(names):
            rows.append(np.asarray(samples["values"], dtype=float).reshape(-1, len(names)))
    return np.unique(np.concatenate(rows), axis=0) if rows else np.zeros((0, len(names)))


def _solver_polish(verify: Callable, seen: list, lo: np.ndarray, hi: np.ndarray, best_x: np.ndarray | None,
                   best_amp: float, best_mu: float) -> tuple[np.ndarray, float, float, str]:
    """Compass search on the solver's objective from the best admissible point verified so far.

    Each round evaluates the ``2d`` neighbours at the current step (in one batch), moves to the best
    admissible improvement or halves the step, down to 1e-4 of the box. Returns the best point, its
    amplitude and largest multiplier, and a history line ('' when nothing changed).
    """
    X = np.concatenate([v[0] for v in seen])
    a = np.concatenate([v[1] for v in seen])
    ok = np.concatenate([v[2] for v in seen])
    if not np.any(ok):
        return best_x, best_amp, best_mu, ""
    j = int(np.flatnonzero(ok)[np.argmin(a[ok])])
    start_amp = best_amp
    x, fx = X[j].copy(), float(a[j])
    mu_x = best_mu
    if best_x is not None and best_amp <= fx:
        x, fx = np.array(best_x, dtype=float), best_amp
    width = hi - lo
    d = x.size
    step = 0.125
    evaluations = 0
    while step >= 1e-4 and evaluations < 400:
        cand = np.repeat(x[None, :], 2 * d, axis=0)
        for i in range(d):
            cand[2 * i, i] += step * width[i]
            cand[2 * i + 1, i] -= step * width[i]
        cand = np.clip(cand, lo, hi)
        keep = np.any(cand != x, axis=1)
        cand = cand[keep]
        if cand.shape[0] == 0:
            break
        amp, good, mu, _ = verify(cand)
        evaluations += cand.shape[0]
        if np.any(good) and np.min(amp[good]) < fx:
            i = int(np.flatnonzero(good)[np.argmin(amp[good])])
            x, fx, mu_x = cand[i], float(amp[i]), float(mu[i])
        else:
            step *= 0.5
    if best_x is not None and fx >= best_amp:
        return best_x, best_amp, best_mu, ""
    if not np.isfinite(mu_x):
        mu_x = float(verify(x[None, :])[2][0])
    return x, fx, mu_x, (f"solver search (the response judged directly, {evaluations} evaluations): "
                         f"{fx:.6g} at ({', '.join(f'{v:.6g}' for v in x)}) against {start_amp:.6g} from the "
                         "surrogate search")


def _sampled_points(sur: Any, names: Sequence[str]) -> np.ndarray:
    """Stable solver points a fitted surrogate saw, as rows ``(θ…, F)``."""
    samples = getattr(sur, "samples", None)
    if samples is None or list(samples["params"]) != list(names):
        return np.zeros((0, len(names) + 1), dtype=complex)
    ok = samples["status"] == Status.CONVERGED
    return np.concatenate([samples["values"][ok].astype(complex), samples["F"][ok, None]], axis=1)


def _fmt(names: Sequence[str], x: np.ndarray) -> str:
    return "(" + ", ".join(f"{p}={v:.6g}" for p, v in zip(names, x)) + ")"




# --- several excitations, directly with the solver --------------------------------------------------------
# finite-difference step of the gradient, relative to each parameter's range
_FD_STEP = 1e-6
# steepest descent stops when a step changes the objective by less than this, relatively
_DESCENT_TOL = 1e-9


@dataclass(frozen=True, kw_only=True)
class _Conditions(_Bounds):
    """The objective over several single-tone conditions (sorted by frequency, then amplitude)."""

    system: Any
    names: tuple[str, ...]
    output: str
    harmonic: int
    base: Any  # the first condition: its type, convention and input
    amps: np.ndarray  # (C,) input amplitudes
    freqs: np.ndarray  # (C,) frequencies
    weights: np.ndarray  # (C,)
    combine: str
    axis: str
    normalise: bool
    response: str
    box: dict[str, tuple[float, float]]

    @property
    def size(self) -> int:
        """Number of conditions ``C``."""
        return int(self.amps.size)

    def evaluate(self, X: np.ndarray, method: str = "hb", initial: Any = None) -> tuple[np.ndarray, np.ndarray,
                                                                                        np.ndarray, Any]:
        """Objective ``(n,)``, admissible ``(n,)``, per-condition ratio ``(n, C)`` and the solution, at rows of X."""
        from ..solve import steady_state_chunked

        n, C = X.shape[0], self.size
        vals = {p: np.repeat(X[:, i], C) for i, p in enumerate(self.names)}
        chain = np.ones(n * C, dtype=bool)
        chain[::C] = False
        exc = self.base.with_fields(amplitude=np.tile(self.amps, n), frequency=np.tile(self.freqs, n))
        opts = {"chain": chain, "response": self.response, "objective": self.output} if method == "hb" else {
            "tol": _TIME_TOL, "steps_per_period": _TIME_STEPS, "initial": initial}
        r = steady_state_chunked(self.system, exc, values=vals, method=method, outputs=[self.output], group=C, **opts)
        a = (r.amplitude(self.output, self.harmonic) if self.harmonic else np.abs(r.mean(self.output))).reshape(n, C)
        ratio = a / self.amps if self.normalise else a
        w = self.weights
        if self.combine == "max":
            J = np.max(w * ratio, axis=1)
        elif self.combine == "weighted":
            J = np.sum(w * ratio, axis=1)
        else:
            x = self.freqs if self.axis == "linear" else np.log10(self.freqs)
            J = np.sum(0.5 * (ratio[:, 1:] + ratio[:, :-1]) * np.diff(x), axis=1)
        ok = np.all(r.status.reshape(n, C) == Status.CONVERGED, axis=1)
        return J, ok, ratio, r

    def fun(self, x: np.ndarray) -> float:
        """Objective at ``x`` (``inf`` where inadmissible)."""
        J, ok, _, _ = self.evaluate(x[None, :])
        return float(J[0]) if ok[0] else float("inf")

    def grad(self, x: np.ndarray) -> np.ndarray:
        """Forward-difference gradient at ``x`` (backward at an upper bound); zero where a step is inadmissible."""
        h = _FD_STEP * (self.hi - self.lo)
        X = np.repeat(x[None, :], len(self.names) + 1, axis=0)
        for i in range(len(self.names)):
            step = h[i] if x[i] + h[i] <= self.hi[i] else -h[i]
            X[i + 1, i] += step
        J, ok, _, _ = self.evaluate(X)
        if not np.all(ok):
            return np.zeros(len(self.names))
        steps = np.diag(X[1:] - X[0])
        return (J[1:] - J[0]) / steps


def _conditions(system: PolynomialSystem, conditions: Sequence[Excitation], space: Mapping[str, tuple[float, float]],
                *, combine: str, weights: Sequence[float] | None, axis: str, output: str | None, harmonic: int,
                normalise: bool, response: str) -> _Conditions:
    """The checked arguments of :func:`optimize_conditions`."""
    from ..excitation.signals import Sine
    from ..solve.resolve import RESPONSES

    box = check_space(space)
    system.check_parameter_names(box)
    names = tuple(box)
    output = system.output(output).name
    conds = list(conditions)
    if not conds or not all(isinstance(c, Sine) and c.size == 1 for c in conds):
        raise OfrfError("conditions: expected one or more single-tone excitations with scalar fields")
    if len({(type(c), getattr(c, "convention", None), c.input) for c in conds}) != 1:
        raise OfrfError("conditions: all must be of the same kind (type, convention, input)")
    if combine not in ("max", "weighted", "area"):
        raise OfrfError(f"combine must be 'max', 'weighted' or 'area', got {combine!r}")
    if axis not in ("linear", "log"):
        raise OfrfError(f"axis must be 'linear' or 'log', got {axis!r}")
    if response not in RESPONSES:
        raise OfrfError(f"response must be one of {', '.join(RESPONSES)}, got {response!r}")
    amps = np.array([float(np.asarray(c.amplitude).reshape(-1)[0]) for c in conds])
    freqs = np.array([float(np.asarray(c.frequency).reshape(-1)[0]) for c in conds])
    if np.any(amps <= 0):
        raise OfrfError("conditions: amplitudes must be positive")
    order = np.lexsort((amps, freqs))
    amps, freqs = amps[order], freqs[order]
    w = np.ones(len(conds)) if weights is None else np.asarray(weights, dtype=float).reshape(-1)[order]
    if w.size != len(conds) or np.any(w < 0):
        raise OfrfError(f"weights: expected {len(conds)} non-negative numbers")
    if combine == "area" and len(conds) < 2:
        raise OfrfError("combine='area' needs at least two frequencies")
    return _Conditions(system=system, names=names, output=output, harmonic=harmonic, base=conds[0], amps=amps,
                       freqs=freqs, weights=w, combine=combine, axis=axis, normalise=normalise, response=response,
                       box=box)


def _conditions_result(obj: _Conditions, best_x: np.ndarray, history: list[str]) -> DesignResult:
    """The optimum over the conditions recomputed by HB and verified by the time domain."""
    names, lo, hi, C = obj.names, obj.lo, obj.hi, obj.size
    Jh, okh, ratio_h, rh = obj.evaluate(best_x[None, :])
    # the time domain: from the chosen orbits for a stable response (each must stay there), else from rest
    Jt, okt, ratio_t, rt = obj.evaluate(best_x[None, :], method="time",
                                        initial=rh.dof_harmonics if obj.response in ("stable", "worst-stable")
                                        else None)
    gap = abs(float(Jt[0]) - float(Jh[0])) / max(float(Jh[0]), _TINY)
    mu = np.abs(rh.floquet_multipliers).max() if rh.floquet_multipliers is not None else float("nan")
    margins = {f"condition {obj.freqs[c]:g} rad/s, amplitude {obj.amps[c]:g}": float(ratio_h[0, c]) for c in range(C)}
    margins["stability (1 - max |μ| over the conditions)"] = 1.0 - float(mu)
    for i, p in enumerate(names):
        margins[f"{p} lower"] = float(best_x[i] - lo[i])
        margins[f"{p} upper"] = float(hi[i] - best_x[i])
    if not okt[0] or gap > _SOLVER_AGREEMENT:
        status = Status.FAILED
        msg = (f"time domain does not confirm HB at the optimum (objective {float(Jt[0]):.6g} vs {float(Jh[0]):.6g}; "
               "a condition settles on another orbit or slowly)")
    else:
        status = Status.CONVERGED
        msg = (f"verified: objective ({obj.combine}) HB {float(Jh[0]):.6g}, time domain {float(Jt[0]):.6g} "
               f"(differ {gap:.1g}); stable under all {C} conditions (max |μ| = {mu:.3g})")
    return DesignResult(x=dict(zip(names, (float(v) for v in best_x))), surrogate_amplitude=float("nan"),
                        hb_amplitude=float(Jh[0]), time_amplitude=float(Jt[0]), disagreement=float("nan"),
                        solver_disagreement=gap, stability=Status.CONVERGED if okh[0] else Status.UNSTABLE,
                        max_multiplier=float(mu), margins=margins, best_sampled={}, refinements=0, status=status,
                        message=msg, history=tuple(history), surrogate=None)


def optimize_conditions(
    system: PolynomialSystem,
    conditions: Sequence[Excitation],
    space: Mapping[str, tuple[float, float]],
    *,
    combine: str = "max",
    weights: Sequence[float] | None = None,
    axis: str = "log",
    output: str | None = None,
    harmonic: int = 1,
    normalise: bool = True,
    starts: int = 32,
    local_starts: int = 3,
    max_iter: int = 100,
    seed: int = 0,
    response: str = "worst-stable",
    compute: Compute | None = None,
) -> DesignResult:
    """Minimise an objective over several excitations (a band, a set of amplitudes) directly with the solver.

    The objective at parameters ``θ`` combines the output harmonic's
    amplitude ``A_c(θ)`` under each condition ``c`` (divided by the input
    amplitude when ``normalise``: the transmissibility):

    * ``"max"``: worst case ``max_c w_c A_c``;
    * ``"weighted"``: ``Σ_c w_c A_c``;
    * ``"area"``: area under ``A_c`` against frequency (``axis="log"``: log10
      frequency) — the conditions then form a band.

    Every evaluation is a batched harmonic balance over all conditions
    (continuation along the frequencies), gradients are batched finite
    differences, the search is Sobol multistart plus projected steepest
    descent; a point is admissible only when every condition has a stable
    periodic response (all Floquet multipliers inside the unit circle; a
    margin on ``|μ|`` would not be comparable across frequencies, since
    ``|μ| = e^{σT}`` grows towards 1 as the period ``T`` shrinks). The optimum
    is verified by the time domain at every condition.

    Parameters
    ----------
    system
        The model.
    conditions
        Single-tone excitations (:class:`~ofrf.excitation.Sine` or
        :class:`~ofrf.excitation.BaseSine`, scalar fields), at least one.
    space
        Parameter → ``(lo, hi)``.
    combine, weights, axis
        The objective (see above); weights default to 1.
    output, harmonic
        Output and harmonic (default: first output, fundamental).
    normalise
        Divide each amplitude by its input amplitude.
    starts, local_starts, max_iter, seed
        Search settings.
    response
        Which periodic response each condition is judged on (see
        :func:`~ofrf.solve.steady_state`): ``"worst-stable"`` (default: the
        worst of the stable orbits found), ``"stable"``, ``"from-rest"`` or
        ``"hb"`` (harmonic balance's own orbit).
    compute
        Where the work runs (:class:`~ofrf.compute.Compute`; default this
        process): on a ``dask.distributed`` cluster the local descents run
        on its workers side by side, and a large batch of starts in chunks.
        The result is the same.

    Returns
    -------
    DesignResult
        ``hb_amplitude`` and ``time_amplitude`` hold the objective by each
        solver; ``margins`` include the objective's per-condition values.
    """
    obj = _conditions(system, conditions, space, combine=combine, weights=weights, axis=axis, output=output,
                      harmonic=harmonic, normalise=normalise, response=response)
    pts = design_points(obj.box, starts, kind="sobol", seed=seed)
    X = np.stack([pts[p] for p in obj.names], axis=1)
    with cluster(compute) as client, kernel_tier("compiled"):
        J, ok, _, _ = obj.evaluate(X)
        history = [f"{ok.sum()} of {len(X)} starts admissible over {obj.size} conditions"]
        if not np.any(ok):
            raise OfrfError(f"no admissible start: no Sobol start has a stable response under all {obj.size} "
                            "conditions")
        chosen = np.flatnonzero(ok)[np.argsort(J[ok])][:local_starts]
        ends: dict[int, tuple[np.ndarray, float]] = {}
        run_tasks(_descend, [(obj, X[i], max_iter) for i in chosen], client=client, on_result=ends.__setitem__)
        best_x, best_J = None, np.inf
        for k, i in enumerate(chosen):  # (in the order of the starts, wherever they finished first)
            xi, fi = ends[k]
            history.append(f"start {_fmt(obj.names, X[i])} ({J[i]:.6g}) → {_fmt(obj.names, xi)} ({fi:.6g})")
            if fi < best_J:
                best_x, best_J = xi, fi
        assert best_x is not None
        return _conditions_result(obj, best_x, history)


def _descend(obj: _Conditions, x0: np.ndarray, max_iter: int) -> tuple[np.ndarray, float]:
    """One local descent of :func:`optimize_conditions` from ``x0``: its end and objective (here or on a
    worker, on the compiled kernels)."""
    with kernel_tier("compiled"):
        xi = steepest_descent(obj.fun, obj.grad, x0, obj.lo, obj.hi, max_iter=max_iter, tol=_DESCENT_TOL)
        return xi, obj.fun(xi)
