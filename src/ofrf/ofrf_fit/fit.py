"""The numerical OFRF: least squares of solver results on the parametric characteristics.

``fit_ofrf(system, excitation, space=…)`` determines the coefficients φ of the
output spectrum's polynomial in the parameters (the method notes,
``docs/method.md``, "The OFRF") from steady states computed by the batched harmonic
balance (with stability) at points filling the box:

1. basis ψ: the parametric characteristics up to a Volterra order (default)
   or all monomials up to a total degree;
2. design of experiments (Sobol by default); unstable and failed points are
   excluded and counted, never fitted;
3. α-scaling (each parameter divided by its largest magnitude in the piece):
   the condition number of Ψ is reported before and after;
4. complex least squares on the fitting points, relative error on held-out
   points;
5. refinement until the held-out error meets ``tol`` or the solver budget is
   spent: higher order/degree (with more points) while that helps, then
   subsections (the box split in two along the parameter that helps most,
   recursively) — the result states the error it reached.

The result is a surrogate of :mod:`ofrf.surrogate`: an
:class:`~ofrf.surrogate.OFRF`, or a :class:`~ofrf.surrogate.PiecewiseOFRF`
when the box was split.

Examples
--------
>>> from ofrf.model import sdof_nondimensional
>>> from ofrf.excitation import Sine
>>> m1 = sdof_nondimensional(xi=0.2, form="ab")
>>> fit = fit_ofrf(m1, Sine(0.2, 1.0), {"a": (0.0, 0.002), "b": (-1.0, 0.0)}, order=5, tol=1e-4, seed=1)
>>> str(fit.status), fit.validation.max_rel_error < 1e-4
('converged', True)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .._arrays import as_int
from ..compute import Compute, cluster
from ..errors import OfrfError
from ..status import Status
from ..surrogate import OFRF, FitValidation, OFRFTerm, PiecewiseOFRF
from .basis import Basis, characteristic_basis, regression_matrix, total_degree_basis
from .doe import DESIGNS, Box, box_text, check_space, design_points

if TYPE_CHECKING:  # pragma: no cover
    from ..excitation.signals import Excitation
    from ..model.system import PolynomialSystem

__all__ = ["fit_ofrf"]

# --- sampling ---
# rounds of new design points one request for stable points may draw (then the fit works with what it has)
_MAX_DRAW_ROUNDS = 8
# smallest batch of solver points drawn at a time: one harmonic-balance batch amortises its set-up
_MIN_DRAW = 64
# draw this many times the stable points still missing (divided by the stable share seen so far)
_DRAW_SAFETY = 2.0
# floor of that stable share: a box that is mostly unstable does not ask for an unbounded draw
_MIN_STABLE_SHARE = 0.1
# seed offset between successive draws (a prime: the scrambled designs of two draws never coincide)
_SEED_STRIDE = 7919

# --- one least-squares attempt ---
# fewest stable points an attempt asks for, whatever the basis size (a tiny basis still needs a check)
_MIN_POINTS = 12
# fewest held-out points: a maximum error over fewer says little
_MIN_HOLDOUT = 4
# |F| below this counts as zero in the relative error (no division by zero)
_TINY = 1e-300

# --- refinement ---
# an order/degree step must cut the held-out error by this factor to count as progress ...
_PROGRESS = 0.5
# ... and this many steps without progress stop raising the order
_MAX_STALLS = 2
# a split candidate this far (fraction of the width) in from an edge at zero, or of a box spanning ...
_EDGE_CUT = 0.1
# ... at least this ratio between its bounds (responses change fastest near such an edge)
_WIDE_RATIO = 100.0

# --- options ---
# starting Volterra order of a characteristic basis: where cubic terms (the usual case) first contribute
_START_ORDER = 3
# held-out fraction allowed: at least some points to validate on, at most half of them
_HOLDOUT_RANGE = (0.05, 0.5)
# smallest solver budget accepted (a basis of a few terms needs that many points)
_MIN_BUDGET = 16


# ---------------------------------------------------------------------------
@dataclass
class _Pool:
    """Solver results gathered so far (all pieces share it)."""

    names: tuple[str, ...]
    values: np.ndarray = field(default=None)  # (M, P)
    F: np.ndarray = field(default=None)  # (M,) complex
    status: np.ndarray = field(default=None)  # (M,) object
    draws: int = 0  # design draws so far (each gets its own seed)

    def __post_init__(self) -> None:
        P = len(self.names)
        self.values = np.zeros((0, P))
        self.F = np.zeros(0, dtype=complex)
        self.status = np.zeros(0, dtype=object)

    def inside(self, box: Box) -> np.ndarray:
        mask = np.ones(self.values.shape[0], dtype=bool)
        for i, p in enumerate(self.names):
            lo, hi = box[p]
            mask &= (self.values[:, i] >= lo) & (self.values[:, i] <= hi)
        return mask


@dataclass(frozen=True, kw_only=True)
class _Context:
    """The fit's settings, with the shared pool of solver results and the basis cache."""

    system: Any
    excitation: Any
    names: tuple[str, ...]
    output: str
    harmonic: int
    basis_kind: str  # "characteristics" | "degree"
    start: int
    step: int
    max_level: int
    design: str
    holdout: float
    scaling: str
    tol: float
    budget: int
    oversample: float
    max_pieces: int
    seed: int
    solver: Any
    solver_options: dict
    max_excluded: float
    pool: _Pool
    bases: dict = field(default_factory=dict)

    @property
    def used(self) -> int:
        """Solver points computed so far."""
        return int(self.pool.values.shape[0])

    def basis(self, level: int) -> Basis:
        if level not in self.bases:
            if self.basis_kind == "degree":
                self.bases[level] = total_degree_basis(self.names, level)
            else:
                self.bases[level] = characteristic_basis(self.system, self.names, level, output=self.output,
                                                         harmonic=self.harmonic)
        return self.bases[level]

    def solve(self, pts: dict[str, np.ndarray]) -> None:
        from ..solve import steady_state_chunked

        res = steady_state_chunked(self.system, self.excitation, method=self.solver, values=pts,
                                   **self.solver_options)
        F = res.harmonics(self.output)[:, self.harmonic]
        vals = np.stack([pts[p] for p in self.names], axis=1)
        pool = self.pool
        pool.values = np.concatenate([pool.values, vals])
        pool.F = np.concatenate([pool.F, F])
        pool.status = np.concatenate([pool.status, res.status])

    def ensure(self, box: Box, stable_needed: int) -> None:
        """Sample the box until it holds ``stable_needed`` converged points or the budget is spent."""
        for _ in range(_MAX_DRAW_ROUNDS):
            inside = self.pool.inside(box)
            ok = inside & (self.pool.status == Status.CONVERGED)
            have, total = int(ok.sum()), int(inside.sum())
            if have >= stable_needed or self.used >= self.budget:
                return
            ratio = max(have / total, _MIN_STABLE_SHARE) if total else 1.0
            missing = math.ceil(_DRAW_SAFETY * (stable_needed - have) / ratio)
            want = min(self.budget - self.used, max(_MIN_DRAW, missing))
            self.pool.draws += 1
            self.solve(design_points(box, want, kind=self.design, seed=self.seed + _SEED_STRIDE * self.pool.draws))


