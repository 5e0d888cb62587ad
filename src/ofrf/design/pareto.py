"""Multi-objective suspension design over ride metrics: a Pareto front searched on surrogates, verified by rides.

The OFRF idea carried over to any scalar ride metric: a metric of the design variables (damper and spring
coefficients of the model) is smooth over a box, so a low-degree polynomial fitted to batched rides
describes it explicitly (:func:`fit_metric`). :func:`pareto` then

1. drives the car over every road case (a :class:`~ofrf.vehicle.RideCase`: road and speed) for a space-filling
   sample of designs, all rides in one compiled batch (:func:`~ofrf.vehicle.simulate_rides`);
2. fits each objective (a metric, its worst or mean value over the cases) and each limited metric as a
   polynomial of the design variables, the degree chosen on held-out rides;
3. searches the surrogates with NSGA-II (pymoo) under the metric limits and the parameter constraints
   (damper realisability margins ``g(**values) ≥ 0``);
4. re-simulates a spread of the surrogate front, and reports as the front the verified designs (search and
   sample alike) that meet every limit and constraint and that no other verified design dominates; a sample
   of them is checked against scipy's DOP853 rides.

A reported point's objectives are the verified rides' values, each with its error (the rides'
:meth:`~ofrf.vehicle.RideResult.metric_errors`), never the surrogate's prediction, which is kept beside it.
A design whose ride has not settled (``not-settled``) or failed takes part in nothing: its values are NaN.

Examples
--------
>>> import numpy as np
>>> F = np.array([[1.0, 4.0], [2.0, 2.0], [3.0, 3.0], [np.nan, 0.0]])
>>> non_dominated(F).tolist()
[True, True, False, False]
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from ..errors import ModelError, OfrfError
from ..ofrf_fit.basis import total_degree_basis
from ..ofrf_fit.doe import check_space, design_points
from ..status import Status

__all__ = ["Objective", "MetricFit", "fit_metric", "non_dominated", "ParetoPoint", "ParetoResult", "pareto",
           "ride_metric_names"]

#: how an objective combines a metric over the road cases
AGGREGATES = ("max", "mean")


@dataclass(frozen=True)
class Objective:
    """A metric to make small, over the road cases: its worst (``max``) or mean value.

    Parameters
    ----------
    metric
        A name of :meth:`~ofrf.vehicle.RideResult.metrics` (``"body_acceleration_Wk_rms"``).
    over
        ``"max"`` or ``"mean"`` over the cases.
    """

    metric: str
    over: Literal["max", "mean"] = "max"

    def __post_init__(self) -> None:
        if self.over not in AGGREGATES:
            raise ModelError(f"objective {self.metric}: over must be max or mean, got {self.over!r}")

    @property
    def label(self) -> str:
        """``"<over> <metric>"``."""
        return f"{self.over} {self.metric}"


def non_dominated(F: Any) -> np.ndarray:
    """Which rows of ``F`` (``(N, k)``, all objectives minimised) no other row dominates; rows with NaN are
    never on the front.

    Parameters
    ----------
    F
        Objective values.

    Returns
    -------
    numpy.ndarray
        ``(N,)`` booleans.
    """
    F = np.asarray(F, dtype=float)
    ok = np.all(np.isfinite(F), axis=1)
    out = ok.copy()
    for i in np.flatnonzero(ok):
        others = F[ok]
        dominated = np.all(others <= F[i], axis=1) & np.any(others < F[i], axis=1)
        out[i] = not dominated.any()
    return out


@dataclass(frozen=True, kw_only=True)
class MetricFit:
    """A scalar metric as an explicit polynomial of the design variables (in coordinates scaled to [−1, 1]
    over the box).

    Attributes
    ----------
    name
        The metric (or objective label).
    params
        Design variables.
    box
        Variable → ``(lo, hi)``: where the fit holds.
    exponents
        ``(k, P)`` monomial exponents of the scaled variables; ``coefficients`` ``(k,)``.
    degree
        Total degree (chosen on held-out points).
    validation_error
        RMS error over the held-out points relative to their RMS value.
    """

    name: str
    params: tuple[str, ...]
    box: dict[str, tuple[float, float]]
    exponents: np.ndarray = field(repr=False)
    coefficients: np.ndarray = field(repr=False)
    degree: int
    validation_error: float

    def evaluate(self, X: Any) -> np.ndarray:
        """Values at the rows of ``X``, ``(N,)``.

        Parameters
        ----------
        X
            ``(N, P)`` design points, the variables in :attr:`params` order.
        """
        return _monomials(_scaled(np.atleast_2d(np.asarray(X, dtype=float)), self.box, self.params),
                          self.exponents) @ self.coefficients

    def __call__(self, **values: Any) -> np.ndarray:
        """Values at ``variable=value`` (arrays broadcast).

        Parameters
        ----------
        **values
            Every design variable's value or values.
        """
        missing = [p for p in self.params if p not in values]
        if missing:
            raise ModelError(f"{self.name}: missing value of {', '.join(missing)}")
        cols = np.broadcast_arrays(*[np.asarray(values[p], dtype=float) for p in self.params])
        return self.evaluate(np.stack([c.reshape(-1) for c in cols], axis=1)).reshape(cols[0].shape)


def _scaled(X: np.ndarray, box: Mapping[str, tuple[float, float]], params: Sequence[str]) -> np.ndarray:
    lo = np.array([box[p][0] for p in params])
    hi = np.array([box[p][1] for p in params])
    return (2 * X - (lo + hi)) / (hi - lo)


def _monomials(U: np.ndarray, E: np.ndarray) -> np.ndarray:
    return np.prod(U[:, None, :] ** E[None, :, :], axis=2)


def fit_metric(X: Any, y: Any, params: Sequence[str], box: Mapping[str, tuple[float, float]], *, name: str = "metric",
               max_degree: int = 3, holdout: float = 0.25, seed: int = 0) -> MetricFit:
    """Least-squares polynomial of total degree ≤ ``max_degree`` through ``(X, y)``, the degree chosen by the
    error on a held-out part of the points (then refitted on all).

    Parameters
    ----------
    X
        ``(N, P)`` design points (columns in ``params`` order); rows with a NaN value of ``y`` are left out.
    y
        ``(N,)`` metric values.
    params, box
        Variable names and their box.
    name
        For messages.
    max_degree
        Highest degree tried (a degree is tried only with at least twice as many training points as terms).
    holdout
        Fraction of the points held out to choose the degree.
    seed
        Seed of the held-out split.

    Returns
    -------
    MetricFit

    Examples
    --------
    >>> X = np.random.default_rng(0).uniform(0, 2, (40, 2))
    >>> fit = fit_metric(X, 1 + X[:, 0] * X[:, 1] ** 2, ["a", "b"], {"a": (0, 2), "b": (0, 2)})
    >>> fit.degree, round(float(fit(a=1.5, b=0.5)), 10), fit.validation_error < 1e-12
    (3, 1.375, True)
    """
    X = np.atleast_2d(np.asarray(X, dtype=float))
    y = np.asarray(y, dtype=float).reshape(-1)
    keep = np.isfinite(y) & np.all(np.isfinite(X), axis=1)
    X, y = X[keep], y[keep]
    if y.size < 4:
        raise OfrfError(f"{name}: only {y.size} valid design points to fit (need at least 4)")
    U = _scaled(X, box, params)
    order = np.random.default_rng(seed).permutation(y.size)
    test = order[: max(1, int(round(holdout * y.size)))]
    train = order[test.size:]
    best: tuple[float, int, np.ndarray] | None = None
    for degree in range(1, max_degree + 1):
        E = total_degree_basis(list(params), degree).exponents()
        if train.size < 2 * E.shape[0]:
            break
        c = np.linalg.lstsq(_monomials(U[train], E), y[train], rcond=None)[0]
        err = _relative_rms(_monomials(U[test], E) @ c, y[test])
        if best is None or err < best[0] * (1 - 1e-9):
            best = (err, degree, E)
    if best is None:
        raise OfrfError(f"{name}: {train.size} training points are too few for a linear fit in {len(params)} variables")
    err, degree, E = best
    c = np.linalg.lstsq(_monomials(U, E), y, rcond=None)[0]
    return MetricFit(name=name, params=tuple(params), box=dict(box), exponents=E, coefficients=c, degree=degree,
                     validation_error=float(err))


def _relative_rms(pred: np.ndarray, y: np.ndarray) -> float:
    scale = math.sqrt(float(np.mean(y**2)))
    return math.sqrt(float(np.mean((pred - y) ** 2))) / scale if scale > 0 else math.sqrt(float(np.mean(pred**2)))


@dataclass(frozen=True, kw_only=True)
class ParetoPoint:
    """A verified design.

    Attributes
    ----------
    values
        Design variable → value.
    objectives
        Objective label → the verified rides' value; ``errors`` the same → its relative error.
    predicted
        Objective label → the surrogate's value there (NaN for a design that was not searched for).
    limits
        Limited metric → its verified value (worst over the cases).
    margins
        Parameter constraint → ``g(values)`` (≥ 0 satisfied).
    feasible
        Every limit and constraint met, every ride settled.
    integration_error
        Largest relative difference of an objective's metric from scipy's DOP853 rides (``None``: not checked).
    origin
        ``"sample"`` (the fitting sample), ``"search"`` (the surrogate front) or ``"reference"``.
    status, message
        ``converged`` when every ride settled; else the worst ride status and its message.
    """

    values: dict[str, float]
    objectives: dict[str, float]
    errors: dict[str, float]
    predicted: dict[str, float]
    limits: dict[str, float]
    margins: dict[str, float]
    feasible: bool
    origin: str
    status: Status
    message: str
    integration_error: float | None = None

    def row(self) -> dict[str, Any]:
        """A flat table row."""
        out: dict[str, Any] = {**self.values, **self.objectives}
        out.update({f"{k} error": v for k, v in self.errors.items()})
        out.update({f"{k} (surrogate)": v for k, v in self.predicted.items()})
        out.update(self.limits)
        out.update({"feasible": self.feasible, "origin": self.origin, "status": self.status.value})
        if self.integration_error is not None:
            out["DOP853 difference"] = self.integration_error
        return out


@dataclass(frozen=True, kw_only=True)
class ParetoResult:
    """A verified Pareto front.

    Attributes
    ----------
    params, objectives
        Design variables and objective labels.
    front
        The verified non-dominated feasible designs, by the first objective.
    verified
        Every design simulated (samples, search points, the front among them).
    references
        Named designs placed beside the front (e.g. the linear baseline), each with ``dominated`` in its
        message when a front point beats it in every objective.
    fits
        Objective label or limited metric → its :class:`MetricFit`.
    status, message
        ``converged`` with a front, ``failed`` without one (no verified design meets the limits).
    history
        One line per stage.
    """

    params: tuple[str, ...]
    objectives: tuple[str, ...]
    front: tuple[ParetoPoint, ...]
    verified: tuple[ParetoPoint, ...]
    references: dict[str, ParetoPoint]
    fits: dict[str, MetricFit]
    status: Status
    message: str
    history: tuple[str, ...] = ()

    def rows(self) -> list[dict[str, Any]]:
        """The front as table rows."""
        return [p.row() for p in self.front]

    def _repr_html_(self) -> str:
        from ..report.notebook import repr_html

        return repr_html("ParetoResult", self.rows(), note=self.message)

    def plot(self, path: Any = None, *, x: int = 0, y: int = 1) -> Any:
        """The verified designs and the front in the plane of two objectives, the references marked.

        Parameters
        ----------
        path
            Write the figure here (PNG, and SVG beside it); else return the matplotlib figure.
        x, y
            Indices of the objectives on the axes.
        """
        from matplotlib.figure import Figure

        fig = Figure(figsize=(6.4, 4.4))  # (no pyplot: the caller's backend is left alone)
        ax = fig.subplots()
        kx, ky = self.objectives[x], self.objectives[y]
        pts = [p for p in self.verified if p.feasible]
        ax.plot([p.objectives[kx] for p in pts], [p.objectives[ky] for p in pts], "o", ms=3, color="0.7",
                label="verified designs")
        ax.plot([p.objectives[kx] for p in self.front], [p.objectives[ky] for p in self.front], "o-", ms=5,
                label="Pareto front (verified)")
        for name, p in self.references.items():
            ax.plot([p.objectives[kx]], [p.objectives[ky]], "s", ms=7, label=name)
        ax.set_xlabel(kx)
        ax.set_ylabel(ky)
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
        if path is None:
            return fig
        from pathlib import Path

        p = Path(path)
        fig.savefig(p.with_suffix(".png"), dpi=110, bbox_inches="tight")
        fig.savefig(p.with_suffix(".svg"), bbox_inches="tight")
        return [p.with_suffix(".png"), p.with_suffix(".svg")]


@dataclass(kw_only=True)
class _Problem:
    """Everything :func:`pareto` needs to simulate and judge a design."""

    system: Any
    box: dict[str, tuple[float, float]]
    objectives: list[Objective]
    cases: list[Any]
    limits: dict[str, float]
    constraints: dict[str, Callable[..., float]]
    ride: dict[str, Any]

    @property
    def params(self) -> list[str]:
        return list(self.box)


def _objectives(objectives: Any) -> list[Objective]:
    out = [o if isinstance(o, Objective) else Objective(str(o)) for o in (objectives or [])]
    if len(out) < 2:
        raise ModelError(f"objectives: expected at least 2 (a front needs two), got {len(out)}")
    if len({o.label for o in out}) != len(out):
        raise ModelError("objectives: an objective is given twice")
    return out


def ride_metric_names(system: Any, case: Any, *, fs: float = 200.0, contact: str = "unilateral",
                      weighting: str = "Wk", bump_stop: float = 0.08) -> list[str]:
    """The names of the ride metrics of ``system`` (:meth:`~ofrf.vehicle.RideResult.metrics`), from a probe
    ride of 0.05 s on ``case``'s road.

    Parameters
    ----------
    system
        A vehicle model.
    case
        A :class:`~ofrf.vehicle.RideCase`.
    fs, contact, weighting, bump_stop
        As for the rides.
    """
    from ..vehicle.ride import simulate_rides

    probe = simulate_rides(system, [case], duration=0.05, window=(0.0, 0.05), fs=fs, contact=contact)[0]
    return list(probe.metrics(weighting=weighting, bump_stop=bump_stop))


def _check_metric_names(prob: _Problem) -> None:
    """Every metric named exists."""
    r = prob.ride
    known = ride_metric_names(prob.system, prob.cases[0], fs=r["fs"], contact=r["contact"], weighting=r["weighting"],
                              bump_stop=r["bump_stop"])
    for what, names in (("objective", [o.metric for o in prob.objectives]), ("limits", list(prob.limits))):
        for n in names:
            if n not in known:
                close = [k for k in known if n.split("_")[0] in k][:6]
                raise ModelError(f"{what} {n!r}: no such ride metric (for example: {', '.join(close or known[:6])})")


def _simulate(prob: _Problem, X: np.ndarray, origin: str, predicted: np.ndarray | None = None,
              fixed: Sequence[Mapping[str, float]] | None = None) -> list[ParetoPoint]:
    """Ride every design (rows of ``X``; ``fixed``: further parameter values per row) over every case in one
    batch and judge it."""
    from ..vehicle.ride import RideCase, simulate_rides

    names = prob.params
    base = prob.system.parameter_values
    extra = list(fixed) if fixed is not None else [{}] * X.shape[0]
    rides = [RideCase(c.road, c.speed, {**base, **extra[i], **dict(zip(names, map(float, x)))}, c.duration)
             for i, x in enumerate(X) for c in prob.cases]
    results = simulate_rides(prob.system, rides, duration=prob.ride["duration"], fs=prob.ride["fs"],
                             contact=prob.ride["contact"], compute=prob.ride["compute"])
    k = len(prob.cases)
    return [_judge(prob, X[i], results[i * k:(i + 1) * k], origin,
                   None if predicted is None else predicted[i], extra[i]) for i in range(X.shape[0])]


def _judge(prob: _Problem, x: np.ndarray, rides: list[Any], origin: str, predicted: np.ndarray | None,
           fixed: Mapping[str, float]) -> ParetoPoint:
    """A design's objectives (with errors), limits, margins and feasibility from its rides."""
    w, stop = prob.ride["weighting"], prob.ride["bump_stop"]
    values = {**{k: float(v) for k, v in fixed.items()}, **{p: float(v) for p, v in zip(prob.params, x)}}
    bad = [r for r in rides if r.status is not Status.CONVERGED]
    if bad:
        m = [{} for _ in rides]
        e = [{} for _ in rides]
    else:
        m = [r.metrics(weighting=w, bump_stop=stop) for r in rides]
        e = [r.metric_errors(weighting=w, bump_stop=stop) for r in rides]
    objectives, errors = {}, {}
    for o in prob.objectives:
        objectives[o.label], errors[o.label] = _aggregate(o.metric, o.over, m, e)
    limits = {n: _aggregate(n, "max", m, e)[0] for n in prob.limits}
    margins = {label: float(g(**{**prob.system.parameter_values, **values})) for label, g in prob.constraints.items()}
    feasible = (not bad and all(limits[n] <= v for n, v in prob.limits.items())
                and all(g >= 0 for g in margins.values()))
    status = Status.CONVERGED if not bad else bad[0].status
    message = "every ride settled" if not bad else f"a ride did not settle or failed: {bad[0].message}"
    pred = ({o.label: float(v) for o, v in zip(prob.objectives, predicted)} if predicted is not None
            else {o.label: math.nan for o in prob.objectives})
    return ParetoPoint(values=values, objectives=objectives, errors=errors, predicted=pred, limits=limits,
                       margins=margins, feasible=bool(feasible), origin=origin, status=status, message=message)