def _scale(box: Box, names: Sequence[str], scaling: str) -> dict[str, float]:
    if scaling == "none":
        return {p: 1.0 for p in names}
    return {p: max(abs(box[p][0]), abs(box[p][1])) for p in names}


@dataclass(kw_only=True)
class _Attempt:
    level: int
    basis: Basis
    coef: np.ndarray  # in θ (unscaled) units
    max_err: float
    rms_err: float
    cond_u: float
    cond_s: float
    n_fit: int
    n_hold: int


def _attempt(ctx: _Context, box: Box, level: int, rng: np.random.Generator) -> _Attempt | None:
    basis = ctx.basis(level)
    k = basis.size
    need = max(_MIN_POINTS, math.ceil(ctx.oversample * k / (1.0 - ctx.holdout)))
    ctx.ensure(box, need)
    inside = ctx.pool.inside(box) & (ctx.pool.status == Status.CONVERGED)
    idx = np.flatnonzero(inside)
    n_hold = max(_MIN_HOLDOUT, int(round(ctx.holdout * idx.size)))
    if idx.size - n_hold < k:
        return None
    perm = rng.permutation(idx)
    hold, fit = perm[:n_hold], perm[n_hold:]
    vals = {p: ctx.pool.values[:, i] for i, p in enumerate(ctx.names)}
    alpha = _scale(box, ctx.names, ctx.scaling)
    Psi_s = regression_matrix(basis, {p: v[fit] for p, v in vals.items()}, alpha)
    Psi_u = regression_matrix(basis, {p: v[fit] for p, v in vals.items()})
    with np.errstate(all="ignore"):
        cond_u = float(np.linalg.cond(Psi_u))
        cond_s = float(np.linalg.cond(Psi_s))
    coef_s, *_ = np.linalg.lstsq(Psi_s, ctx.pool.F[fit], rcond=None)
    scale_cols = regression_matrix(basis, {p: np.array([alpha[p]]) for p in ctx.names})[0]
    coef = coef_s / scale_cols
    pred = regression_matrix(basis, {p: v[hold] for p, v in vals.items()}, alpha) @ coef_s
    true = ctx.pool.F[hold]
    rel = np.abs(pred - true) / np.maximum(np.abs(true), _TINY)
    return _Attempt(level=level, basis=basis, coef=coef, max_err=float(rel.max()),
                    rms_err=float(np.sqrt(np.mean(rel**2))), cond_u=cond_u, cond_s=cond_s, n_fit=int(fit.size),
                    n_hold=int(hold.size))


def _fit_box(ctx: _Context, box: Box, rng: np.random.Generator, history: list[str]) -> _Attempt | None:
    """Raise the order/degree while it helps; the best attempt for this box."""
    best: _Attempt | None = None
    stalls = 0
    level = ctx.start
    while level <= ctx.max_level:
        att = _attempt(ctx, box, level, rng)
        if att is None:
            history.append(f"{box_text(box)}: level {level} needs more stable points than the budget allows")
            break
        history.append(f"{box_text(box)}: {att.basis.label} ({att.basis.size} terms), {att.n_fit} points: "
                       f"held-out max error {att.max_err:.3g}")
        if best is None or att.max_err < best.max_err:
            stalls = 0 if best is None or att.max_err < _PROGRESS * best.max_err else stalls + 1
            best = att
        else:
            stalls += 1
        if best.max_err <= ctx.tol or stalls >= _MAX_STALLS or ctx.used >= ctx.budget:
            break
        nxt = level + ctx.step
        while nxt <= ctx.max_level and ctx.basis(nxt).size == ctx.basis(level).size:
            nxt += ctx.step
        level = nxt
    return best


def _split_candidates(lo: float, hi: float) -> list[float]:
    """Midpoint, and a decade in from an edge at zero (responses often change fastest there)."""
    out = [0.5 * (lo + hi)]
    if lo == 0.0 or (lo > 0 and hi / lo >= _WIDE_RATIO):
        out.append(lo + _EDGE_CUT * (hi - lo))
    if hi == 0.0 or (hi < 0 and lo / hi >= _WIDE_RATIO):
        out.append(hi - _EDGE_CUT * (hi - lo))
    return out


def _split(ctx: _Context, box: Box, best: _Attempt, rng: np.random.Generator) -> tuple[Box, Box]:
    """Split where trial fits of the two halves (same basis) have the smallest worse error."""
    choice, score = None, math.inf
    for p in ctx.names:
        lo, hi = box[p]
        for cut in _split_candidates(lo, hi):
            halves = ({**box, p: (lo, cut)}, {**box, p: (cut, hi)})
            errs = []
            for h in halves:
                att = _attempt(ctx, h, best.level, rng)
                errs.append(math.inf if att is None else att.max_err)
            s = max(errs)
            if choice is None or s < score:
                choice, score = halves, s
    assert choice is not None
    return choice