def _aggregate(metric: str, over: str, m: list[dict[str, float]], e: list[dict[str, float]]) -> tuple[float, float]:
    """A metric's worst or mean value over the cases and its relative error (an event's NaN error is 0: its
    metrics carry no statistical error)."""
    if not m or not m[0]:
        return math.nan, math.nan
    v = np.array([mi[metric] for mi in m])
    err = np.nan_to_num(np.array([ei[metric] for ei in e]), nan=0.0) * np.abs(v)
    if over == "max":
        i = int(np.argmax(v))
        value, abs_err = float(v[i]), float(err[i])
    else:
        value, abs_err = float(v.mean()), float(err.mean())
    return value, (abs_err / abs(value) if value != 0 else 0.0)


def _fits(prob: _Problem, pts: list[ParetoPoint], seed: int, max_degree: int) -> dict[str, MetricFit]:
    """A surrogate of every objective and limited metric from the sampled designs."""
    X = np.array([[p.values[n] for n in prob.params] for p in pts])
    fits = {}
    for o in prob.objectives:
        fits[o.label] = fit_metric(X, [p.objectives[o.label] for p in pts], prob.params, prob.box, name=o.label,
                                   max_degree=max_degree, seed=seed)
    for n in prob.limits:
        fits[n] = fit_metric(X, [p.limits[n] for p in pts], prob.params, prob.box, name=n, max_degree=max_degree,
                             seed=seed)
    return fits