def _make_ofrf(ctx: _Context, box: Box, att: _Attempt, history: list[str], piece: int | None) -> OFRF:
    met = att.max_err <= ctx.tol
    inside = ctx.pool.inside(box)
    statuses = ctx.pool.status[inside]
    excluded: dict[str, int] = {}
    for s in statuses:
        if s != Status.CONVERGED:
            excluded[str(s.value)] = excluded.get(str(s.value), 0) + 1
    valid = np.array([s == Status.CONVERGED for s in statuses], dtype=bool)
    n_out = int((~valid).sum())
    share = n_out / max(valid.size, 1)
    # where points were excluded, the OFRF is validated only near the valid ones (NaN elsewhere)
    support = None if n_out == 0 else {"points": ctx.pool.values[inside], "valid": valid}
    val = FitValidation(points_solved=int(inside.sum()), points_fit=att.n_fit, points_holdout=att.n_hold,
                        excluded=excluded, max_rel_error=att.max_err, rms_rel_error=att.rms_err,
                        cond_unscaled=att.cond_u, cond_scaled=att.cond_s, basis=att.basis.label,
                        terms=att.basis.size, tol=ctx.tol, met=met, history=tuple(history))
    terms = [OFRFTerm(m, complex(c), o, piece) for m, c, o in zip(att.basis.monomials, att.coef, att.basis.orders)]
    defaults = {p: ctx.system.parameter(p).value for p in ctx.names}
    defaults = {p: min(max(v, box[p][0]), box[p][1]) for p, v in defaults.items()}
    msg = (f"held-out max relative error {att.max_err:.3g} ≤ {ctx.tol:g}" if met else
           f"held-out max relative error {att.max_err:.3g} > requested {ctx.tol:g} (budget or refinement exhausted)")
    if n_out:
        kinds = ", ".join(f"{n} {k}" for k, n in sorted(excluded.items()))
        msg += (f"; {n_out} of {valid.size} solver points in the box ({100 * share:.0f} %) were excluded ({kinds}): "
                "validated only near the valid ones (NaN elsewhere)")
    wide = share > ctx.max_excluded
    if wide:
        msg += f"; more than max_excluded = {ctx.max_excluded:g} of the box is not validated"
    return OFRF(params=ctx.names, terms=terms, output=ctx.output, harmonic=ctx.harmonic,
                frequency=float(_frequency(ctx)), source="fit", defaults=defaults,
                status=Status.CONVERGED if met and not wide else Status.FAILED, message=msg,
                info={"basis": att.basis.label, "scaling": ctx.scaling, "tol": ctx.tol}, domain=box, validation=val,
                support=support)


def _frequency(ctx: _Context) -> float:
    return float(ctx.excitation.spectrum(ctx.system.numeric()).omega[0])


# ---------------------------------------------------------------------------
def _basis_start(system: PolynomialSystem, names: Sequence[str], basis: Any, order: int | None) -> tuple[str, int]:
    """The basis kind and its starting level (Volterra order or total degree), checked."""
    if basis == "characteristics":
        from ..volterra.probing import check_polynomial_parameters

        check_polynomial_parameters(system, names)
        return "characteristics", _START_ORDER if order is None else int(order)
    if isinstance(basis, (int, np.integer)) and not isinstance(basis, bool) and basis >= 0:
        return "degree", int(basis)
    raise OfrfError(f"basis must be 'characteristics' or a total degree (integer ≥ 0), got {basis!r}")


def _explicit_pieces(box: Box, pieces: Mapping[str, Sequence[float]] | None) -> list[Box]:
    """The box cut at the explicit breakpoints of ``pieces`` (parameter → interior values)."""
    boxes = [box]
    for p, cuts in (pieces or {}).items():
        if p not in box:
            raise OfrfError(f"pieces.{p}: not a parameter of the space ({', '.join(box)})")
        lo, hi = box[p]
        edges = [lo, *sorted(float(c) for c in cuts), hi]
        if any(not lo < c < hi for c in edges[1:-1]):
            raise OfrfError(f"pieces.{p}: breakpoints must lie inside ({lo:g}, {hi:g})")
        boxes = [{**b, p: (e0, e1)} for b in boxes for e0, e1 in zip(edges[:-1], edges[1:])]
    return boxes


def _refine_pieces(ctx: _Context, boxes: list[Box], rng: np.random.Generator) -> list[tuple[Box, _Attempt, list[str]]]:
    """Fit every box, then split the worst piece while it misses the tolerance (pieces and budget allowing)."""
    done: list[tuple[Box, _Attempt, list[str]]] = []
    for b in boxes:
        hist: list[str] = []
        att = _fit_box(ctx, b, rng, hist)
        if att is None:
            raise OfrfError(f"{box_text(b)}: too few stable points to fit even the starting basis "
                            f"within the budget of {ctx.budget} solver points")
        done.append((b, att, hist))
    while len(done) < ctx.max_pieces and ctx.used < ctx.budget:
        worst = max(range(len(done)), key=lambda i: done[i][1].max_err)
        b, att, hist = done[worst]
        if att.max_err <= ctx.tol:
            break
        h1, h2 = _split(ctx, b, att, rng)
        note = f"{box_text(b)}: error {att.max_err:.3g} > {ctx.tol:g}: split into [{box_text(h1)}] and [{box_text(h2)}]"
        new = []
        for h in (h1, h2):
            hh = hist + [note]
            a2 = _fit_box(ctx, h, rng, hh)
            if a2 is None:
                break
            new.append((h, a2, hh))
        if len(new) < 2:
            hist.append(f"{box_text(b)}: not split further (too few stable points within the budget)")
            break
        done[worst:worst + 1] = new
    return done