def _search(prob: _Problem, fits: dict[str, MetricFit], *, population: int, generations: int,
            seed: int) -> tuple[np.ndarray, np.ndarray]:
    """NSGA-II (pymoo) on the surrogates: the non-dominated designs of its last population and their predicted
    objectives."""
    try:
        from pymoo.algorithms.moo.nsga2 import NSGA2
        from pymoo.core.problem import Problem
        from pymoo.optimize import minimize
    except ImportError:  # pragma: no cover - a dependency
        raise OfrfError("pareto: the multi-objective search needs pymoo (pip install pymoo)") from None

    lo = np.array([prob.box[p][0] for p in prob.params])
    hi = np.array([prob.box[p][1] for p in prob.params])
    labels = [o.label for o in prob.objectives]
    base = prob.system.parameter_values
    n_con = len(prob.limits) + len(prob.constraints)

    class _Surrogates(Problem):
        def __init__(self) -> None:
            super().__init__(n_var=lo.size, n_obj=len(labels), n_ieq_constr=n_con, xl=lo, xu=hi)

        def _evaluate(self, x: np.ndarray, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
            out["F"] = np.column_stack([fits[k].evaluate(x) for k in labels])
            if n_con:
                g = [fits[n].evaluate(x) - v for n, v in prob.limits.items()]
                g += [np.array([-float(c(**{**base, **dict(zip(prob.params, row))})) for row in x])
                      for c in prob.constraints.values()]
                out["G"] = np.column_stack(g)

    res = minimize(_Surrogates(), NSGA2(pop_size=population), ("n_gen", generations), seed=seed, verbose=False)
    if res.X is None:
        return np.empty((0, lo.size)), np.empty((0, len(labels)))
    X = np.atleast_2d(res.X)
    return X, np.column_stack([fits[k].evaluate(X) for k in labels])


def _spread(F: np.ndarray, count: int) -> np.ndarray:
    """Indices of ``count`` points spread along a front: evenly in the first objective's order."""
    order = np.argsort(F[:, 0], kind="stable")
    if order.size <= count:
        return order
    return order[np.unique(np.round(np.linspace(0, order.size - 1, count)).astype(int))]


def _with_dop853(prob: _Problem, p: ParetoPoint) -> ParetoPoint:
    """``p`` with the largest relative difference of its objectives' metrics from DOP853 rides."""
    from dataclasses import replace

    from ..vehicle.ride import simulate_ride

    w, stop = prob.ride["weighting"], prob.ride["bump_stop"]
    worst = 0.0
    values = {**prob.system.parameter_values, **p.values}
    for c in prob.cases:
        kw = dict(duration=prob.ride["duration"] if c.duration is None else c.duration, fs=prob.ride["fs"],
                  contact=prob.ride["contact"], values=values)
        a = simulate_ride(prob.system, c.road, c.speed, **kw).metrics(weighting=w, bump_stop=stop)
        b = simulate_ride(prob.system, c.road, c.speed, method="dop853", rtol=1e-9, atol=1e-11,
                          **kw).metrics(weighting=w, bump_stop=stop)
        for o in prob.objectives:
            worst = max(worst, abs(a[o.metric] - b[o.metric]) / max(abs(b[o.metric]), 1e-300))
    return replace(p, integration_error=worst)


def pareto(system: Any, space: Mapping[str, tuple[float, float]], objectives: Sequence[Any], cases: Sequence[Any], *,
           limits: Mapping[str, float] | None = None, constraints: Mapping[str, Callable[..., float]] | None = None,
           references: Mapping[str, Mapping[str, float]] | None = None, samples: int = 48, verify: int = 12,
           check: int = 1, duration: float | str = "auto", fs: float = 200.0,
           contact: Literal["unilateral", "bilateral"] = "unilateral", weighting: str = "Wk", bump_stop: float = 0.08,
           population: int = 60, generations: int = 60, max_degree: int = 3, seed: int = 0,
           compute: Any = None) -> ParetoResult:
    """The Pareto front of ride objectives over a box of design variables (see the module's text).

    Parameters
    ----------
    system
        A vehicle model of :mod:`ofrf.vehicle.models`.
    space
        Design variable (a parameter of ``system``) → ``(lo, hi)``.
    objectives
        At least two :class:`Objective` (or metric names: their worst value over the cases).
    cases
        :class:`~ofrf.vehicle.RideCase` road cases (their ``values`` are not used: the design sets them; a
        case's own ``duration`` overrides ``duration``).
    limits
        Metric → largest admissible value (its worst over the cases), e.g. ``{"stroke_working_space_ratio": 1}``.
    constraints
        Label → ``g(**values)``, admissible where ``≥ 0`` (the damper realisability margins of
        :func:`ofrf.studies.laws.constraint_functions`, or any function of the parameters).
    references
        Name → parameter values (design variables and any other parameter, e.g. a term the space does not
        vary), simulated and placed beside the front (e.g. the linear baseline).
    samples
        Designs of the space-filling sample the surrogates are fitted to.
    verify
        Points of the surrogate front re-simulated.
    check
        Front points compared with DOP853 rides.
    duration, fs, contact
        As for :func:`~ofrf.vehicle.simulate_rides`.
    weighting, bump_stop
        As for :meth:`~ofrf.vehicle.RideResult.metrics`.
    population, generations
        NSGA-II settings.
    max_degree
        Highest surrogate degree tried.
    seed
        Seed of the sample, the held-out split and the search.
    compute
        A :class:`~ofrf.compute.Compute`: the sampled and the verification rides on a ``dask.distributed``
        cluster (the same results as in this process); ``None``: here.

    Returns
    -------
    ParetoResult

    Raises
    ------
    ModelError
        An empty space or one naming no parameter of the model, fewer than two objectives, a metric that does
        not exist, no road case, a limit that is not a finite number; one line each.
    """
    prob = _problem(system, space, objectives, cases, limits, constraints,
                    dict(duration=duration, fs=fs, contact=contact, weighting=weighting, bump_stop=bump_stop,
                         compute=compute))
    for name, v in (("samples", samples), ("verify", verify), ("population", population), ("generations", generations)):
        if not (isinstance(v, int) and v >= (4 if name == "samples" else 1)):
            raise ModelError(f"{name}: expected a whole number ≥ {4 if name == 'samples' else 1}, got {v!r}")
    for n, ref in (references or {}).items():
        unknown = [p for p in ref if p not in system.parameter_names]
        if unknown:
            raise ModelError(f"references.{n}: {unknown[0]!r} is not a parameter of the model")
    _check_metric_names(prob)
    history = []
    grid = design_points(prob.box, samples, kind="sobol", seed=seed)
    X = np.column_stack([grid[p] for p in prob.params])
    sampled = _simulate(prob, X, "sample")
    history.append(f"{len(sampled)} sampled designs × {len(prob.cases)} road cases ridden "
                   f"({sum(p.status is Status.CONVERGED for p in sampled)} settled)")
    fits = _fits(prob, sampled, seed, max_degree)
    history.append("surrogates: " + "; ".join(f"{k} degree {f.degree}, held-out error {f.validation_error:.2g}"
                                             for k, f in fits.items()))
    Xs, Fs = _search(prob, fits, population=population, generations=generations, seed=seed)
    Xs, kept = np.unique(np.round(Xs, 12), axis=0, return_index=True)
    Fs = Fs[kept]
    pick = _spread(Fs, verify) if Xs.shape[0] else np.empty(0, dtype=int)
    searched = _simulate(prob, Xs[pick], "search", Fs[pick]) if pick.size else []
    history.append(f"NSGA-II: {Xs.shape[0]} surrogate-front designs, {len(searched)} re-simulated")
    pool = sampled + searched
    F = np.array([[p.objectives[o.label] if p.feasible else math.nan for o in prob.objectives] for p in pool])
    lead = prob.objectives[0].label
    front = sorted((p for p, on in zip(pool, non_dominated(F)) if on), key=lambda p: p.objectives[lead])
    front = [_with_dop853(prob, p) if i < check else p for i, p in enumerate(front)]
    refs = _references(prob, references or {}, front)
    status = Status.CONVERGED if front else Status.FAILED
    message = (f"{len(front)} verified non-dominated designs of {len(pool)} ridden" if front else
               "no verified design meets every limit and constraint with settled rides")
    return ParetoResult(params=tuple(prob.params), objectives=tuple(o.label for o in prob.objectives),
                        front=tuple(front), verified=tuple(pool), references=refs, fits=fits, status=status,
                        message=message, history=tuple(history))


def _problem(system: Any, space: Any, objectives: Any, cases: Any, limits: Any, constraints: Any,
             ride: dict[str, Any]) -> _Problem:
    from ..vehicle.ride import RideCase

    try:
        box = check_space(space, "space")
    except OfrfError as e:
        raise ModelError(str(e)) from None
    unknown = [p for p in box if p not in system.parameter_names]
    if unknown:
        raise ModelError(f"space.{unknown[0]}: not a parameter of the model (parameters: "
                         f"{', '.join(system.parameter_names)})")
    cases = list(cases or [])
    if not cases or not all(isinstance(c, RideCase) for c in cases):
        raise ModelError("cases: expected at least one RideCase (a road and a speed)")
    lim = {}
    for n, v in (limits or {}).items():
        if not (isinstance(v, int | float) and math.isfinite(v)):
            raise ModelError(f"limits.{n}: expected a finite number, got {v!r}")
        lim[str(n)] = float(v)
    if not (isinstance(ride["bump_stop"], int | float) and ride["bump_stop"] > 0):
        raise ModelError(f"bump_stop: expected the free stroke to the stops, a length > 0 m, got {ride['bump_stop']!r}")
    return _Problem(system=system, box=box, objectives=_objectives(objectives), cases=cases, limits=lim,
                    constraints=dict(constraints or {}), ride=ride)


def _references(prob: _Problem, references: Mapping[str, Mapping[str, float]],
                front: list[ParetoPoint]) -> dict[str, ParetoPoint]:
    """The named designs ridden and placed against the front (dominated or not)."""
    from dataclasses import replace

    if not references:
        return {}
    names = list(references)
    X = np.array([[float(references[n].get(p, prob.system.parameter_values[p])) for p in prob.params] for n in names])
    fixed = [{k: float(v) for k, v in references[n].items() if k not in prob.box} for n in names]
    pts = _simulate(prob, X, "reference", fixed=fixed)
    labels = [o.label for o in prob.objectives]
    out = {}
    for n, p in zip(names, pts):
        beaten = [q for q in front if all(q.objectives[k] <= p.objectives[k] for k in labels)
                  and any(q.objectives[k] < p.objectives[k] for k in labels)]
        note = f"dominated by {len(beaten)} front designs" if beaten else "not dominated by the front"
        out[n] = replace(p, message=f"{p.message}; {note}")
    return out