def fit_ofrf(
    system: PolynomialSystem,
    excitation: Excitation,
    space: Mapping[str, tuple[float, float]],
    *,
    output: str | None = None,
    harmonic: int = 1,
    basis: str | int = "characteristics",
    order: int | None = None,
    max_order: int = 15,
    design: str = "sobol",
    holdout: float = 0.25,
    scaling: str = "alpha",
    tol: float = 0.01,
    budget: int = 16384,
    oversample: float = 2.0,
    max_pieces: int = 48,
    pieces: Mapping[str, Sequence[float]] | None = None,
    seed: int = 0,
    method: Any = "hb",
    max_excluded: float = 0.1,
    compute: Compute | None = None,
    **solver_options: Any,
) -> OFRF | PiecewiseOFRF:
    """Fit the OFRF of one output harmonic over a box of parameters.

    Parameters
    ----------
    system
        The model.
    excitation
        One excitation point (scalar amplitude and frequency).
    space
        Parameter → ``(lo, hi)``: the box (parameters of nonlinear terms for a
        characteristic basis; any parameters for a total-degree basis).
    output
        Output name (default: the first).
    harmonic
        Harmonic of the fundamental (1 = fundamental, 0 = mean).
    basis
        ``"characteristics"`` (the parametric characteristics, refined by
        raising the Volterra order) or an integer total degree (refined by
        raising the degree).
    order
        Starting Volterra order (characteristics; default 3) — the starting
        degree is ``basis`` itself for a total-degree basis.
    max_order
        Largest order / degree tried.
    design
        ``"sobol"``, ``"lhs"``, ``"grid"`` or ``"random"``.
    holdout
        Fraction of the stable points kept out of the fit for validation.
    scaling
        ``"alpha"`` (each parameter divided by its largest magnitude in the
        piece, the thesis's α-scaling) or ``"none"``.
    tol
        Requested held-out maximum relative error ``|F̂ - F|/|F|``.
    budget
        Maximum number of solver points in total.
    oversample
        Fitting points per basis function (at least).
    max_pieces
        Largest number of pieces refinement may create.
    pieces
        Explicit subsections: parameter → interior breakpoints (e.g.
        ``{"a": [1.0]}`` splits ``[0, 10]`` into ``[0, 1], [1, 10]``); each
        piece is then fitted and refined on its own.
    seed
        Seed of the designs and the hold-out split.
    method, solver_options
        Steady-state method (default harmonic balance with stability) and its
        options.
    max_excluded
        Largest share of a piece's solver points that may be excluded
        (unstable, failed, …) for the piece to count as ``converged``; above
        it the piece is ``failed``. Either way the OFRF is validated only near
        the valid points: evaluated elsewhere it gives NaN.
    compute
        Where the solver points are computed (:class:`~ofrf.compute.Compute`;
        default this process, or the cluster a caller opened): a draw of
        more than a thousand points or so is solved in chunks
        (:func:`~ofrf.solve.steady_state_chunked`), on the cluster's workers
        when there is one. Always on the compiled kernels, so the fit is the
        same bit for bit wherever it runs.

    Returns
    -------
    OFRF or PiecewiseOFRF
        Status ``converged`` when every piece met ``tol``, else ``failed``
        (the reached error is in ``validation`` and ``message``). Its
        ``samples`` attribute holds every solver point computed
        (``params``, ``values (M, P)``, complex ``F (M,)``, ``status (M,)``).
    """
    box = check_space(space)
    system.check_parameter_names(box)
    names = tuple(box)
    output = system.output(output).name
    excitation.check(system)
    if excitation.size != 1:
        raise OfrfError(f"fit_ofrf needs one excitation point, got {excitation.size}")
    if design not in DESIGNS:
        raise OfrfError(f"design must be one of {', '.join(DESIGNS)}, got {design!r}")
    if scaling not in ("alpha", "none"):
        raise OfrfError(f"scaling must be 'alpha' or 'none', got {scaling!r}")
    if not (isinstance(tol, (int, float)) and 0 < tol < 1):
        raise OfrfError(f"tol must be in (0, 1), got {tol!r}")
    if isinstance(max_excluded, bool) or not (isinstance(max_excluded, (int, float)) and 0 <= max_excluded <= 1):
        raise OfrfError(f"max_excluded must be in [0, 1], got {max_excluded!r}")
    if not (isinstance(holdout, (int, float)) and _HOLDOUT_RANGE[0] <= holdout <= _HOLDOUT_RANGE[1]):
        raise OfrfError(f"holdout must be in [{_HOLDOUT_RANGE[0]:g}, {_HOLDOUT_RANGE[1]:g}], got {holdout!r}")
    budget = as_int(budget, "budget", minimum=_MIN_BUDGET)
    harmonic = as_int(harmonic, "harmonic", minimum=0)
    kind, start = _basis_start(system, names, basis, order)
    ctx = _Context(system=system, excitation=excitation, names=names, output=output, harmonic=int(harmonic),
                   basis_kind=kind, start=start, step=1, max_level=int(max_order), design=design,
                   holdout=float(holdout), scaling=scaling, tol=float(tol), budget=int(budget),
                   oversample=float(oversample), max_pieces=int(max_pieces), seed=int(seed), solver=method,
                   solver_options=dict(solver_options), max_excluded=float(max_excluded), pool=_Pool(names))
    rng = np.random.default_rng(seed)
    from ..solve import kernel_tier

    with cluster(compute), kernel_tier("compiled"):
        done = _refine_pieces(ctx, _explicit_pieces(box, pieces), rng)
    if len(done) == 1:
        b, att, hist = done[0]
        result: OFRF | PiecewiseOFRF = _make_ofrf(ctx, b, att, hist, None)
    else:
        result = PiecewiseOFRF([_make_ofrf(ctx, b, att, hist, i) for i, (b, att, hist) in enumerate(done)])
    # every solver point computed (the design layer checks its optimum against the best of them)
    result.samples = {"params": ctx.names, "values": ctx.pool.values, "F": ctx.pool.F, "status": ctx.pool.status}
    return result
